"""``arena plan``: one route on a map image or a scenario, as JSON or a picture."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

from arena.arguments import finite, positive, seed, whole
from arena.errors import UsageError
from arena.run_folders import image_file, write_image
from stack.config.paths import DEFAULT_SCENARIO
from stack.planning.registry import PLANNERS

if TYPE_CHECKING:
    import numpy as np

    from stack.occupancy import OccupancyMap
    from stack.planning.result import PlanResult


def configure(plan: argparse.ArgumentParser) -> None:
    source = plan.add_mutually_exclusive_group(required=True)
    source.add_argument("--map", type=Path, metavar="PNG", help="map image: pixels below 128 are obstacles")
    source.add_argument("--scenario", metavar="FILE", help="scenario name or TOML file (its obstacles)")
    plan.add_argument("--start", type=_point, metavar="X,Y", help="start [m] (default: the scenario's robot)")
    plan.add_argument("--goal", type=_point, metavar="X,Y", help="goal [m] (default: the scenario's robot)")
    plan.add_argument(
        "--robot",
        type=whole(0, 2**31, " (a robot id)"),
        help="with --scenario: whose start and goal to use (default: the first)",
    )
    plan.add_argument("--planner", choices=PLANNERS.names())
    plan.add_argument("--nodes", type=whole(2, MAX_NODES, " nodes"), help="N, the tree's size")
    plan.add_argument("--epsilon", type=positive, metavar="M", help="longest edge [m]")
    plan.add_argument("--radius", type=positive, metavar="M", help="R, the rewiring radius [m]")
    plan.add_argument("--shrinking-radius", action="store_true", help="Karaman-Frazzoli radius instead of R")
    plan.add_argument("--time-limit", type=positive, metavar="S", help="stop growing after S seconds")
    plan.add_argument("--margin", type=_margin, metavar="M", help="guard band beyond the robot radius [m]")
    plan.add_argument("--no-shortcut", action="store_true", help="keep the tree's route as it is")
    plan.add_argument("--smooth", action="store_true", help="round the route's corners")
    plan.add_argument(
        "--scale", type=positive, metavar="PX_PER_M", help="map image scale (default width/1.20 m)"
    )
    plan.add_argument("--seed", type=seed, default=0)
    plan.add_argument("--config", default=DEFAULT_SCENARIO, help="config for robot size and planner defaults")
    plan.add_argument("--json", action="store_true", help="print the result as JSON")
    plan.add_argument("--image", type=Path, metavar="OUT.png", help="draw the tree and the route")
    plan.set_defaults(handler=run_plan)


def _point(text: str) -> tuple[float, float]:
    try:
        x, y = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected X,Y in metres, got {text!r}") from None
    return x, y


MAX_NODES = 200_000
"""The largest tree the command grows (about 20 MB; a billion nodes would take all memory)."""


def _margin(text: str) -> float:
    value = finite(text)
    if not 0 <= value <= 0.5:
        raise argparse.ArgumentTypeError(
            f"expected a margin from 0 to 0.5 m, got {text} (a negative one would let routes touch obstacles)"
        )
    return value


def map_from_image(
    path: Path, scale_px_per_m: float | None, guard_m: float, table_width_m: float
) -> OccupancyMap:
    """The map image convention: dark (< 128) is obstacle; the image spans the whole table.

    Pixel column c, row r covers x in [c/s, (c+1)/s) and y in [(H-r-1)/s, (H-r)/s).
    """
    import cv2
    import numpy as np

    from stack.occupancy import build_map

    image = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE) if path.is_file() else None
    if image is None:
        reason = "no such file" if not path.exists() else "not an image OpenCV can read"
        raise UsageError(f"--map {path}: {reason}")
    h, w = image.shape
    scale = scale_px_per_m or w / table_width_m
    occupied = np.flipud(image < 128)
    return build_map(
        [],
        width_m=w / scale,
        height_m=h / scale,
        resolution_m=1.0 / scale,
        guard_m=guard_m,
        occupied=occupied,
    )


def run_plan(args: argparse.Namespace) -> int:
    from stack.config import load_config
    from stack.geometry import obstacle_outline
    from stack.occupancy import build_map, guard_band_m
    from stack.planning.planner import plan_route
    from stack.planning.result import PlanningError

    config = load_config(args.scenario or args.config)
    if args.image is not None:
        image_file(args.image, "--image")
    guard = guard_band_m(config, args.margin)
    if args.map is not None:
        occupancy = map_from_image(args.map, args.scale, guard, config.table.width_m)
        if args.start is None or args.goal is None:
            raise UsageError("--start and --goal are needed with --map")
        start, goal = args.start, args.goal
    else:
        occupancy = build_map(
            [obstacle_outline(o) for o in config.scenario.obstacles],
            width_m=config.table.width_m,
            height_m=config.table.height_m,
            resolution_m=config.perception.grid_resolution_m,
            guard_m=guard,
        )
        start, goal = _scenario_endpoints(config, args)
    params = _planner_params(config.planner, args)
    try:
        result = plan_route(occupancy, start, goal, params, seed=args.seed)
    except PlanningError as exc:
        raise UsageError(str(exc)) from None
    if args.json:
        print(json.dumps(result.as_json()))
    else:
        state = (
            "solved"
            if result.solved
            else f"NOT solved (closest {result.goal_distance_m:.3f} m from the goal)"
        )
        print(
            f"{params.planner}: {state}; cost {result.cost:.4f} m (tree's route {result.raw_cost:.4f} m), "
            f"{len(result.route)} waypoints, {result.nodes} nodes, {result.iterations} iterations, "
            f"{result.time_s * 1e3:.1f} ms (first route after "
            f"{'-' if result.first_solution_s is None else f'{result.first_solution_s * 1e3:.1f} ms'})"
        )
    if args.image is not None:
        write_image(args.image, draw_plan(occupancy, result, start, goal))
    return 0 if result.solved else 1


OPTIONS = {
    "planner": "planner",
    "nodes": "nodes",
    "epsilon_m": "epsilon",
    "radius_m": "radius",
    "time_limit_s": "time_limit",
}
"""Planner config keys -> the options that set them (their argparse names)."""


def _planner_params(base: Any, args: argparse.Namespace) -> Any:
    """The config's planner with the options given, validated as a config's would be (an
    option of a planner's own, ``--radius``, sets its table: ``[planner.rrtstar]``)."""
    from pydantic import ValidationError

    from stack.config.loader import first_error
    from stack.planning.registry import planner_params

    values = {key: getattr(args, name) for key, name in OPTIONS.items() if getattr(args, name) is not None}
    if args.shrinking_radius:
        values["shrinking_radius"] = True
    values["shortcut"] = base.shortcut and not args.no_shortcut
    values["smooth"] = args.smooth or base.smooth
    try:
        return planner_params(base, **values)
    except ValidationError as exc:
        key, message = first_error(exc)
        option = f"--{OPTIONS[key].replace('_', '-')}" if key in OPTIONS else key
        raise UsageError(f"{option}: {message}") from None


def _scenario_endpoints(config, args) -> tuple[tuple[float, float], tuple[float, float]]:
    robots = config.scenario.robots
    robot = (
        next((r for r in robots if r.id == args.robot), None)
        if args.robot is not None
        else (robots or [None])[0]
    )
    if args.robot is not None and robot is None:
        raise UsageError(f"--robot {args.robot}: the scenario has robots {[r.id for r in robots]}")
    start = args.start or (robot.start_xy_m if robot else None)
    goal = args.goal or (robot.goal_xy_m if robot else None)
    if start is None or goal is None:
        raise UsageError("--start and --goal are needed: the scenario names no robot with a goal")
    return tuple(start), tuple(goal)


def draw_plan(occupancy: OccupancyMap, result: PlanResult, start, goal, px_per_cell: int = 2) -> np.ndarray:
    """The map (obstacles black, guard band grey), the tree, the route, start and goal (BGR, y up)."""
    import cv2
    import numpy as np

    rows, cols = occupancy.shape
    grid = np.full((rows, cols, 3), 255, np.uint8)
    grid[~occupancy.free] = (200, 200, 200)
    grid[occupancy.occupied] = (30, 30, 30)
    image = cv2.resize(
        np.flipud(grid), (cols * px_per_cell, rows * px_per_cell), interpolation=cv2.INTER_NEAREST
    )
    scale = px_per_cell / occupancy.resolution_m

    def px(points: np.ndarray) -> np.ndarray:
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        return np.round(np.column_stack([p[:, 0] * scale, (occupancy.height_m - p[:, 1]) * scale])).astype(
            np.int32
        )

    nodes, parents = result.tree_nodes, result.tree_parents
    children = np.flatnonzero(parents >= 0)
    for a, b in zip(px(nodes[parents[children]]), px(nodes[children]), strict=True):
        cv2.line(image, tuple(a), tuple(b), (170, 210, 170), 1, cv2.LINE_AA)
    cv2.polylines(image, [px(result.route)], False, (0, 0, 220), 2, cv2.LINE_AA)
    cv2.circle(image, tuple(px(start)[0]), 6, (220, 80, 0), -1, cv2.LINE_AA)
    cv2.circle(image, tuple(px(goal)[0]), 6, (0, 0, 230), -1, cv2.LINE_AA)
    return image
