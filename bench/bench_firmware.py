"""The robot's firmware: its size against the budget, its speed in simavr (simulated cycles
per wall second: one board, and four at once as `arena hardware emulate` would run them),
the wheel loop's step response fitted by the twin's first-order lag, the radio frames a
second the firmware answers before it drops one, and how soon four robots on the emulated
table stand after their host is killed. Builds the firmware (`make firmware`) if it is not.

python bench/bench_firmware.py
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from common import report  # noqa: E402

from hardware.firmware_board import DEFAULT_BOARD, DEFAULT_ELF, FirmwareBoard  # noqa: E402
from hardware.protocol import Ping, Pong, Wheels, decode, encode  # noqa: E402
from hardware.robot_xbee import RobotLine  # noqa: E402
from hardware.settings import hardware_settings  # noqa: E402
from stack.config import CONFIG_DIR, load_config  # noqa: E402

FLASH_BUDGET, RAM_BUDGET = 28 * 1024, 1536
PING_BYTES = 20
"""A PING's 0x90 frame on the robot's line (its PONG's 0x10 is 22)."""


def baseline_s() -> float:
    """Wall time of a bare interpreter importing numpy: the machine's speed today."""
    started = time.perf_counter()
    subprocess.run([sys.executable, "-c", "import numpy"], check=True)
    return time.perf_counter() - started


def sizes() -> tuple[int, int]:
    out = subprocess.run(["avr-size", str(DEFAULT_ELF)], capture_output=True, text=True, check=True).stdout
    text, data, bss = (int(v) for v in out.splitlines()[1].split()[:3])
    return text + data, data + bss


def drive(board: FirmwareBoard, line: RobotLine, seconds: float) -> float:
    """The host's pace: a WHEELS every 10 ms for ``seconds`` of simulated time; returns the
    wall time it took."""
    started = time.perf_counter()
    for seq in range(round(seconds / 0.01)):
        rpm = 120.0 if seq % 100 < 50 else -60.0
        board.send(line.to_robot(encode(Wheels(seq & 0xFFFF, rpm, -rpm))))
        board.run(0.01)
    return time.perf_counter() - started


def speed(config, boards: int, seconds: float = 4.0) -> float:
    """Simulated cycles per wall second of ``boards`` boards driven at once."""
    started_cycles, walls = [], []
    running = [FirmwareBoard(config) for _ in range(boards)]
    for board in running:
        board.run(0.05)
        started_cycles.append(board.state.cycles)

    def one(board: FirmwareBoard) -> None:
        walls.append(
            drive(board, RobotLine(escaped=hardware_settings(config).xbee.api_mode == "escaped"), seconds)
        )

    threads = [threading.Thread(target=one, args=(b,)) for b in running]
    started = time.perf_counter()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    wall = time.perf_counter() - started
    cycles = sum(b.state.cycles - c for b, c in zip(running, started_cycles, strict=True))
    for board in running:
        board.close()
    return cycles / wall


def step_fit(config) -> tuple[float, float, float]:
    """A step to 100 RPM from rest: the time constant and dead time of the first-order lag
    that fits it best, and the RMS residual [RPM]."""
    line = RobotLine(escaped=hardware_settings(config).xbee.api_mode == "escaped")
    with FirmwareBoard(config, battery_v=3.9) as board:
        board.run(0.05)
        frame = line.to_robot(encode(Wheels(1, 100.0, 100.0)))
        board.send(frame)
        start = board.state.time_s
        t, rpm = [], []
        for _ in range(300):
            state = board.run(0.001)
            t.append(state.time_s - start)
            rpm.append(state.left.rpm)
    t_s, rpm_a = np.array(t), np.array(rpm)
    best = (np.inf, 0.0, 0.0)
    for dead_s in np.arange(0.0, 0.03, 0.0005):
        for tau_s in np.arange(0.01, 0.12, 0.0005):
            model = np.where(t_s > dead_s, 100.0 * (1 - np.exp(-(t_s - dead_s) / tau_s)), 0.0)
            residual = float(np.sqrt(np.mean((rpm_a - model) ** 2)))
            if residual < best[0]:
                best = (residual, tau_s, dead_s)
    return best[1], best[2], best[0]


def pings_answered(config, pings: int = 300) -> tuple[int, float]:
    """PINGs sent back to back at the line's full rate: PONGs back, and their rate [1/s]."""
    line = RobotLine(escaped=hardware_settings(config).xbee.api_mode == "escaped")
    with FirmwareBoard(config) as board:
        board.run(0.05)
        board.send(b"".join(line.to_robot(encode(Ping(seq))) for seq in range(pings)))
        start = last = board.state.time_s
        answers: list[Pong] = []
        while board.state.time_s - last < 0.5:  # until half a second passes without an answer
            board.run(0.01)
            new = [m for m in map(decode, line.from_robot(board.take_sent())) if isinstance(m, Pong)]
            if new:
                answers += new
                last = board.state.time_s
    return len(answers), len(answers) / (last - start)


HOST = """
import sys, time
from hardware.xbee_radio import XBeeRadio
from stack.config import load_config
from hardware.settings import hardware_settings
from stack.messages import WheelCommand
config = load_config("four_robots")
radio = XBeeRadio(sys.argv[1], config.radio, hardware_settings(config).xbee)
print("driving", flush=True)
while True:
    radio.send_wheels([WheelCommand(r.id, 40.0, 40.0) for r in config.scenario.robots])
    time.sleep(0.02)
"""


def host_killed(elf: Path) -> tuple[float, float]:
    """A host driving four robots on their firmware killed with SIGKILL (no STOP sent): the
    wall time from the kill until every board's wheels are at rest (under 1 RPM), and until
    the twin's robots stand (ground truth, not the camera) [s]."""
    import os
    import signal
    import tempfile

    from emulation.table import RealTimeTwin

    config = load_config("four_robots")
    with tempfile.TemporaryDirectory() as folder:
        table = RealTimeTwin(config, Path(folder) / "xbee", firmware=elf)
        fleet = table.fleet
        assert fleet is not None
        host = subprocess.Popen(
            [sys.executable, "-c", HOST, str(table.link)], stdout=subprocess.PIPE, text=True
        )
        try:
            assert host.stdout is not None and host.stdout.readline().strip() == "driving"
            deadline = time.monotonic() + 20.0
            while min(abs(rpm) for pair in fleet.wheel_rpm().values() for rpm in pair) < 35.0:
                assert time.monotonic() < deadline, "the robots did not start"
                time.sleep(0.01)
            os.kill(host.pid, signal.SIGKILL)
            killed = time.monotonic()
            while max(abs(rpm) for pair in fleet.wheel_rpm().values() for rpm in pair) >= 1.0:
                assert time.monotonic() < killed + 10.0, "the wheels did not stop"
                time.sleep(0.001)
            wheels_s = time.monotonic() - killed
            poses = table.truth()
            while True:
                time.sleep(0.02)
                now = table.truth()
                if np.abs(now[:, :2] - poses[:, :2]).max() < 1e-5:
                    break
                poses = now
            standing_s = time.monotonic() - killed - 0.02
        finally:
            host.kill()
            host.wait()
            table.close()
    return wheels_s, standing_s


def main() -> int:
    if not (DEFAULT_ELF.is_file() and DEFAULT_BOARD.is_file()):
        if shutil.which("avr-gcc") is None:
            print("bench_firmware: skipped, no avr-gcc here to build the firmware (gcc-avr, avr-libc)")
            return 0
        subprocess.run(["make", "firmware"], cwd=Path(__file__).resolve().parents[1], check=True)
    config = load_config(CONFIG_DIR / "arena.toml")
    base = baseline_s()
    flash, ram = sizes()
    one = speed(config, 1)
    four = speed(config, 4)
    tau_s, dead_s, residual = step_fit(config)
    answered, rate = pings_answered(config)
    wheels_s, standing_s = host_killed(DEFAULT_ELF)
    watchdog_s, period_s = (
        config.robot.firmware_watchdog_s,
        1.0 / hardware_settings(config).firmware.pid_rate_hz,
    )
    clock = 8e6
    line_rate = hardware_settings(config).firmware.xbee_baud / 10 / PING_BYTES
    report(
        "Firmware (ATmega32U4 at 8 MHz, simavr)",
        [
            ("baseline: python -c 'import numpy'", f"{base * 1e3:.0f} ms"),
            ("flash (text + data)", f"{flash} of {FLASH_BUDGET} bytes ({flash / FLASH_BUDGET:.0%})"),
            ("static RAM (data + bss)", f"{ram} of {RAM_BUDGET} bytes ({ram / RAM_BUDGET:.0%})"),
            ("one board, WHEELS every 10 ms", f"{one / 1e6:.0f} M cycles/s = {one / clock:.1f} x real time"),
            (
                "four boards at once",
                f"{four / 1e6:.0f} M cycles/s in all = {four / clock / 4:.1f} x real time each",
            ),
            (
                "one simulated second of one board",
                f"{clock / one * 1e3:.0f} ms wall = {clock / one / base:.2f} x the baseline",
            ),
            (
                "step to 100 RPM: first-order fit",
                f"tau {tau_s * 1e3:.1f} ms (twin: {config.robot.motor_time_constant_s * 1e3:.0f} ms), "
                f"dead time {dead_s * 1e3:.1f} ms, residual {residual:.2f} RPM RMS",
            ),
            ("PINGs back to back at the line's rate", f"{answered} of 300 answered, {rate:.0f} a second"),
            ("the line's rate for PINGs", f"{line_rate:.0f} a second"),
            (
                "host killed (SIGKILL), four robots driving",
                f"every wheel under 1 RPM {wheels_s * 1e3:.0f} ms after, the robots standing after "
                f"{standing_s * 1e3:.0f} ms (watchdog + a period: {(watchdog_s + period_s) * 1e3:.0f} ms)",
            ),
        ],
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
