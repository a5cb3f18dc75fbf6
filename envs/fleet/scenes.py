"""A table's episode: its obstacles (as the kernel's circles and convex pieces, and as a
distance field), and its robots' starts and goals, drawn from the table's generator.

Layouts:

- ``"random"``: ``obstacles`` random circles and boxes (:func:`envs.navigate.random_obstacles`),
  then each robot a start and a goal in free space, away from the obstacles and the other
  robots' starts and goals;
- ``"antipodal"``: the robots on a circle about the table's centre (radius and rotation
  drawn, no obstacles), each sent to the point opposite; where the table's robots do not fit
  on the largest circle, a random table instead;
- ``"mixed"``: either of the two, even odds per episode;
- a scenario's name or file: its obstacles, starts and goals, as they are.

A robot whose episode ended while its table's goes on starts again in free space
(:func:`respawn`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pymunk.autogeometry
from pydantic import TypeAdapter

from envs.fleet.model import MAP_RESOLUTION_M
from envs.navigate import random_obstacles
from stack.config.schema import ArenaConfig, CircleObstacle, Obstacle
from stack.geometry import obstacle_outline
from stack.occupancy import build_map

LAYOUTS = ("random", "antipodal", "mixed")
MAX_CIRCLES = 8
MAX_PIECES = 24
MAX_VERTICES = 8
START_CLEARANCE_M = 0.03
"""A start or a goal is this far from every obstacle and edge, beyond the robot's radius."""
ROBOT_SPACING_M = (0.09, 0.12)
"""Starts (and goals) at least this far apart: two robots' circles and 3.5 cm where the
table has room for it, down to 0.5 cm on a crowded one (:func:`spacing_m`)."""
MIN_TRIP_M = 0.3
RING_SPACING_M = 0.11
"""Neighbours on an antipodal ring at least this far apart (antipodal_16's: 11.7 cm)."""
RING_RADII_M = (0.2, 0.35)


@dataclass
class TableScene:
    """One table's episode."""

    circles: np.ndarray
    """(C, 3): x, y, radius [m]."""
    pieces: list[np.ndarray]
    """The other obstacles' convex pieces (as the twin decomposes them), counter-clockwise."""
    clearance: np.ndarray
    """(H, W) float32: the distance field of the obstacles and edges [m]."""
    starts: np.ndarray
    """(N, 3): x, y, heading."""
    goals: np.ndarray
    """(N, 2)."""


def obstacle_arrays(obstacles: list[Obstacle]) -> tuple[np.ndarray, list[np.ndarray]]:
    """Circles as (C, 3) rows; every other obstacle as the convex pieces the twin builds."""
    circles, pieces = [], []
    for obstacle in obstacles:
        if isinstance(obstacle, CircleObstacle):
            circles.append([*obstacle.center_m, obstacle.radius_m])
            continue
        outline = [tuple(p) for p in obstacle_outline(obstacle)]
        for piece in pymunk.autogeometry.convex_decomposition(outline + [outline[0]], 1e-6):
            points = np.array([(p[0], p[1]) for p in piece], dtype=float)
            if len(points) > 1 and np.allclose(points[0], points[-1]):
                points = points[:-1]
            x, y = points[:, 0], points[:, 1]
            if np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)) < 0:
                points = points[::-1]
            if len(points) > MAX_VERTICES:
                raise ValueError(f"FleetNavigate: an obstacle piece of {len(points)} vertices (at most 8)")
            pieces.append(np.ascontiguousarray(points))
    if len(circles) > MAX_CIRCLES or len(pieces) > MAX_PIECES:
        raise ValueError(
            f"FleetNavigate: {len(circles)} circles and {len(pieces)} convex pieces on a table "
            f"(at most {MAX_CIRCLES} and {MAX_PIECES})"
        )
    return np.array(circles, dtype=float).reshape(-1, 3), pieces


def distance_field(config: ArenaConfig, obstacles: list[Obstacle]) -> np.ndarray:
    table = config.table
    occupancy = build_map(
        [obstacle_outline(o) for o in obstacles],
        width_m=table.width_m,
        height_m=table.height_m,
        resolution_m=MAP_RESOLUTION_M,
        guard_m=0.0,
    )
    return np.ascontiguousarray(occupancy.clearance_m, dtype=np.float32)


def clearance_at(clearance: np.ndarray, points: np.ndarray) -> np.ndarray:
    """The field's value at (K, 2) points (their cells'), zero off the table."""
    rows, cols = clearance.shape
    c = np.floor(points[:, 0] / MAP_RESOLUTION_M).astype(int)
    r = np.floor(points[:, 1] / MAP_RESOLUTION_M).astype(int)
    inside = (c >= 0) & (r >= 0) & (c < cols) & (r < rows)
    out = np.zeros(len(points))
    out[inside] = clearance[r[inside], c[inside]]
    return out


def free_point(
    rng: np.random.Generator,
    config: ArenaConfig,
    clearance: np.ndarray,
    away_from: np.ndarray,
    spacing: float,
    radius_m: float,
) -> np.ndarray:
    """A point clear of the obstacles and edges by ``radius_m`` and the start clearance, and
    ``spacing`` [m] from each of ``away_from`` (K, 2); drawn in batches from ``rng``."""
    table = config.table
    for _ in range(200):
        candidates = rng.uniform([0.0, 0.0], [table.width_m, table.height_m], (64, 2))
        ok = clearance_at(clearance, candidates) >= radius_m + START_CLEARANCE_M
        if len(away_from):
            gaps = np.hypot(*(candidates[:, None, :] - away_from[None, :, :]).transpose(2, 0, 1))
            ok &= gaps.min(axis=1) >= spacing
        if ok.any():
            return candidates[np.argmax(ok)]
    raise ValueError(
        f"FleetNavigate: no free point {spacing:.3f} m from {len(away_from)} robots on the table: "
        "fewer robots a table, or fewer obstacles"
    )


def spacing_m(config: ArenaConfig, robots: int) -> float:
    """How far apart a table's starts (and goals) are drawn: at most 40 % of the table covered
    by the robots' spacing discs, which random draws reach."""
    low, high = ROBOT_SPACING_M
    area = config.table.width_m * config.table.height_m
    return float(np.clip(math.sqrt(0.4 * area / max(robots, 1)), low, high))


def random_scene(
    rng: np.random.Generator, config: ArenaConfig, robots: int, obstacles: int, radius_m: float
) -> TableScene:
    drawn = random_obstacles(rng, obstacles, config) if obstacles else []
    models = [_obstacle(d) for d in drawn]
    circles, pieces = obstacle_arrays(models)
    clearance = distance_field(config, models)
    starts = np.zeros((robots, 3))
    goals = np.zeros((robots, 2))
    spacing = spacing_m(config, robots)
    for i in range(robots):
        starts[i, :2], goals[i] = start_and_goal(
            rng, config, clearance, starts[:i, :2], goals[:i], radius_m, spacing
        )
    starts[:, 2] = rng.uniform(-math.pi, math.pi, robots)
    return TableScene(circles, pieces, clearance, starts, goals)


def start_and_goal(
    rng: np.random.Generator,
    config: ArenaConfig,
    clearance: np.ndarray,
    others_xy: np.ndarray,
    others_goals: np.ndarray,
    radius_m: float,
    spacing: float,
) -> tuple[np.ndarray, np.ndarray]:
    """A start ``spacing`` [m] from the others' positions and a goal as far from their goals,
    at least ``MIN_TRIP_M`` from the start."""
    start = free_point(rng, config, clearance, others_xy, spacing, radius_m)
    for _ in range(50):
        goal = free_point(rng, config, clearance, others_goals, spacing, radius_m)
        if np.hypot(*(goal - start)) >= MIN_TRIP_M:
            return start, goal
    return start, goal


def antipodal_scene(rng: np.random.Generator, config: ArenaConfig, robots: int) -> TableScene | None:
    """The robots on a ring about the centre, each to the point opposite; None where they do
    not fit on the largest ring."""
    low, high = RING_RADII_M
    high = min(high, 0.5 * config.table.height_m - 0.06)
    least = RING_SPACING_M / (2 * math.sin(math.pi / robots)) if robots > 1 else low
    if least > high:
        return None
    radius = rng.uniform(max(low, least), high)
    turn = rng.uniform(0, 2 * math.pi)
    angles = turn + 2 * math.pi * np.arange(robots) / robots
    centre = np.array([config.table.width_m / 2, config.table.height_m / 2])
    ring = centre + radius * np.column_stack([np.cos(angles), np.sin(angles)])
    starts = np.column_stack([ring, angles + math.pi])
    starts[:, 2] = math.pi - (math.pi - starts[:, 2]) % (2 * math.pi)
    return TableScene(np.zeros((0, 3)), [], distance_field(config, []), starts, 2 * centre - ring)


def scenario_scene(config: ArenaConfig, robots: int) -> TableScene:
    placements = config.scenario.robots
    if len(placements) != robots or any(p.goal_xy_m is None for p in placements):
        raise ValueError(
            f"FleetNavigate: scenario {config.scenario.name!r} has {len(placements)} robots "
            f"(every one with a goal needed), robots_per_table is {robots}"
        )
    circles, pieces = obstacle_arrays(list(config.scenario.obstacles))
    starts = np.array([[*p.start_xy_m, math.radians(p.start_heading_deg)] for p in placements])
    starts[:, 2] = math.pi - (math.pi - starts[:, 2]) % (2 * math.pi)
    goals = np.array([p.goal_xy_m for p in placements], dtype=float)
    return TableScene(circles, pieces, distance_field(config, list(config.scenario.obstacles)), starts, goals)


def draw_scene(
    rng: np.random.Generator, config: ArenaConfig, layout: str, robots: int, obstacles: int, radius_m: float
) -> TableScene:
    """A table's next episode as ``layout`` says (a scenario's config for a scenario layout)."""
    if layout not in LAYOUTS:
        return scenario_scene(config, robots)
    if layout == "antipodal" or (layout == "mixed" and rng.random() < 0.5):
        ring = antipodal_scene(rng, config, robots)
        if ring is not None:
            return ring
    return random_scene(rng, config, robots, obstacles, radius_m)


_OBSTACLE = TypeAdapter(Obstacle)


def _obstacle(drawn: dict) -> Obstacle:
    return _OBSTACLE.validate_python(drawn, strict=False)
