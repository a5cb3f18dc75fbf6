"""Seeded twin frames with their ground truth, and the scores perception is held to.

The quality set is the one issue 3's targets are measured on: 12 clean and 24
hard frames (noise, blur, lighting falloff, tilt, roll, motion blur) over
the four reference scenarios.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from stack.config import ArenaConfig, config_from_dict, load_config
from stack.geometry import obstacle_outline, wrap_angle
from twin.renderer import SyntheticCamera

SCENARIOS = ("four_robots", "geometric", "maze", "concave_rooms")


@dataclass
class TruthFrame:
    config: ArenaConfig
    image: np.ndarray
    poses: np.ndarray
    """(N, 3) true poses in the order of config.scenario.robots."""
    label: str


def variant(name: str, *, effects: dict | None = None, camera: dict | None = None) -> ArenaConfig:
    tree = load_config(name).model_dump(mode="json")
    tree["backend"]["twin"]["effects"].update(effects or {})
    tree["camera"].update(camera or {})
    return config_from_dict(tree, source=f"<{name} variant>")


def hard_variant(name: str, rng: np.random.Generator) -> ArenaConfig:
    return variant(
        name,
        effects={
            "noise_std": float(rng.uniform(3.0, 6.0)),
            "blur_sigma_px": float(rng.uniform(0.8, 1.5)),
            "lighting_falloff": float(rng.uniform(0.15, 0.35)),
            "motion_blur": True,
        },
        camera={
            "tilt_x_deg": float(rng.uniform(-1.5, 1.5)),
            "tilt_y_deg": float(rng.uniform(-1.5, 1.5)),
            "roll_deg": float(rng.uniform(-3.0, 3.0)),
        },
    )


def render_frames(config: ArenaConfig, n: int, rng: np.random.Generator, label: str) -> list[TruthFrame]:
    """n frames with the robots near their starts, at random headings, moving."""
    ids = [r.id for r in config.scenario.robots]
    camera = SyntheticCamera(config, ids, np.random.default_rng(rng.integers(1 << 31)))
    starts = np.array([r.start_xy_m for r in config.scenario.robots], dtype=float)
    frames = []
    for _ in range(n):
        poses = np.column_stack(
            [starts + rng.uniform(-0.015, 0.015, starts.shape), rng.uniform(-np.pi, np.pi, len(ids))]
        )
        speed = rng.uniform(0.0, 0.15, len(ids))
        direction = poses[:, 2]
        velocities = np.column_stack(
            [speed * np.cos(direction), speed * np.sin(direction), np.zeros(len(ids))]
        )
        frames.append(TruthFrame(config, camera.render(poses, velocities), poses, label))
    return frames


def quality_set(seed: int = 2026) -> list[TruthFrame]:
    """12 clean and 24 hard frames over the four reference scenarios."""
    rng = np.random.default_rng(seed)
    frames: list[TruthFrame] = []
    for name in SCENARIOS:
        frames += render_frames(variant(name), 3, rng, f"{name} clean")
        for k in range(2):
            frames += render_frames(hard_variant(name, rng), 3, rng, f"{name} hard {k}")
    return frames


def raster(polygons: list[np.ndarray], resolution_m: float = 0.0005) -> np.ndarray:
    """Polygons in table metres as a boolean mask of the 1.2 x 0.8 m table."""
    image = np.zeros((int(round(0.8 / resolution_m)), int(round(1.2 / resolution_m))), np.uint8)
    for polygon in polygons:
        cv2.fillPoly(image, [np.round((polygon / resolution_m - 0.5) * 16).astype(np.int32)], 1, shift=4)
    return image.astype(bool)


def true_obstacles(config: ArenaConfig) -> list[np.ndarray]:
    return [obstacle_outline(o) for o in config.scenario.obstacles]


@dataclass
class Scores:
    position_mm: np.ndarray
    heading_deg: np.ndarray
    iou: np.ndarray
    missing: list[tuple[str, int]]
    spurious: list[tuple[str, list[float]]]
    uncalibrated: list[str]
    missed_obstacles: list[tuple[str, int]]
    """(frame, obstacle index) of true obstacles less than 80 % covered by what was found."""

    def summary(self) -> dict[str, float]:
        return {
            "position_p95_mm": float(np.percentile(self.position_mm, 95))
            if len(self.position_mm)
            else np.nan,
            "heading_p95_deg": float(np.percentile(self.heading_deg, 95))
            if len(self.heading_deg)
            else np.nan,
            "iou_median": float(np.median(self.iou)),
            "iou_worst": float(self.iou.min()),
            "missing": float(len(self.missing)),
            "spurious": float(len(self.spurious)),
            "missed_obstacles": float(len(self.missed_obstacles)),
        }


def score(frames: list[TruthFrame], perceive) -> Scores:
    """Score ``perceive(frame) -> (robots {id: (x, y, heading)}, obstacles [outlines], calibrated)``."""
    position, heading, iou, missing, spurious, uncalibrated, missed = [], [], [], [], [], [], []
    for item in frames:
        robots, obstacles, calibrated = perceive(item)
        if not calibrated:
            uncalibrated.append(item.label)
        for j, robot in enumerate(item.config.scenario.robots):
            seen = robots.get(robot.id)
            if seen is None:
                missing.append((item.label, robot.id))
                continue
            position.append(np.hypot(seen[0] - item.poses[j, 0], seen[1] - item.poses[j, 1]) * 1e3)
            heading.append(abs(np.degrees(wrap_angle(seen[2] - item.poses[j, 2]))))
        truth = raster(true_obstacles(item.config))
        found = raster(obstacles)
        iou.append((truth & found).sum() / max((truth | found).sum(), 1))
        for outline in obstacles:
            alone = raster([outline])
            if (alone & truth).sum() < 0.8 * alone.sum():
                spurious.append((item.label, outline.mean(axis=0).round(3).tolist()))
        for k, outline in enumerate(true_obstacles(item.config)):
            alone = raster([outline])
            if (alone & found).sum() < 0.8 * alone.sum():
                missed.append((item.label, k))
    return Scores(
        np.array(position), np.array(heading), np.array(iou), missing, spurious, uncalibrated, missed
    )
