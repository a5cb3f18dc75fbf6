"""Checks that need more than one value of the config tree.

Each check yields ``(dotted key, message)``; the loader turns the first into a
:class:`ConfigError` naming the file that set the key.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np

from stack.config.plugin_tables import plugin_errors
from stack.config.schema import ArenaConfig
from stack.geometry import obstacle_outline, polygon_is_simple, signed_distance_to_polygon


def semantic_errors(config: ArenaConfig) -> list[tuple[str, str]]:
    return [
        *plugin_errors(config),
        *_battery(config),
        *_obstacles(config),
        *_robots(config),
        *_units(config),
        *_timing(config),
    ]


def _timing(config: ArenaConfig) -> Iterator[tuple[str, str]]:
    timing, fps = config.timing, config.camera.fps
    if timing.perception_rate_hz is not None and timing.perception_rate_hz > fps:
        yield (
            "timing.perception_rate_hz",
            f"expected at most the camera's {fps} frames/s, got {timing.perception_rate_hz}",
        )
    if timing.pose_prediction == "now" and timing.control_period_s is None:
        yield (
            "timing.pose_prediction",
            '"now" needs timing.control_period_s: that prediction runs between pose updates',
        )


def _battery(config: ArenaConfig) -> Iterator[tuple[str, str]]:
    battery = config.robot.battery
    if battery.full_v <= battery.empty_v:
        yield (
            "robot.battery.full_v",
            f"expected more than empty_v = {battery.empty_v} V, got {battery.full_v} V",
        )


def _obstacles(config: ArenaConfig) -> Iterator[tuple[str, str]]:
    width, height = config.table.width_m, config.table.height_m
    for i, obstacle in enumerate(config.scenario.obstacles):
        key = f"scenario.obstacles[{i}]"
        outline = obstacle_outline(obstacle)
        if obstacle.kind == "polygon" and not polygon_is_simple(outline):
            yield key + ".points_m", "expected a polygon whose edges do not cross"
            continue
        low, high = outline.min(axis=0), outline.max(axis=0)
        if low[0] < 0 or low[1] < 0 or high[0] > width or high[1] > height:
            yield (
                key,
                f"obstacle reaches off the table: spans x {low[0]:.3f}..{high[0]:.3f} m, "
                f"y {low[1]:.3f}..{high[1]:.3f} m; the table is {width} x {height} m",
            )


def _units(config: ArenaConfig) -> Iterator[tuple[str, str]]:
    """``[robot.units.<id>]``: each key a robot's id, as the markers number them."""
    for key in config.robot.units:
        if not (key.isdigit() and int(key) <= 1023):
            yield (
                f"robot.units.{key}",
                "expected a robot's id (a marker id from 0 to 1023) as the table's name",
            )


def _robots(config: ArenaConfig) -> Iterator[tuple[str, str]]:
    width, height = config.table.width_m, config.table.height_m
    body_radius = config.robot.body_size_m * math.sqrt(0.5)
    outlines = [obstacle_outline(o) for o in config.scenario.obstacles]
    seen: dict[int, int] = {}
    starts: list[np.ndarray] = []
    for i, robot in enumerate(config.scenario.robots):
        key = f"scenario.robots[{i}]"
        if robot.id in seen:
            yield key + ".id", f"robot id {robot.id} is used twice (also robots[{seen[robot.id]}])"
        seen.setdefault(robot.id, i)
        if robot.id in config.markers.reference_ids:
            yield key + ".id", f"robot id {robot.id} is a reference marker id"
        for field, xy in (("start_xy_m", robot.start_xy_m), ("goal_xy_m", robot.goal_xy_m)):
            if xy is None:
                continue
            x, y = xy
            if not (0 <= x <= width and 0 <= y <= height):
                yield (
                    f"{key}.{field}",
                    f"expected a point on the {width} x {height} m table, got ({x}, {y})",
                )
        start = np.asarray(robot.start_xy_m)
        half = config.robot.body_size_m / 2
        if not (half <= start[0] <= width - half and half <= start[1] <= height - half):
            yield f"{key}.start_xy_m", "the robot's body would stick out over the table edge"
        for j, outline in enumerate(outlines):
            gap = signed_distance_to_polygon(start, outline)
            if gap < body_radius:
                yield (
                    f"{key}.start_xy_m",
                    f"the robot's body overlaps obstacles[{j}] "
                    f"(centre {gap:+.3f} m from its edge, needs {body_radius:.3f} m)",
                )
        for j, other in enumerate(starts):
            gap = float(np.linalg.norm(start - other))
            if gap < 2 * body_radius:
                yield (
                    f"{key}.start_xy_m",
                    f"the robot's body overlaps robots[{j}] ({gap:.3f} m apart, "
                    f"needs {2 * body_radius:.3f} m)",
                )
        starts.append(start)
