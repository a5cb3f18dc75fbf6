"""A table's fit (:func:`twin.fit.fit_table`) as a profile that lays over any scenario
(``--profile``): every fitted value with its uncertainty and the runs, and what was left out
and why, in comments."""

from __future__ import annotations

from twin.fit import Fitted, TableFit


def profile_toml(fit: TableFit, *, scenario: str) -> str:
    """The fit as a profile (``--profile``) that lays over any scenario: every fitted value
    with its uncertainty and the runs, and what was left out and why, in comments."""
    lines = [
        f"# Fitted by arena twin fit to {len(fit.runs)} run(s) of {scenario}: {', '.join(fit.runs)}",
        f"# ({fit.samples} poses; the model's position misfit {fit.rms_before_mm:.3f} mm with the config's "
        f"values, {fit.rms_after_mm:.3f} mm fitted).",
        "# Each value +- one standard deviation from the Jacobian at the optimum (residuals taken as",
        "# independent: a lower bound).",
        "# Not identified by these runs:",
    ]
    lines += [f"#   {key}: {why}" for key, why in fit.not_identified.items()]
    lag = fit.motor_time_constant_s
    lines += [
        "",
        "[robot]",
        f"motor_time_constant_s = {lag.value:.5f}    # +- {_sigma(lag)} s",
        "wheel_slip = 0.0",
    ]
    if fit.motor_dead_band_rpm is not None:
        band = fit.motor_dead_band_rpm
        assert band.interval is not None
        lines.append(
            f"motor_dead_band_rpm = {band.value:g}    # of a scan: between {band.interval[0]:g} and "
            f"{band.interval[1]:g} RPM"
        )
    radius = fit.nominal_radius_m
    for rid, (left, right) in sorted(fit.wheel_rim.items()):
        lines += [
            "",
            f"[robot.units.{rid}]",
            f"wheel_radius_m = [{radius:g}, {radius:g}]  # nominal: motor_gain is radius x gain",
            f"motor_gain = [{left.value:.5f}, {right.value:.5f}]    # +- {_sigma(left)}, {_sigma(right)}",
        ]
    latency = fit.pose_latency_s
    lines += ["", "[timing]", f"pose_latency_s = {latency.value:.5f}    # +- {_sigma(latency)} s"]
    if fit.frame_spacing_s is not None:
        lines += [
            "",
            "[radio]",
            f"frame_spacing_s = {fit.frame_spacing_s:.5f}  # measured: median gap of wheel frames",
        ]
    return "\n".join(lines) + "\n"


def _sigma(value: Fitted) -> str:
    return "?" if value.sigma is None else f"{value.sigma:.2g}"
