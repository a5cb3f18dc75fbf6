"""Compile every numba function of the project once, at installation, into numba's cache.

``make`` runs ``python -m arena.precompile`` after installing, so that the first
``arena run`` on a fresh clone does not pay for compilation (about 12 s here)
and a fresh process only loads the cached machine code.
"""

from __future__ import annotations

import time

import numpy as np


def main() -> None:
    started = time.perf_counter()
    from stack.config import load_config
    from stack.perception.occupancy import build_map, robot_radius_m
    from stack.perception.rays import cast_rays
    from stack.planning.planner import load_compiled
    from stack.planning.visibility import shortest_route
    from stack.safety.monitor import CollisionMonitor
    from twin.physics import TwinWorld

    load_compiled()  # the tree searches, edge checks and post-processing
    wall = [np.array([[0.09, 0.0], [0.11, 0.0], [0.11, 0.15], [0.09, 0.15]])]
    occupancy = build_map(wall, width_m=0.2, height_m=0.2, resolution_m=0.01, guard_m=0.02)
    occupancy = occupancy.with_discs([(0.15, 0.15, 0.01)])
    cast_rays(occupancy, np.array([0.05, 0.05]), 0.0, np.linspace(0, 6, 4), 0.1)
    shortest_route(occupancy, np.array([0.05, 0.05]), np.array([0.15, 0.05]))
    config = load_config("four_robots")
    ids = [r.id for r in config.scenario.robots]
    monitor = CollisionMonitor(config.safety, ids, robot_radius_m(config))
    poses = np.array([[*r.start_xy_m, 0.0] for r in config.scenario.robots])
    zeros = np.zeros(len(ids))
    monitor(poses, zeros, zeros, np.ones(len(ids), bool), 0.0)
    TwinWorld(config).step(2)
    print(f"compiled code ready ({time.perf_counter() - started:.1f} s)")


if __name__ == "__main__":
    main()
