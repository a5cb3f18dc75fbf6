"""System identification of a robot's drive from a run's log: the motor's first-order lag, its
dead band, the loop's latency, and each wheel's gain (the fraction of a commanded speed its
rim reaches), so a lab can calibrate the twin to its own robots (``arena sysid``).

The log is a run's ``robot_<id>.csv``: the wheel speeds the stack commanded
(``left_rpm``, ``right_rpm``) and the poses it saw (``x_m``, ``y_m``,
``heading_unwrapped_rad``), row by row. The model from command to seen motion:

    command --dead band--> --latency--> --first-order lag (tau)--> x gain (per wheel) --> rim speed

A wheel's gain is its radius over the nominal one, times its motor's gain, times one
less its slip: from poses alone these are one number per wheel. ``wheel_slip`` is one
less the mean of the two; the twin's ``[robot.units]`` ``motor_gain`` the two about
that mean.

The wheel speeds seen are the poses' differences turned into wheels with the
robot's geometry. The latency found is everything between a command leaving
the stack and its motion showing in a pose: radio, on-board loop and the
pose's own age (for the twin: ``radio.latency_s`` plus ``timing.pose_latency_s``
plus about half the radio's jitter).

The fit: on a 1 ms grid, for each latency and dead band of a grid the lag and
each wheel's gain are fitted (a bounded scalar search on tau, the gains by least squares),
then the best point is polished by Nelder-Mead.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

GRID_S = 0.001
"""Resolution the commands are resampled to [s]."""
RPM_TO_RAD_S = 2 * math.pi / 60


@dataclass(frozen=True)
class DriveFit:
    motor_time_constant_s: float
    motor_dead_band_rpm: float
    latency_s: float
    wheel_slip: float
    """One less the mean of the two wheels' gains."""
    wheel_gain: tuple[float, float]
    """(left, right): the fraction of a commanded speed each wheel's rim reaches."""
    rms_error_rpm: float
    """Root-mean-square misfit of the seen wheel speeds [RPM]."""
    samples: int
    """Seen wheel speeds the fit used."""

    @property
    def motor_gain(self) -> tuple[float, float]:
        """The wheels' gains about their mean: ``[robot.units.<id>] motor_gain``, with
        ``robot.wheel_slip`` = :attr:`wheel_slip`, gives the twin this robot's rim speeds."""
        mean = (self.wheel_gain[0] + self.wheel_gain[1]) / 2
        return self.wheel_gain[0] / mean, self.wheel_gain[1] / mean

    def as_json(self) -> dict:
        out = {k: round(v, 6) if isinstance(v, float) else v for k, v in asdict(self).items()}
        out["wheel_gain"] = [round(g, 6) for g in self.wheel_gain]
        out["motor_gain"] = [round(g, 6) for g in self.motor_gain]
        return out


class SysidError(ValueError):
    """The log cannot be fitted; the message says why."""


def seen_wheels(
    t_s: np.ndarray, xy_m: np.ndarray, heading_rad: np.ndarray, wheel_radius_m: float, wheel_base_m: float
) -> tuple[tuple[np.ndarray, np.ndarray], np.ndarray]:
    """The (start, end) times of each interval between two pose updates, and the (K, 2) mean
    left/right wheel speeds over it [RPM] from the poses seen; rows that repeat a pose (a loop
    faster than its poses) are skipped."""
    change = np.r_[True, np.any(np.diff(xy_m, axis=0) != 0, axis=1) | (np.diff(heading_rad) != 0)]
    t, xy, heading = t_s[change], xy_m[change], heading_rad[change]
    dt = np.diff(t)
    keep = dt > 0
    step = np.diff(xy, axis=0)
    mid_heading = heading[:-1] + 0.5 * np.diff(heading)
    v = (step[:, 0] * np.cos(mid_heading) + step[:, 1] * np.sin(mid_heading))[keep] / dt[keep]
    w = np.diff(heading)[keep] / dt[keep]
    half = wheel_base_m / 2
    left = (v - w * half) / wheel_radius_m / RPM_TO_RAD_S
    right = (v + w * half) / wheel_radius_m / RPM_TO_RAD_S
    # a pose difference is the mean speed over its interval: the model is sampled there too
    return (t[:-1][keep], t[1:][keep]), np.column_stack([left, right])


def _lagged(u: np.ndarray, tau_s: float) -> np.ndarray:
    """First-order lag of the resampled commands (exact for piecewise-constant input)."""
    from scipy.signal import lfilter

    if tau_s <= GRID_S / 10:
        return u
    a = 1.0 - math.exp(-GRID_S / tau_s)
    return lfilter([a], [1.0, -(1.0 - a)], u, axis=0)


def fit_drive(
    t_s: np.ndarray,
    commanded_rpm: np.ndarray,
    xy_m: np.ndarray,
    heading_rad: np.ndarray,
    *,
    wheel_radius_m: float,
    wheel_base_m: float,
    max_latency_s: float = 0.3,
    max_dead_band_rpm: float = 30.0,
) -> DriveFit:
    """Fit the drive model to one robot's log: ``t_s`` (T,), the commanded (T, 2) wheel speeds
    [RPM] (each in force until the next row), the seen (T, 2) positions and (T,) unwrapped
    headings."""
    from scipy.optimize import minimize, minimize_scalar

    if len(t_s) < 50:
        raise SysidError(f"{len(t_s)} rows: too few to fit (a drive of a few seconds at least)")
    (t0, t1), seen = seen_wheels(t_s, xy_m, heading_rad, wheel_radius_m, wheel_base_m)
    if len(seen) < 20 or not np.any(np.abs(seen) > 1.0):
        raise SysidError("the robot hardly moved in this log: nothing to fit")
    grid = np.arange(t_s[0], t_s[-1], GRID_S)
    index = np.clip(np.searchsorted(t_s, grid, side="right") - 1, 0, len(t_s) - 1)
    commands = commanded_rpm[index]
    start = np.searchsorted(grid, t0)
    stop = np.searchsorted(grid, t1)

    def misfit(latency_s: float, dead_rpm: float, tau_s: float) -> tuple[float, np.ndarray]:
        """Sum of squared errors at each wheel's best gain, and those (2,) gains."""
        u = np.where(np.abs(commands) < dead_rpm, 0.0, commands)
        shift = int(round(latency_s / GRID_S))
        u = np.vstack([np.zeros((shift, 2)), u[: len(u) - shift]]) if shift else u
        y = np.cumsum(np.vstack([np.zeros((1, 2)), _lagged(u, tau_s)]), axis=0)
        # mean model speed over each seen interval
        span = np.maximum(stop - start, 1)[:, None]
        model = (y[np.minimum(stop, len(y) - 1)] - y[np.minimum(start, len(y) - 1)]) / span
        denom = np.sum(model * model, axis=0)
        grip = np.where(denom > 0, np.sum(model * seen, axis=0) / np.maximum(denom, 1e-300), 1.0)
        residual = seen - grip * model
        return float(np.sum(residual * residual)), grip

    def best_tau(latency_s: float, dead_rpm: float) -> tuple[float, float]:
        found = minimize_scalar(
            lambda log_tau: misfit(latency_s, dead_rpm, math.exp(log_tau))[0],
            bounds=(math.log(0.002), math.log(1.0)),
            method="bounded",
            options={"xatol": 0.05},
        )
        return float(found.fun), math.exp(float(found.x))

    candidates = []
    for latency in np.arange(0.0, max_latency_s + 1e-9, 0.02):
        for dead in np.linspace(0.0, max_dead_band_rpm, 5):
            sse, tau = best_tau(float(latency), float(dead))
            candidates.append((sse, float(latency), float(dead), tau))
    _, latency0, dead0, tau0 = min(candidates)
    polished = minimize(
        lambda p: misfit(max(p[0], 0.0), max(p[1], 0.0), math.exp(p[2]))[0],
        x0=[latency0, dead0, math.log(tau0)],
        method="Nelder-Mead",
        options={"xatol": 1e-3, "fatol": 1e-6, "initial_simplex": _simplex(latency0, dead0, tau0)},
    )
    latency, dead = max(float(polished.x[0]), 0.0), max(float(polished.x[1]), 0.0)
    tau = math.exp(float(polished.x[2]))
    sse, grip = misfit(latency, dead, tau)
    return DriveFit(
        motor_time_constant_s=tau,
        motor_dead_band_rpm=dead,
        latency_s=latency,
        wheel_slip=1.0 - float(grip.mean()),
        wheel_gain=(float(grip[0]), float(grip[1])),
        rms_error_rpm=math.sqrt(sse / seen.size),
        samples=len(seen),
    )


def _simplex(latency_s: float, dead_rpm: float, tau_s: float) -> np.ndarray:
    start = np.array([latency_s, dead_rpm, math.log(tau_s)])
    return np.vstack([start, start + [0.02, 0.0, 0.0], start + [0.0, 4.0, 0.0], start + [0.0, 0.0, 0.3]])
