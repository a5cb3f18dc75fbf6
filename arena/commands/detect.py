"""``arena detect``: robot poses and obstacles from overhead images."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from arena.arguments import add_profile_argument
from arena.run_folders import output_folder, write_image
from stack.config.paths import DEFAULT_SCENARIO

if TYPE_CHECKING:
    import numpy as np

    from stack.perception.types import Observation


def configure(detect: argparse.ArgumentParser) -> None:
    detect.add_argument("images", nargs="+", type=Path, metavar="IMAGE")
    detect.add_argument(
        "--config", default=DEFAULT_SCENARIO, help="scenario name or TOML file (markers, camera, robot sizes)"
    )
    add_profile_argument(detect)
    detect.add_argument("--json", action="store_true", help="one JSON object per image and line")
    detect.add_argument("--annotate", type=Path, metavar="DIR", help="write annotated images here")
    detect.set_defaults(handler=run_detect)


def run_detect(args: argparse.Namespace) -> int:
    import cv2

    from stack.config import load_config
    from stack.messages import Frame
    from stack.occupancy import map_from_config
    from stack.perception.annotate import annotate
    from stack.perception.pipeline import Perception

    config = load_config(args.config, profile=args.profile)
    if args.annotate is not None:
        output_folder(args.annotate, "--annotate")
    failures = 0
    for path in args.images:
        image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED) if path.is_file() else None
        if image is None:
            reason = "no such file" if not path.exists() else "not an image OpenCV can read"
            print(f"arena detect: {path}: {reason}", file=sys.stderr)
            failures += 1
            continue
        image, refused = _eight_bit(image)
        if image is None:
            print(f"arena detect: {path}: {refused}", file=sys.stderr)
            failures += 1
            continue
        # Each image is calibrated from its own reference markers: a fresh pipeline.
        perception = Perception(config)
        observation = perception.process(Frame(image=image, t_s=0.0, index=0))
        error = None
        if not observation.calibrated:
            ids = ", ".join(str(i) for i in config.markers.reference_ids)
            error = (
                f"fewer than two reference markers (ids {ids}) found and no fixed calibration in the config: "
                "cannot map pixels to the table"
            )
            print(f"arena detect: {path}: {error}", file=sys.stderr)
            failures += 1
        if args.json:
            print(json.dumps(_as_json(path, observation, error)))
        else:
            _print_table(path, observation)
        if args.annotate is not None:
            occupancy = map_from_config(config, observation.obstacles) if observation.calibrated else None
            drawn = annotate(image, observation, perception.calibration, occupancy)
            try:
                write_image(args.annotate / f"{path.stem}_annotated.png", drawn)
            except OSError as exc:
                print(f"arena detect: {exc}", file=sys.stderr)
                failures += 1
    return 1 if failures else 0


def _eight_bit(image: np.ndarray) -> tuple[np.ndarray | None, str]:
    """The image as 8-bit grey or BGR, whatever depth and channels OpenCV read it with; or None
    and why it cannot be."""
    import cv2
    import numpy as np

    if image.ndim == 3 and image.shape[2] == 1:
        image = image[:, :, 0]
    if image.ndim == 3 and image.shape[2] not in (3, 4):
        return None, f"an image of {image.shape[2]} channels: expected grey, BGR or BGRA"
    if image.dtype == np.uint16:
        image = (image >> 8).astype(np.uint8)
    elif image.dtype in (np.float32, np.float64):
        image = np.clip(np.nan_to_num(image) * 255.0, 0, 255).astype(np.uint8)
    elif image.dtype != np.uint8:
        return None, f"an image of {image.dtype} pixels: expected 8 or 16 bits, or floats from 0 to 1"
    if image.ndim == 3 and image.shape[2] == 4:
        image = cv2.cvtColor(image, cv2.COLOR_BGRA2BGR)
    return image, ""


def _as_json(path: Path, observation: Observation, error: str | None) -> dict:
    import numpy as np

    out = {
        "image": path.name,
        "calibrated": observation.calibrated,
        "robots": [
            {"id": r.id, "x": round(r.x_m, 6), "y": round(r.y_m, 6), "heading": round(r.heading_rad, 6)}
            for r in sorted(observation.robots.values(), key=lambda r: r.id)
        ],
        "obstacles": [np.round(o, 5).tolist() for o in observation.obstacles],
        "ms": round(observation.elapsed_ms, 3),
    }
    if error is not None:
        out["error"] = error
    return out


def _print_table(path: Path, observation: Observation) -> None:
    from stack.geometry import polygon_area

    state = f"calibrated ({observation.calibration_source})" if observation.calibrated else "NOT calibrated"
    print(
        f"{path.name}: {state}, {len(observation.robots)} robots, {len(observation.obstacles)} obstacles, "
        f"{observation.elapsed_ms:.1f} ms"
    )
    for r in sorted(observation.robots.values(), key=lambda r: r.id):
        print(
            f"  robot {r.id:<3} x {r.x_m:7.4f} m  y {r.y_m:7.4f} m  "
            f"heading {math.degrees(r.heading_rad):7.2f} deg"
        )
    for k, outline in enumerate(observation.obstacles):
        centre = outline.mean(axis=0)
        print(
            f"  obstacle {k:<2} {len(outline):3d} vertices, area {polygon_area(outline) * 1e4:7.2f} cm^2, "
            f"around ({centre[0]:.3f}, {centre[1]:.3f}) m"
        )
