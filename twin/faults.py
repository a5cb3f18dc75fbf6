"""The faults of one episode, drawn from ``[backend.twin.faults]`` and a seed: what goes wrong, when.

Per-episode values (a frame-drop and a radio-loss probability, wheel slip, each
robot's battery sag) are drawn once; windows (camera stalls, marker
occlusions, radio latency spikes) come as a Poisson process on the simulated
clock, drawn as time reaches them, so an episode of any length has them all
the way through. Every window that opened is kept, for the soak's count and
its stop checks.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass, field

import numpy as np

from stack.config.schema import ArenaConfig
from twin.settings import FaultConfig


@dataclass(frozen=True, slots=True)
class Window:
    start_s: float
    end_s: float
    robot_id: int | None = None
    """The robot it hides (occlusions); None for the whole fleet."""
    extra_s: float = 0.0
    """Latency spikes: the delay they add [s]."""

    def covers(self, t_s: float) -> bool:
        return self.start_s <= t_s < self.end_s


@dataclass
class WindowProcess:
    """Windows opening at ``rate_per_s`` (exponential gaps), each lasting a duration drawn
    from ``span_s``, drawn as the times asked about reach them."""

    rate_per_s: float
    span_s: tuple[float, float]
    rng: np.random.Generator
    robot_id: int | None = None
    extra_span_s: tuple[float, float] = (0.0, 0.0)
    opened: list[Window] = field(default_factory=list)
    _starts: list[float] = field(default_factory=list)
    _next: Window | None = None

    def __post_init__(self) -> None:
        self._next = self._draw(0.0) if self.rate_per_s > 0 else None

    def _draw(self, after_s: float) -> Window:
        start = after_s + float(self.rng.exponential(1.0 / self.rate_per_s))
        length = float(self.rng.uniform(*self.span_s))
        extra = float(self.rng.uniform(*self.extra_span_s))
        return Window(start, start + length, self.robot_id, extra)

    def at(self, t_s: float) -> Window | None:
        """The window open at ``t_s``, if any."""
        while self._next is not None and self._next.start_s <= t_s:
            self.opened.append(self._next)
            self._starts.append(self._next.start_s)
            self._next = self._draw(self._next.end_s)
        k = bisect.bisect_right(self._starts, t_s) - 1
        return self.opened[k] if k >= 0 and self.opened[k].covers(t_s) else None


class EpisodeFaults:
    """What goes wrong in one episode; the twin asks it at each exposure and transmission."""

    def __init__(self, faults: FaultConfig, robot_ids: list[int], seed: int) -> None:
        rng = np.random.default_rng(np.random.SeedSequence([seed, 0xFA17]))
        self.config = faults
        self.frame_drop_prob = float(rng.uniform(*faults.frame_drop_prob))
        self.radio_loss_prob = float(rng.uniform(*faults.radio_loss_prob))
        self.wheel_slip = float(rng.uniform(*faults.wheel_slip))
        self.battery_sag = {rid: float(rng.uniform(*faults.battery_sag)) for rid in robot_ids}
        per_s = 1.0 / 60.0
        stall, occlusion, spike, frames = rng.spawn(4)
        self._frames = frames
        self.frames_dropped = 0
        """Exposures lost to the drawn drop probability."""
        self.frames_stalled = 0
        """Exposures lost to stalls."""
        self.stalls = WindowProcess(faults.stalls_per_min * per_s, faults.stall_s, stall)
        self.occlusions = [
            WindowProcess(faults.occlusions_per_min * per_s, faults.occlusion_s, r, rid)
            for rid, r in zip(robot_ids, occlusion.spawn(len(robot_ids)), strict=True)
        ]
        self.spikes = WindowProcess(
            faults.latency_spikes_per_min * per_s,
            faults.latency_spike_s,
            spike,
            extra_span_s=faults.latency_spike_extra_s,
        )

    def apply(self, config: ArenaConfig) -> ArenaConfig:
        """The config with this episode's radio loss and wheel slip (where the profile sets
        them); the twin is built from it."""
        radio, robot = config.radio, config.robot
        if self.config.radio_loss_prob[1] > 0:
            radio = radio.model_copy(update={"loss_prob": self.radio_loss_prob})
        if self.config.wheel_slip[1] > 0:
            robot = robot.model_copy(update={"wheel_slip": self.wheel_slip})
        return config.model_copy(update={"radio": radio, "robot": robot})

    def drops(self, t_s: float) -> bool:
        """Whether the exposure at ``t_s`` is lost to a stall or a drop (and count it)."""
        if self.stalls.at(t_s) is not None:
            self.frames_stalled += 1
            return True
        dropped = bool(self._frames.random() < self.frame_drop_prob)
        self.frames_dropped += dropped
        return dropped

    def hidden(self, t_s: float) -> set[int]:
        """Robots whose marker is occluded at ``t_s``."""
        open_now = (p.at(t_s) for p in self.occlusions)
        return {w.robot_id for w in open_now if w is not None and w.robot_id is not None}

    def extra_latency_s(self, t_s: float) -> float:
        spike = self.spikes.at(t_s)
        return 0.0 if spike is None else spike.extra_s

    def windows(self, until_s: float) -> dict[str, list[Window]]:
        """Every window that opened before ``until_s``, by kind."""
        for process in (self.stalls, self.spikes, *self.occlusions):
            process.at(until_s)
        occluded = sorted((w for p in self.occlusions for w in p.opened), key=lambda w: w.start_s)
        return {
            "stall": [w for w in self.stalls.opened if w.start_s < until_s],
            "occlusion": [w for w in occluded if w.start_s < until_s],
            "latency_spike": [w for w in self.spikes.opened if w.start_s < until_s],
        }
