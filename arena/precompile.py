"""Compile the project's kernels for this machine: ahead of time where they can be, into numba's
cache the rest.

``make`` runs ``python -m arena.precompile`` after installing, and ``arena
precompile`` does the same for an installed package. The planners', the
per-frame marker, the barrier filter's, the twin's wheel and the environments'
kernels (every module that marks one: :mod:`stack.kernel_source`) become one
extension module for this machine's CPU (:mod:`stack.kernel_build`): beside
the package in a checkout, in the user's kernel cache for an installed
package (a platform wheel ships its own, built for its platform's baseline).
A fresh ``arena plan`` or ``arena run`` loads it in milliseconds without
importing numba. Every other kernel (the circle rules' geometry, the
visibility graph) is compiled into numba's cache, so that their first use
does not pay for compilation and a fresh process only loads the cached
machine code. The project's modules are byte-compiled too, where they can be
written.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np


def build_kernels() -> str:
    """Build the ahead-of-time kernels unless a build of this source is found; one line saying
    what happened."""
    from stack import kernel_build, kernel_source

    started = time.perf_counter()
    if up_to_date():
        return "ahead-of-time kernels: up to date"
    try:
        if kernel_source.in_checkout():
            built: Path | None = kernel_build.compile_ahead(kernel_source.package_folder())
        else:
            built = kernel_build.build_into_cache()
    except Exception as exc:  # no C compiler, no Python headers, no numba.pycc: the JIT serves
        return f"ahead-of-time kernels not built ({type(exc).__name__}: {exc}); the planners use numba's JIT"
    if built is None:
        return f"ahead-of-time kernels not built: {kernels_source()}"
    return f"ahead-of-time kernels: {built.name} built ({time.perf_counter() - started:.1f} s)"


def up_to_date() -> bool:
    """Whether a build of the kernels' current source exists, beside the package or in the
    user's kernel cache."""
    from stack import compiled

    return compiled.find_build(compiled.source_digest()) is not None


def kernels_source() -> str:
    """Where this process takes its kernels from, in one line."""
    from stack import compiled, kernel_cache

    module = compiled.aot_module()
    if module is not None:
        return f"compiled ahead of time: {module.__file__}"
    if os.environ.get(compiled.JIT_ONLY, "") not in ("", "0"):
        return f"numba's JIT ({compiled.JIT_ONLY} is set)"
    folder = kernel_cache.cache_folder(compiled.source_digest())
    why = folder / kernel_cache.UNAVAILABLE
    if why.is_file():
        return f"numba's JIT: {why.read_text(encoding='utf-8').strip()} (from {why})"
    return "numba's JIT: no build of this source for this machine yet"


def warm_caches() -> None:
    """Compile every other numba function into numba's cache, and each kernel the loop calls
    once, with tiny inputs: every registered planner, controller and safety filter (so that a
    new entry is warmed the day it is registered), the map, the physics, the camera and the
    perception."""
    from envs.observation import state_observations
    from stack.config import load_config
    from stack.control.registry import CONTROLLERS, build_controller
    from stack.messages import Frame
    from stack.occupancy import build_map
    from stack.perception.pipeline import Perception
    from stack.perception.rays import cast_fleet_rays, cast_rays
    from stack.planning.planner import load_compiled, plan_route
    from stack.planning.registry import PLANNERS
    from stack.planning.visibility import shortest_route
    from stack.safety.registry import SAFETY_FILTERS, build_safety_filter
    from twin.physics import TwinWorld
    from twin.renderer import SyntheticCamera

    load_compiled()  # the tree searches, edge checks and post-processing (numba's JIT, cached)
    wall = [np.array([[0.09, 0.0], [0.11, 0.0], [0.11, 0.15], [0.09, 0.15]])]
    occupancy = build_map(wall, width_m=0.2, height_m=0.2, resolution_m=0.01, guard_m=0.02)
    occupancy = occupancy.with_discs([(0.15, 0.15, 0.01)])
    cast_rays(occupancy, np.array([0.05, 0.05]), 0.0, np.linspace(0, 6, 4), 0.1)
    two = np.array([[0.05, 0.05, 0.0], [0.15, 0.05, 1.0]])
    ranges = cast_fleet_rays(occupancy, two, np.linspace(0, 6, 4), 0.1, 0.02)
    state_observations(
        two, np.zeros((2, 3)), two[:, :2], ranges, max_speed_m_s=0.2, max_turn_rad_s=8.0,
        diagonal_m=0.3, time_left_fraction=1.0, max_range_m=0.1,
    )  # fmt: skip
    shortest_route(occupancy, np.array([0.05, 0.05]), np.array([0.15, 0.05]))
    config = load_config("four_robots")
    for planner in PLANNERS.names():
        settings = config.planner.model_copy(update={"planner": planner, "nodes": 200})
        plan_route(occupancy, (0.05, 0.05), (0.15, 0.05), settings)
    ids = [r.id for r in config.scenario.robots]
    poses = np.array([[*r.start_xy_m, 0.0] for r in config.scenario.robots])
    zeros, targets = np.zeros(len(ids)), poses[:, :2] + 0.05
    for name in CONTROLLERS.names():
        controller = build_controller(config, len(ids), name)
        controller.step(poses, targets, np.full(len(ids), 1 / 30))
    for name in SAFETY_FILTERS.names():
        build_safety_filter(config, ids, name)(poses, zeros, zeros, np.ones(len(ids), bool), 0.0)
    TwinWorld(config).step(2)
    image = SyntheticCamera(config, ids).render(poses)
    perception = Perception(config, track=True)  # the marker kernels: search, then follow
    for k in range(2):
        perception.process(Frame(image, k / 30, k))


def main() -> None:
    started = time.perf_counter()
    os.environ["MICROBOT_ARENA_JIT"] = "1"  # the build compiles from the JIT's kernels
    print(build_kernels(), flush=True)
    warm_caches()
    compile_bytecode()
    print(f"compiled code ready ({time.perf_counter() - started:.1f} s)")


def compile_bytecode() -> None:
    """Byte-compile the project's packages where they can be written, so that a process started
    where bytecode is not written (``PYTHONDONTWRITEBYTECODE``) need not compile them each time."""
    import compileall

    from stack.kernel_source import project_packages

    root = Path(__file__).resolve().parents[1]
    for package in project_packages(root):
        if os.access(root / package, os.W_OK):
            compileall.compile_dir(root / package, quiet=1)


if __name__ == "__main__":
    main()
