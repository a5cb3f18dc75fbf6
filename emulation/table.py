"""The table emulated: the twin in real time behind real devices' interfaces.

A thread steps the physics to keep up with the wall clock and renders the
camera at its frame rate into an MJPEG stream; robots take their commands
from the coordinator emulator as real firmware would (docs/protocol.md):
wheel setpoints, stops, battery and ping replies, sequence numbers older
than the last applied ignored; or, with ``firmware``, every robot on its own firmware in
simavr (:mod:`hardware.firmware_fleet`), whose boards' wheels turn the twin's.
``arena hardware emulate`` runs one.

The table is built as its config says, which need not be the config the host runs: its
robots as built (``[robot.units.<id>]``, ``robot.motor_time_constant_s``, the dead band,
the slip) and its timing (the camera's rate, and ``timing.pose_latency_s``: each frame
leaves the camera that long after its exposure). Laid over the scenario as a profile
(``configs/profiles/hidden_table.toml``) it is a table whose robots differ from the
nominal ones in ways the host does not know.
"""

from __future__ import annotations

import logging
import threading
import time
from collections import deque
from pathlib import Path

import numpy as np

from hardware.emulator import CoordinatorEmulator, check_link
from hardware.firmware_fleet import FirmwareFleet
from hardware.protocol import (
    BatteryReply,
    BatteryRequest,
    Ping,
    Pong,
    ProtocolError,
    Stop,
    Wheels,
    decode,
    encode,
)
from hardware.settings import hardware_settings
from stack.config.schema import ArenaConfig
from twin.mjpeg import MjpegServer
from twin.physics import TwinWorld
from twin.renderer import SyntheticCamera

log = logging.getLogger(__name__)


def routers(config: ArenaConfig) -> dict[str, dict[str, bytes]]:
    """The robots' modules of ``backend.hardware.xbee.addresses`` as they come from the factory (PAN ID 0,
    AP 0, 9600 baud), named for their robot (NI ``ROBOT1``)."""
    out = {}
    for k, (rid, address) in enumerate(sorted(hardware_settings(config).xbee.addresses.items())):
        value = int(address, 16)
        out[address] = {
            "SH": (value >> 32).to_bytes(4, "big"),
            "SL": (value & 0xFFFFFFFF).to_bytes(4, "big"),
            "MY": (0x1001 + k).to_bytes(2, "big"),
            "NI": f"ROBOT{rid}".encode(),
            "ID": bytes(8),
            "AP": bytes([0]),
            "BD": bytes([3]),
            "CE": bytes([0]),
            "DB": bytes([0x30 + k]),
        }
    return out


class DelayedFrames:
    """Frames held from their exposure until ``latency_s`` later, when the camera lets them go."""

    def __init__(self, latency_s: float) -> None:
        self.latency_s = latency_s
        self._held: deque[tuple[float, np.ndarray]] = deque()

    def expose(self, t_s: float, image: np.ndarray) -> None:
        self._held.append((t_s + self.latency_s, image))

    def due(self, t_s: float) -> list[np.ndarray]:
        """The frames whose time to leave has come by ``t_s``, oldest first."""
        out = []
        while self._held and self._held[0][0] <= t_s:
            out.append(self._held.popleft()[1])
        return out


class RealTimeTwin:
    def __init__(
        self,
        config: ArenaConfig,
        link: Path,
        *,
        camera_port: int = 0,
        escaped: bool = False,
        loss_prob: float = 0.0,
        delay_s: float = 0.002,
        seed: int = 0,
        firmware: Path | None = None,
    ) -> None:
        check_link(Path(link))  # before anything opens: a port, a stream
        self.config = config
        camera_seed, fleet_seed = np.random.SeedSequence(seed).spawn(2)
        if firmware is not None:
            # the boards' motors and wheel loops turn the wheels: the twin's own lag and dead
            # band would come on top of theirs
            robot = config.robot.model_copy(update={"motor_time_constant_s": 0.0, "motor_dead_band_rpm": 0.0})
            config = config.model_copy(update={"robot": robot})
        self._addresses = {
            address.upper(): int(rid) for rid, address in hardware_settings(config).xbee.addresses.items()
        }
        missing = [
            r.id for r in config.scenario.robots if str(r.id) not in hardware_settings(config).xbee.addresses
        ]
        if missing:
            raise ValueError(f"backend.hardware.xbee.addresses has no address for robots {missing}")
        self.world = TwinWorld(config, rng=np.random.default_rng(fleet_seed))
        self.fleet: FirmwareFleet | None = None
        """Every robot on its firmware in simavr (``firmware``), instead of the rules here."""
        if firmware is not None:
            ids = [int(i) for i in self.world.ids]
            volts = self.world.battery.volts()
            self.fleet = FirmwareFleet(
                config, ids, elf=Path(firmware), battery_v={rid: float(volts[k]) for k, rid in enumerate(ids)}
            )
        self.camera = SyntheticCamera(
            config, [int(i) for i in self.world.ids], np.random.default_rng(camera_seed)
        )
        try:
            self.stream = MjpegServer(port=camera_port)
        except BaseException:
            if self.fleet is not None:
                self.fleet.close()
            raise
        self._frames = DelayedFrames(config.timing.pose_latency_s)
        self._lock = threading.Lock()
        self._started = time.monotonic()
        self._next_battery_s = 0.0
        self._pending: list[tuple[float, int, float, float]] = []
        """Wheel setpoints as they arrived: (arrival [s since the start], robot, left, right)."""
        self._last_seq: dict[int, int] = {}
        self.rejected = 0
        self.emulator = CoordinatorEmulator(
            link,
            self._robot,
            escaped=escaped,
            loss_prob=loss_prob,
            delay_s=delay_s,
            seed=seed,
            routers=routers(config),
        )
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="realtime-twin", daemon=True)
        self._thread.start()

    @property
    def url(self) -> str:
        return self.stream.url

    @property
    def link(self) -> Path:
        return self.emulator.link

    def _robot(self, address: str, payload: bytes) -> bytes | None:
        """The robots' firmware: called on the emulator's thread."""
        rid = self._addresses.get(address.upper())
        if rid is None or rid not in self.world.ids:
            return None
        if self.fleet is not None:
            return self.fleet.handle(rid, payload)
        try:
            message = decode(payload)
        except ProtocolError as exc:
            self.rejected += 1
            log.warning("robot %d dropped a payload: %s", rid, exc)
            return None
        if isinstance(message, Wheels | Stop):
            last = self._last_seq.get(rid)
            if last is not None and 0 < (last - message.seq) % 65536 < 32768:
                return None  # older than what was applied: out of order
            self._last_seq[rid] = message.seq
            left, right = (message.left_rpm, message.right_rpm) if isinstance(message, Wheels) else (0.0, 0.0)
            with self._lock:
                self._pending.append((time.monotonic() - self._started, rid, left, right))
            return None
        if isinstance(message, BatteryRequest):
            with self._lock:
                volts = float(self.world.battery.volts()[self.world.index(rid)])
            return encode(BatteryReply(message.seq, volts))
        if isinstance(message, Ping):
            return encode(Pong(message.seq))
        return None

    def _run(self) -> None:
        period = 1.0 / self.config.camera.fps
        next_frame = 0.0
        while not self._stop.is_set():
            elapsed = time.monotonic() - self._started
            with self._lock:
                # Each setpoint takes effect at the time it arrived, as on the robot: a burst
                # of steps after this thread was held up must not run the firmware's watchdog
                # past commands that had come meanwhile.
                for arrived_s, rid, left, right in self._pending:
                    self._step_to(arrived_s)
                    self.world.command_wheels(rid, left, right)
                self._pending.clear()
                if self.fleet is not None:
                    self._follow_firmware(self.fleet)
                self._step_to(elapsed)
                poses, velocities = self.world.poses(), self.world.velocities()
            if elapsed >= next_frame:
                self._frames.expose(elapsed, self.camera.render(poses, velocities))
                next_frame += period
            for image in self._frames.due(elapsed):
                self.stream.publish(image)
            time.sleep(0.002)

    def _follow_firmware(self, fleet: FirmwareFleet) -> None:
        """The twin's wheels at the boards' wheel speeds; the boards' cells at the twin's."""
        for rid, (left, right) in fleet.wheel_rpm().items():
            self.world.command_wheels(rid, left, right)
        if self.world.time_s >= self._next_battery_s:
            volts = self.world.battery.volts()
            for k, rid in enumerate(self.world.ids):
                fleet.set_battery(int(rid), float(volts[k]))
            self._next_battery_s = self.world.time_s + 1.0

    def _step_to(self, t_s: float) -> None:
        steps = int((t_s - self.world.time_s) / self.world.step_s)
        if steps > 0:
            self.world.step(steps)

    def truth(self) -> np.ndarray:
        with self._lock:
            return self.world.poses()

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        self.emulator.close()
        if self.fleet is not None:
            self.fleet.close()
        self.stream.close()
