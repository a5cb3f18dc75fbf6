"""The simulated radio: the coordinator's frames to the robots, paced, late and lossy.

Frames go out one after another with ``frame_spacing_s`` between them, as the
host drives the real XBee coordinator. Each arrives ``latency_s`` plus a
uniform jitter after it left, unless it is lost; either way its delivery status
comes back. A robot answers a battery request with a frame of its own.
"""

from __future__ import annotations

from collections.abc import Callable, Collection, Sequence

import numpy as np

from stack.config.schema import RadioConfig
from stack.messages import (
    BatteryReading,
    Delivery,
    DeliveryStatus,
    RadioReport,
    WheelCommand,
)
from twin.events import Event, EventQueue
from twin.physics import TwinWorld


class SimulatedRadio:
    """Implements :class:`stack.runtime.backend.Radio` over the twin's physics."""

    def __init__(
        self,
        config: RadioConfig,
        world: TwinWorld,
        events: EventQueue,
        rng: np.random.Generator,
        extra_latency_s: Callable[[float], float] | None = None,
    ) -> None:
        """``extra_latency_s(t)``: delay added to a frame that goes on the air at ``t`` (the
        soak's latency spikes); frames still arrive in the order they were sent."""
        self.config = config
        self._extra_latency_s = extra_latency_s
        self._last_arrival_s = 0.0
        self._world = world
        self._events = events
        self._rng = rng
        self._line_free_s = 0.0
        self._seq = 0
        self._queued: list[tuple[float, Event]] = []
        self._report = RadioReport()
        self._waiting_wheels: dict[int, tuple[float, int, list[WheelCommand]]] = {}
        self.sent = 0
        self.frames_lost = 0
        self.superseded = 0
        """Wheel commands that replaced a robot's frame before it went on the air."""
        self.failed_in_a_row = {int(rid): 0 for rid in world.ids}
        self._frames = {int(rid): [0, 0] for rid in world.ids}
        """Per robot: frames whose status came back, and of those, delivered."""

    # ---------------------------------------------------------- Radio API
    def send_wheels(self, commands: Sequence[WheelCommand]) -> list[int]:
        """Queue one wheel frame per robot. A robot's frame still waiting for the air
        takes the newer command instead of a second frame queueing behind it: the
        newest wish is the only one worth sending, and the queue cannot grow when a
        round of frames takes longer than a control period."""
        seqs = []
        now = self._world.time_s
        for command in commands:
            self._world.index(command.robot_id)  # unknown robots fail here, loudly
            waiting = self._waiting_wheels.get(command.robot_id)
            if waiting is not None and waiting[0] > now:
                waiting[2][0] = command
                self.superseded += 1
                seqs.append(waiting[1])
                continue
            holder = [command]

            def deliver(holder: list[WheelCommand] = holder) -> None:
                c = holder[0]
                self._world.command_wheels(c.robot_id, c.left_rpm, c.right_rpm)

            seq = self._transmit(command.robot_id, deliver)
            self._waiting_wheels[command.robot_id] = (self._queued[-1][0], seq, holder)
            seqs.append(seq)
        return seqs

    def request_battery(self, robot_id: int) -> None:
        self._world.index(robot_id)

        def robot_answers() -> None:
            volts = float(self._world.battery.volts()[self._world.index(robot_id)])
            if self._rng.random() >= self.config.loss_prob:
                reply_s = self._world.time_s + self._delay()
                reading = BatteryReading(robot_id=robot_id, volts=volts, t_s=reply_s)
                self._events.schedule(reply_s, lambda: self._report.batteries.append(reading))

        self._transmit(robot_id, robot_answers)

    def stop_all(self, robot_ids: Collection[int] | None = None) -> dict[int, int]:
        if robot_ids is not None:  # stops again for some: the first stop cleared the queue
            for rid in robot_ids:
                self._waiting_wheels.pop(rid, None)
            commands = [WheelCommand(int(rid), 0.0, 0.0) for rid in robot_ids]
            return dict(zip(robot_ids, self.send_wheels(commands), strict=True))
        now = self._world.time_s
        for start_s, event in self._queued:
            if start_s > now:
                event.cancelled = True
        # The frame on the air goes on to the end of its slot: a stop sent sooner could
        # arrive before it (latency jitter) and be overridden by the older command.
        on_air = [s + self.config.frame_spacing_s for s, e in self._queued if s <= now]
        self._queued = [(s, e) for s, e in self._queued if not e.cancelled]
        self._waiting_wheels.clear()
        self._line_free_s = max([now, *on_air])
        ids = [int(rid) for rid in self._world.ids]
        return dict(zip(ids, self.send_wheels([WheelCommand(rid, 0.0, 0.0) for rid in ids]), strict=True))

    def poll(self) -> RadioReport:
        report, self._report = self._report, RadioReport()
        return report

    def delivery_rates(self) -> dict[int, float]:
        return {rid: delivered / done if done else 1.0 for rid, (done, delivered) in self._frames.items()}

    def lost(self) -> str | None:
        """The twin's coordinator never goes away."""
        return None

    def unreachable(self) -> set[int]:
        limit = self.config.unreachable_after
        return {rid for rid, failed in self.failed_in_a_row.items() if failed >= limit}

    # ------------------------------------------------------------ internals
    def _delay(self) -> float:
        return self.config.latency_s + self._rng.uniform(0.0, self.config.latency_jitter_s)

    def _transmit(self, robot_id: int, deliver: Callable[[], None]) -> int:
        """Put one frame on the air at the next free slot; returns its sequence number."""
        now = self._world.time_s
        start_s = max(now, self._line_free_s)
        self._line_free_s = start_s + self.config.frame_spacing_s
        arrive_s = start_s + self._delay()
        if self._extra_latency_s is not None:
            arrive_s = max(arrive_s + self._extra_latency_s(start_s), self._last_arrival_s)
            self._last_arrival_s = arrive_s
        lost = self._rng.random() < self.config.loss_prob
        seq = self._seq
        self._seq += 1
        self.sent += 1

        def arrive() -> None:
            counts = self._frames[robot_id]
            counts[0] += 1
            if lost:
                self.frames_lost += 1
                self.failed_in_a_row[robot_id] += 1
            else:
                counts[1] += 1
                self.failed_in_a_row[robot_id] = 0
                deliver()
            status = DeliveryStatus(
                robot_id=robot_id,
                seq=seq,
                status=Delivery.LOST if lost else Delivery.SUCCESS,
                t_s=arrive_s,
            )
            self._report.statuses.append(status)

        event = self._events.schedule(arrive_s, arrive)
        spacing = self.config.frame_spacing_s
        self._queued = [(s, e) for s, e in self._queued if s + spacing > now]  # waiting, or on the air
        self._queued.append((start_s, event))
        return seq
