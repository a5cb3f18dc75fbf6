"""A camera profile: the ``[camera]`` table a lens calibration gives, as a TOML file that
``--profile FILE`` lays over any scenario."""

from __future__ import annotations

import datetime
from pathlib import Path

from run.folders import write_text_atomically
from stack.perception.lens_calibration import LensCalibration


def profile_text(calibration: LensCalibration, measured_from: str) -> str:
    """The profile's TOML: the measured keys, and comments saying what measured them."""
    when = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
    lines = [
        f"# A camera profile written by `arena calibrate camera` on {when}, from {measured_from}:",
        f"# {calibration.views_used} views, RMS reprojection error {calibration.rms_px:.3f} px, "
        f"{calibration.coverage.fraction:.0%} of the frame covered.",
        "# Lay it over a scenario with `--profile FILE` (run, detect, console, soak, hardware check).",
        "# The lens is measured at this resolution only: capture at the same one. For the twin, also",
        "# set height_m (the camera's height above the table [m]), which a lens calibration cannot see.",
    ]
    lines += [f"# warning: {w}" for w in calibration.warnings()]
    lines += ["", "[camera]"]
    for key, value in calibration.camera_table().items():
        lines.append(f"{key} = {value}" if isinstance(value, int) else f"{key} = {value:.9g}")
    return "\n".join(lines) + "\n"


def write_profile(calibration: LensCalibration, out: Path, measured_from: str) -> None:
    if out.suffix.lower() != ".toml":
        raise ValueError(f"{out}: a camera profile is a .toml file")
    out.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomically(out, profile_text(calibration, measured_from))
