"""Compile the project's kernels at installation: ahead of time where they can be, into numba's
cache the rest.

``make`` runs ``python -m arena.precompile`` after installing. The planners'
and the per-frame marker kernels (:data:`stack.compiled.KERNEL_MODULES`)
become one extension module for this machine's CPU, which a fresh ``arena
plan`` loads in milliseconds without importing numba; every other kernel (the
safety filter, the physics, the visibility graph) is compiled into numba's
cache, so that the first ``arena run`` on a fresh clone does not pay for
compilation and a fresh process only loads the cached machine code. The
project's modules are byte-compiled too.
"""

from __future__ import annotations

import importlib
import os
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

PACKAGES = ("stack", "twin", "hardware", "envs", "arena")
"""The project's top-level packages."""


def compile_ahead() -> Path:
    """Build :data:`stack.compiled.AOT_MODULE` from every entry kernel; returns its file. The
    build goes to a folder of its own and is then renamed into place, so that a process that
    has the old one loaded keeps it whole."""
    from numba.core.errors import NumbaPendingDeprecationWarning
    from numba.pycc import CC

    import stack
    from stack import compiled

    for name in compiled.KERNEL_MODULES:
        importlib.import_module(name)
    package, module = compiled.AOT_MODULE.rsplit(".", 1)
    assert package == stack.__name__
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NumbaPendingDeprecationWarning)
        cc = CC(module)
    home = Path(stack.__file__).parent
    with tempfile.TemporaryDirectory(dir=home, prefix=".build-") as build:
        cc.output_dir = build
        cc.target_cpu = "host"
        cc.verbose = False
        for name, (function, signature) in sorted(compiled.ENTRIES.items()):
            cc.export(name, signature)(function)
        cc.export("source_digest", "i8()")(_constant(compiled.source_digest()))
        cc.compile()
        built = next(Path(build).glob(f"{module}.*"))
        target = home / built.name
        os.replace(built, target)
    return target


def up_to_date() -> bool:
    """Whether the compiled kernels exist and were built from the kernels' current source."""
    from stack import compiled

    try:
        module = importlib.import_module(compiled.AOT_MODULE)
    except ImportError:
        return False
    return bool(module.source_digest() == compiled.source_digest())


def _constant(value: int):  # noqa: ANN202  (a kernel for pycc)
    def source_digest() -> int:
        return value

    return source_digest


def main() -> None:
    started = time.perf_counter()
    os.environ["MICROBOT_ARENA_JIT"] = "1"  # the build compiles from the JIT's kernels
    try:
        built = None if up_to_date() else compile_ahead()
    except Exception as exc:  # no C compiler, no Python headers: numba's JIT serves instead
        print(f"ahead-of-time kernels not built ({type(exc).__name__}: {exc}); the planners use numba's JIT")
    else:
        what = "up to date" if built is None else f"{built.name} built"
        print(f"ahead-of-time kernels: {what} ({time.perf_counter() - started:.1f} s)")
    from stack.config import load_config
    from stack.perception.occupancy import build_map, robot_radius_m
    from stack.perception.pipeline import Perception
    from stack.perception.rays import cast_rays
    from stack.planning.planner import load_compiled
    from stack.planning.visibility import shortest_route
    from stack.runtime.messages import Frame
    from stack.safety.monitor import CollisionMonitor
    from twin.physics import TwinWorld
    from twin.renderer import SyntheticCamera

    load_compiled()  # the tree searches, edge checks and post-processing (numba's JIT, cached)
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
    image = SyntheticCamera(config, ids).render(poses)
    perception = Perception(config, track=True)  # the marker kernels: search, then follow
    for k in range(2):
        perception.process(Frame(image, k / 30, k))
    compile_bytecode()
    print(f"compiled code ready ({time.perf_counter() - started:.1f} s)")


def compile_bytecode() -> None:
    """Byte-compile the project's packages, so that a process started where bytecode is not
    written (``PYTHONDONTWRITEBYTECODE``) need not compile them each time."""
    import compileall

    root = Path(__file__).resolve().parents[1]
    for package in PACKAGES:
        compileall.compile_dir(root / package, quiet=1)


if __name__ == "__main__":
    main()
