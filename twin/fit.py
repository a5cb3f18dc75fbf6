"""The twin fitted to a table's runs (``arena twin fit``): each wheel's rim speed (its radius
times its motor's gain, one number a wheel), the wheel loop's lag and dead band, and the pose
latency, so that the open-loop replay (:mod:`twin.replay`) of the runs on the twin built so
follows the table's poses.

The model is the twin's own drive without the engine (:mod:`twin.fit_model`). Every robot of
every run is fitted at once (its wheels its own, the lag and the latency the table's) by
``scipy.optimize.least_squares``, with a loss that weighs large misfits less
(:data:`ROBUST_SCALE_M`); the dead band by a scan over a grid, the others fitted
again at each of its values. The fit as a profile: :mod:`twin.fit_profile`.

Each value's uncertainty is one standard deviation from the Jacobian at the optimum, the
residuals' variance from their misfit. The residuals are taken as independent, which they
are not (the poses sampled over one wheel lag move together): the figures are a lower bound,
their spread over runs (``bench/bench_fit.py``) the honest one.

What poses cannot tell apart is left out, with the reason (:attr:`TableFit.not_identified`):
a wheel's radius from its motor's gain and from the wheels' slip (only their product moves
the robot: each wheel's product is written as its ``motor_gain`` over the nominal radius,
the slip as 0); the radio's latency from the pose latency (an open-loop replay sees their
sum: the pose latency is fitted over the scenario's ``radio.latency_s``); a dead band no
command fell in.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from stack.config.schema import ArenaConfig
from twin.fit_model import FitRun, Track, misfit, model_poses, run_tracks

DEAD_BAND_GRID_RPM = (0.0, 0.5, 1.0, 2.0, 3.0, 5.0, 8.0, 12.0, 20.0)
"""Dead bands the scan tries [RPM]."""
MIN_COMMANDS_IN_BAND = 20
"""Commands below a dead band that must have been sent for it to be told from none."""
LATENCY_STARTS_S = (0.0, 0.05, 0.1, 0.15, 0.2, 0.3)
"""Pose latencies the fit starts from (the best of these by misfit, the lag the config's)."""
MAX_LATENCY_S = 0.5
MAX_LAG_S = 0.5
RIM_BOUNDS = (0.5, 1.5)
"""A wheel's rim speed over the nominal one, the fit's bounds."""
ROBUST_SCALE_M = 0.001
"""Residuals past about this are weighed less than their square (scipy's ``soft_l1`` loss)
[m]: a robot that pushed against the table's edge for a while is off by centimetres for the
rest of its run, which no drive explains. On the fit's own synthetic table, such a run fitted
the wheels 4.8-7.2 % off by least squares, 0.25-0.67 % so; a run without one fits the same
(0.02 %), and a real-time emulated run's held-out replay within 2 % of least squares'."""


@dataclass(frozen=True)
class Fitted:
    value: float
    sigma: float | None
    """One standard deviation (None: a scan's value, see :attr:`interval`)."""
    interval: tuple[float, float] | None = None
    """A scan's bracket: the neighbours on its grid of the values whose misfit is within the
    residuals' variance of the best."""

    def as_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"value": round(self.value, 6)}
        out["sigma"] = None if self.sigma is None else float(f"{self.sigma:.3g}")
        if self.interval is not None:
            out["interval"] = [round(v, 6) for v in self.interval]
        return out


@dataclass(frozen=True)
class TableFit:
    runs: tuple[str, ...]
    """The runs fitted to (their folders)."""
    wheel_rim: dict[int, tuple[Fitted, Fitted]]
    """Robot id -> its (left, right) rim speed over the nominal one: radius x motor gain x
    (1 - slip), over the nominal radius."""
    motor_time_constant_s: Fitted
    pose_latency_s: Fitted
    motor_dead_band_rpm: Fitted | None
    """None: no command fell in a band the runs could tell (:attr:`not_identified` says)."""
    frame_spacing_s: float | None
    """The radio's pace, measured from the wheel frames it sent (None: the runs did not log them)."""
    not_identified: dict[str, str]
    """Config key -> why the runs cannot tell its value."""
    rms_before_mm: float
    """The model's position misfit over the drives with the config's values [mm]."""
    rms_after_mm: float
    samples: int
    """Poses compared."""
    wall_s: float
    step_s: float
    nominal_radius_m: float
    extra: dict[str, Any] = field(default_factory=dict)

    def as_json(self) -> dict[str, Any]:
        return {
            "runs": list(self.runs),
            "wheel_rim": {
                str(rid): [w.as_json() for w in wheels] for rid, wheels in sorted(self.wheel_rim.items())
            },
            "motor_time_constant_s": self.motor_time_constant_s.as_json(),
            "pose_latency_s": self.pose_latency_s.as_json(),
            "motor_dead_band_rpm": None
            if self.motor_dead_band_rpm is None
            else self.motor_dead_band_rpm.as_json(),
            "frame_spacing_s": None if self.frame_spacing_s is None else round(self.frame_spacing_s, 5),
            "not_identified": self.not_identified,
            "model_rms_before_mm": round(self.rms_before_mm, 4),
            "model_rms_after_mm": round(self.rms_after_mm, 4),
            "samples": self.samples,
            "wall_s": round(self.wall_s, 3),
        }


class FitError(ValueError):
    """The runs cannot be fitted; the message says why."""


def fit_table(config: ArenaConfig, runs: Sequence[FitRun], *, step_s: float) -> TableFit:
    """Fit the twin of ``config`` to ``runs`` (each run's robots' logs, replayed as the replay
    would replay them: as sent where they have wheel frames). ``step_s`` is the twin's
    physics step."""
    from scipy.optimize import least_squares

    wall = time.perf_counter()
    if not runs:
        raise FitError("no runs to fit")
    tracks = [t for run in runs for t in run_tracks(config, run, step_s)]
    if not tracks:
        raise FitError(
            f"no robot of {', '.join(r.name for r in runs)} was told to move: nothing to fit a drive to"
        )
    robots = sorted({t.robot_id for t in tracks})
    wheel_index = {rid: 2 * k for k, rid in enumerate(robots)}
    robot = config.robot
    geometry = (robot.wheel_radius_m, robot.wheel_base_m, robot.max_wheel_rpm)
    n_wheels = 2 * len(robots)
    samples = sum(len(t.seen_s) for t in tracks)

    def models(x: np.ndarray, dead_band_rpm: float) -> list[np.ndarray]:
        rims, lag_s, latency_s = x[:n_wheels], x[n_wheels], x[n_wheels + 1]
        return [
            model_poses(
                t, rims[wheel_index[t.robot_id] :][:2], lag_s, dead_band_rpm, latency_s, step_s, geometry
            )
            for t in tracks
        ]

    def residuals(x: np.ndarray, dead_band_rpm: float) -> np.ndarray:
        return np.concatenate(
            [misfit(m, t.pose) for m, t in zip(models(x, dead_band_rpm), tracks, strict=True)]
        )

    def position_rms_mm(x: np.ndarray, dead_band_rpm: float) -> float:
        off = [
            np.hypot(*(m[:, :2] - t.pose[:, :2]).T)
            for m, t in zip(models(x, dead_band_rpm), tracks, strict=True)
        ]
        return float(np.sqrt(np.mean(np.square(np.concatenate(off)))) * 1e3)

    nominal = _nominal_x(config, robots, n_wheels)
    before = position_rms_mm(nominal, robot.motor_dead_band_rpm)
    lower = np.r_[np.full(n_wheels, RIM_BOUNDS[0]), 0.0, 0.0]
    upper = np.r_[np.full(n_wheels, RIM_BOUNDS[1]), MAX_LAG_S, MAX_LATENCY_S]

    sparsity = _sparsity(tracks, wheel_index, n_wheels)

    def solve(x0: np.ndarray, dead_band_rpm: float) -> Any:
        return least_squares(
            residuals,
            x0,
            args=(dead_band_rpm,),
            bounds=(lower, upper),
            loss="soft_l1",
            f_scale=ROBUST_SCALE_M,
            x_scale="jac",
            diff_step=1e-4,
            jac_sparsity=sparsity,
        )

    start = nominal.copy()
    start[n_wheels] = max(robot.motor_time_constant_s, 0.01)
    costs = []
    for latency_s in LATENCY_STARTS_S:
        start[n_wheels + 1] = latency_s
        costs.append(float(np.sum(residuals(start, 0.0) ** 2)))
    start[n_wheels + 1] = LATENCY_STARTS_S[int(np.argmin(costs))]
    best = solve(start, 0.0)

    commands = np.abs(np.concatenate([t.rpm.ravel() for t in tracks]))
    commands = commands[commands > 0]
    scan = [(0.0, best)]
    variance0 = 2 * best.cost / max(len(best.fun) - len(best.x), 1)
    for band in DEAD_BAND_GRID_RPM[1:]:
        if np.count_nonzero(commands < band) == 0:
            continue  # no command below it: the same misfit as none
        scan.append((band, solve(scan[-1][1].x, band)))
        lowest = min(2 * s.cost for _, s in scan)
        if all(2 * s.cost > lowest + 25 * variance0 for _, s in scan[-2:]):
            break  # the misfit only grows from here
    band_costs = np.array([2 * s.cost for _, s in scan])
    k_best = int(np.argmin(band_costs))
    dead_band_rpm, best = scan[k_best]
    dof = max(len(best.fun) - len(best.x), 1)
    variance = 2 * best.cost / dof
    close = [
        band for (band, _), c in zip(scan, band_costs, strict=True) if c - band_costs[k_best] <= variance
    ]
    below = int(np.count_nonzero(commands < max(close)))
    not_identified = {
        "robot.wheel_slip": (
            "poses see a wheel's radius, its motor's gain and the slip only as their product: "
            "each wheel's product is its motor_gain over the nominal radius, the slip 0"
        ),
        "robot.units.<id>.wheel_radius_m": "apart from its motor's gain (see robot.wheel_slip)",
        "radio.latency_s": (
            "an open-loop replay sees the radio's latency and the pose latency as their sum: "
            "timing.pose_latency_s is fitted over the scenario's radio.latency_s"
        ),
    }
    dead_band: Fitted | None = None
    tried = max(band for band, _ in scan)
    if len(scan) < 2:
        smallest = f"{commands.min():.3g} RPM" if commands.size else "none"
        not_identified["robot.motor_dead_band_rpm"] = (
            f"no command below {DEAD_BAND_GRID_RPM[-1]:g} RPM but zero was sent (the smallest: {smallest}): "
            "a dead band below the commands sent does not show"
        )
    elif max(close) >= tried or below < MIN_COMMANDS_IN_BAND:
        not_identified["robot.motor_dead_band_rpm"] = (
            f"{np.count_nonzero(commands < tried)} of {commands.size} commands were below {tried:g} RPM "
            f"and the misfit is the same with a dead band from {min(close):g} to {max(close):g} RPM"
        )
    else:
        grid = [band for band, _ in scan]
        low = grid[max(grid.index(min(close)) - 1, 0)]
        high = grid[min(grid.index(max(close)) + 1, len(grid) - 1)]
        dead_band = Fitted(dead_band_rpm, None, (low, high))

    sigma = _sigmas(best.jac, variance)
    x = best.x
    wheel_rim = {
        rid: (
            Fitted(float(x[wheel_index[rid]]), sigma[wheel_index[rid]]),
            Fitted(float(x[wheel_index[rid] + 1]), sigma[wheel_index[rid] + 1]),
        )
        for rid in robots
    }
    never = sorted({log.robot_id for run in runs for log in run.logs} - set(robots))
    for rid in never:
        not_identified[f"robot.units.{rid}"] = "the robot was never told to move in these runs"
    return TableFit(
        runs=tuple(r.name for r in runs),
        wheel_rim=wheel_rim,
        motor_time_constant_s=Fitted(float(x[n_wheels]), sigma[n_wheels]),
        pose_latency_s=Fitted(float(x[n_wheels + 1]), sigma[n_wheels + 1]),
        motor_dead_band_rpm=dead_band,
        frame_spacing_s=_frame_spacing_s(runs),
        not_identified=not_identified,
        rms_before_mm=before,
        rms_after_mm=position_rms_mm(best.x, dead_band_rpm),
        samples=samples,
        wall_s=time.perf_counter() - wall,
        step_s=step_s,
        nominal_radius_m=robot.wheel_radius_m,
    )


def _sparsity(tracks: Sequence[Track], wheel_index: dict[int, int], n_wheels: int) -> np.ndarray:
    """Which parameters each residual depends on: its robot's wheels, the lag, the latency
    (so that one finite difference perturbs every robot's wheel at once)."""
    rows = []
    for t in tracks:
        block = np.zeros((3 * len(t.seen_s), n_wheels + 2), dtype=bool)
        k = wheel_index[t.robot_id]
        block[:, [k, k + 1, n_wheels, n_wheels + 1]] = True
        rows.append(block)
    return np.vstack(rows)


def _nominal_x(config: ArenaConfig, robots: list[int], n_wheels: int) -> np.ndarray:
    """The config's own values: each wheel's rim over the nominal (its unit's radius and
    gain, less the slip), the lag, the pose latency."""
    robot = config.robot
    rims = np.ones(n_wheels)
    for k, rid in enumerate(robots):
        unit = robot.units.get(str(rid))
        radius = np.array(
            unit.wheel_radius_m if unit and unit.wheel_radius_m else (robot.wheel_radius_m,) * 2
        )
        gain = np.array(unit.motor_gain if unit and unit.motor_gain else (1.0, 1.0))
        rims[2 * k : 2 * k + 2] = radius / robot.wheel_radius_m * gain * (1.0 - robot.wheel_slip)
    return np.r_[np.clip(rims, *RIM_BOUNDS), robot.motor_time_constant_s, config.timing.pose_latency_s]


def _sigmas(jac: Any, variance: float) -> list[float | None]:
    dense = jac.toarray() if hasattr(jac, "toarray") else np.asarray(jac)
    try:
        covariance = np.linalg.inv(dense.T @ dense) * variance
    except np.linalg.LinAlgError:
        return [None] * jac.shape[1]
    return [float(math.sqrt(v)) if v >= 0 else None for v in np.diag(covariance)]


def _frame_spacing_s(runs: Sequence[FitRun]) -> float | None:
    """The median time between two wheel frames of a round: the radio sends a round's frames
    robot after robot in the order of their ids, so a frame for a robot of a higher id than
    the one before it is the next of the same round (a gap of at most 0.1 s)."""
    gaps = []
    for run in runs:
        frames = [log.frames for log in run.logs if log.frames is not None]
        if not frames:
            continue
        t = np.concatenate([f.t_s for f in frames])
        ids = np.concatenate([np.full(len(f.t_s), f.robot_id) for f in frames])
        order = np.argsort(t, kind="stable")
        t, ids = t[order], ids[order]
        gap = np.diff(t)
        gaps.append(gap[(np.diff(ids) > 0) & (gap > 0) & (gap <= 0.1)])
    found = np.concatenate(gaps) if gaps else np.zeros(0)
    return float(np.median(found)) if found.size else None
