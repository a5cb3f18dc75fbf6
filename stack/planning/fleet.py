"""All robots' routes at once: one worker process per route, one map shared between them.

The obstacle grid lives in shared memory; each worker attaches to it (no
copy is sent), adds the other robots as discs at their current positions
(they are obstacles to this robot, as in the reference system; not a robot
standing on this one's goal, which has to move off it), computes its own
distance field and plans. Each robot's seed is derived from the run's
seed and its id, so the routes do not depend on which worker ran first.
Afterwards the routes are checked for crossings.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Sequence
from concurrent.futures import Executor, ProcessPoolExecutor
from dataclasses import dataclass, field
from multiprocessing import shared_memory

import numpy as np

from stack.config.schema import ArenaConfig, PlannerConfig
from stack.occupancy import OccupancyMap, build_map, guard_band_m, robot_radius_m
from stack.planning.crossings import Crossing, route_crossings
from stack.planning.planner import plan_route
from stack.planning.result import PlanningError, PlanResult
from stack.worker_processes import clean_context


@dataclass(frozen=True)
class RobotTask:
    robot_id: int
    start_m: tuple[float, float]
    goal_m: tuple[float, float]


@dataclass
class FleetPlan:
    results: dict[int, PlanResult]
    crossings: list[Crossing]
    time_s: float
    errors: dict[int, str] = field(default_factory=dict)
    """Robots that could not be planned for, with the reason."""

    @property
    def routes(self) -> dict[int, np.ndarray]:
        return {rid: r.route for rid, r in self.results.items() if r.solved}


@dataclass(frozen=True)
class _MapSpec:
    shm_name: str
    shape: tuple[int, int]
    width_m: float
    height_m: float
    resolution_m: float
    guard_m: float


def _plan_one(
    spec: _MapSpec, task: RobotTask, discs: list[tuple[float, float, float]], params: PlannerConfig, seed: int
) -> tuple[int, PlanResult | str]:
    memory = shared_memory.SharedMemory(name=spec.shm_name)
    try:
        occupied = np.ndarray(spec.shape, dtype=np.uint8, buffer=memory.buf)
        occupancy = build_map(
            [],
            width_m=spec.width_m,
            height_m=spec.height_m,
            resolution_m=spec.resolution_m,
            guard_m=spec.guard_m,
            discs_m=discs,
            occupied=occupied,
        )
        del occupied
        try:
            return task.robot_id, plan_route(occupancy, task.start_m, task.goal_m, params, seed=seed)
        except PlanningError as exc:
            return task.robot_id, str(exc)
    finally:
        memory.close()


def _robot_seed(seed: int, robot_id: int) -> int:
    return int(np.random.SeedSequence([seed, robot_id]).generate_state(1)[0])


class FleetPlanner:
    """Plans many robots' routes in parallel; reuse one for many plans (the pool stays up)."""

    def __init__(self, config: ArenaConfig, workers: int | None = None) -> None:
        self.config = config
        self.workers = workers or os.cpu_count() or 1
        self._pool: Executor | None = None

    def __enter__(self) -> FleetPlanner:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None

    def _executor(self) -> Executor:
        if self._pool is None:
            context = clean_context(preload=["stack.planning.fleet"])
            self._pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=context)
        return self._pool

    def plan(
        self,
        obstacles_m: Sequence[np.ndarray],
        tasks: Sequence[RobotTask],
        *,
        params: PlannerConfig | None = None,
        seed: int = 0,
        robots_as_obstacles: bool = True,
        margin_m: float | None = None,
        base: OccupancyMap | None = None,
    ) -> FleetPlan:
        """Plan every task; each sees the other robots (at their starts) as obstacles.
        ``base``: the map of ``obstacles_m`` when the caller has built it already."""
        started = time.perf_counter()
        params = params or self.config.planner
        config = self.config
        res = config.perception.grid_resolution_m
        if base is None:
            base = build_map(
                obstacles_m,
                width_m=config.table.width_m,
                height_m=config.table.height_m,
                resolution_m=res,
                guard_m=guard_band_m(config, margin_m),
            )
        res = base.resolution_m
        memory = shared_memory.SharedMemory(create=True, size=base.occupied.size)
        try:
            shared = np.ndarray(base.occupied.shape, dtype=np.uint8, buffer=memory.buf)
            shared[:] = base.occupied
            spec = _MapSpec(
                memory.name,
                base.occupied.shape,
                config.table.width_m,
                config.table.height_m,
                res,
                base.guard_m,
            )
            radius = robot_radius_m(config)
            jobs = []
            for task in tasks:
                discs = []
                for other in tasks if robots_as_obstacles else ():
                    if other.robot_id == task.robot_id:
                        continue
                    # A robot standing on this one's goal (or start) will have to move off
                    # it; planning cannot wish it away, the monitor settles it at run time.
                    reach = radius + base.guard_m
                    if (
                        min(math.dist(other.start_m, task.goal_m), math.dist(other.start_m, task.start_m))
                        <= reach
                    ):
                        continue
                    discs.append((*other.start_m, radius))
                jobs.append((spec, task, discs, params, _robot_seed(seed, task.robot_id)))
            if len(jobs) > 1 and self.workers > 1:
                executor = self._executor()
                outcomes = list(executor.map(_plan_one, *zip(*jobs, strict=True)))
            else:
                outcomes = [_plan_one(*job) for job in jobs]
            del shared
        finally:
            memory.close()
            memory.unlink()
        results = {rid: out for rid, out in outcomes if isinstance(out, PlanResult)}
        errors = {rid: out for rid, out in outcomes if isinstance(out, str)}
        routes = {rid: r.route for rid, r in results.items() if r.solved}
        crossings = route_crossings(routes, 2 * robot_radius_m(config))
        return FleetPlan(
            results=results, crossings=crossings, time_s=time.perf_counter() - started, errors=errors
        )
