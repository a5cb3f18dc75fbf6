"""The host's radio against 100,000 broken inputs: payloads straight into the decoder, and
frames over a real pseudo-terminal into the XBee radio (digi-xbee's reader behind the
host's syncing serial port), seeded.

    python bench/bench_fuzz_radio.py [COUNT]

After the line's faults the radio must still deliver a command and take a robot's reply,
with digi-xbee's reader running; every dropped input is counted per cause.
"""

from __future__ import annotations

import random
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from common import report  # noqa: E402

from hardware.emulator import CoordinatorEmulator  # noqa: E402
from hardware.line_faults import faults, flush, receive_frame  # noqa: E402
from hardware.protocol import BatteryReply, ProtocolError, decode, encode  # noqa: E402
from hardware.settings import hardware_settings  # noqa: E402
from hardware.xbee_radio import XBeeRadio  # noqa: E402
from stack.config import load_config  # noqa: E402
from stack.messages import WheelCommand  # noqa: E402


def wait_for(condition, timeout_s: float = 10.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.01)
    return False


def main(count: int = 100_000) -> None:
    rng = random.Random(1)
    causes: Counter[str] = Counter()
    started = time.perf_counter()
    for _ in range(count):
        try:
            decode(rng.randbytes(rng.randint(0, 24)))
            causes["decoded"] += 1
        except ProtocolError as exc:
            causes[exc.cause] += 1
    payload_s = time.perf_counter() - started
    rows = [
        (f"{count:,} random payloads into the decoder", f"{count / payload_s:,.0f}/s, no other exception"),
        ("  per cause", ", ".join(f"{k} {v:,}" for k, v in sorted(causes.items()))),
    ]

    radio_config = load_config().radio
    xbee = hardware_settings(load_config()).xbee
    addresses = [bytes.fromhex(a) for a in xbee.addresses.values()]
    wheels: dict[int, tuple[float, float]] = {}

    def robot(address: str, payload: bytes) -> None:
        message = decode(payload)
        rid = next(int(r) for r, a in xbee.addresses.items() if a.upper() == address.upper())
        wheels[rid] = (message.left_rpm, message.right_rpm)  # type: ignore[union-attr]

    with tempfile.TemporaryDirectory() as folder:
        emulator = CoordinatorEmulator(Path(folder) / "xbee", robot, delay_s=0.0)
        radio = XBeeRadio(str(emulator.link), radio_config, xbee)
        try:
            kinds: Counter[str] = Counter()
            sent = 0
            started = time.perf_counter()
            for kind, raw in faults(random.Random(2), addresses, count):
                kinds[kind] += 1
                sent += len(raw)
                emulator.inject(raw)
            emulator.inject(flush())
            radio.send_wheels([WheelCommand(1, 12.0, -12.0)])
            delivered = wait_for(lambda: wheels.get(1) == (12.0, -12.0))
            line_s = time.perf_counter() - started
            emulator.inject(receive_frame(addresses[0], encode(BatteryReply(3, 3.9))))
            batteries: list = []
            replied = wait_for(lambda: bool(batteries.extend(radio.poll().batteries) or batteries))
            alive = radio.device._packet_listener.is_running()
            rows += [
                (
                    f"{count:,} line faults ({sent / 1e6:.1f} MB) over a pseudo-terminal",
                    f"{count / line_s:,.0f}/s; afterwards a command delivered: {delivered}, "
                    f"a reply taken: {replied}, reader running: {alive}",
                ),
                ("  faults sent, per kind", ", ".join(f"{k} {v:,}" for k, v in sorted(kinds.items()))),
                (
                    "  dropped by the host, per cause",
                    ", ".join(f"{k} {v:,}" for k, v in sorted(radio.faults.items())),
                ),
            ]
        finally:
            radio.close()
            emulator.close()
    report("the radio against broken input", rows)
    if not (delivered and replied and alive):
        sys.exit(1)


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 100_000)
