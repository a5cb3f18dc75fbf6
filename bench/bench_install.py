"""A fresh install's first and second ``arena run four_robots``: from the platform wheel (the
compiled kernels inside) and from the pure wheel (the kernels compiled in the background on
first use), each beside ``python -c "import numpy, cv2"`` timed in the same environment in
the same run.

    python bench/bench_install.py [--platform-wheel W --pure-wheel W]

Without wheels it builds both as ``make wheel-check`` does (``python -m build``; the pure one
with ``MICROBOT_ARENA_PURE_WHEEL=1``). Each wheel goes into a new virtual environment with an
empty kernel cache, and runs from a folder that is not the checkout. The platform wheel runs
under the barriers (every kernel compiled ahead), then under the circle rules (the scenario's
default, whose pair geometry is numba's JIT alone); the pure wheel runs under the circle rules,
the second time once its background build is there.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(Path(__file__).parent), str(ROOT / "tests" / "packaging")]
from common import report  # noqa: E402
from wheel_check import NUMBA_IMPORTED, Installed, Ran, build, clean_env, install, main_job  # noqa: E402

BUILD_WAIT_S = 600.0


def row(name: str, ran: Ran, at: Installed) -> tuple[str, str]:
    numba = "imports numba" if NUMBA_IMPORTED.search(ran.stderr) else "no numba"
    return name, f"{ran.wall_s:6.1f} s  {ran.wall_s / at.baseline_s:5.0f}x the baseline  ({numba})"


SCAN = (
    "import time, numpy\n"
    "started = time.perf_counter()\n"
    "from stack import kernel_source\n"
    "found = kernel_source.kernel_source()\n"
    "print(time.perf_counter() - started, len(found.modules))\n"
)
"""Finding the kernel modules and their digest, as a process that loads a kernel does (after
numpy, which every kernel module imports first)."""


def platform_runs(wheel: Path, folder: Path) -> list[tuple[str, str]]:
    at = install(wheel, folder, clean_env(folder))
    scans = [float(at.python("find the kernel modules", SCAN).stdout.split()[0]) for _ in range(5)]
    scan_s = sorted(scans)[2]
    first = main_job(at, "first", "first", "--safety", "barriers")
    second = main_job(at, "second", "second", "--safety", "barriers")
    circles_first = main_job(at, "first, circle rules", "circles-first")
    circles_second = main_job(at, "second, circle rules", "circles-second")
    return [
        ("baseline: python -c 'import numpy, cv2'", f"{at.baseline_s * 1000:6.0f} ms"),
        (
            "finding the kernel modules (median of 5)",
            f"{scan_s * 1000:6.1f} ms  {scan_s / at.baseline_s:.3f}x",
        ),
        row("first run, barriers", first, at),
        row("second run, barriers", second, at),
        ("first / second, barriers", f"{first.wall_s / second.wall_s:.2f}"),
        row("first run, circle rules", circles_first, at),
        row("second run, circle rules", circles_second, at),
        ("first / second, circle rules", f"{circles_first.wall_s / circles_second.wall_s:.2f}"),
    ]


def pure_runs(wheel: Path, folder: Path) -> list[tuple[str, str]]:
    at = install(wheel, folder, clean_env(folder))
    first = main_job(at, "first", "first")
    started = time.perf_counter()
    while "compiled ahead of time" not in at.arena("precompile --check", "precompile", "--check").stdout:
        if time.perf_counter() - started > BUILD_WAIT_S:
            raise SystemExit("the background build did not end")
        time.sleep(5)
    waited_s = time.perf_counter() - started
    second = main_job(at, "second", "second")
    return [
        ("baseline: python -c 'import numpy, cv2'", f"{at.baseline_s * 1000:6.0f} ms"),
        row("first run, circle rules (the JIT)", first, at),
        ("the background build, found after", f"{waited_s:6.1f} s more"),
        row("second run, circle rules (the build)", second, at),
        ("first / second", f"{first.wall_s / second.wall_s:.2f}"),
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--platform-wheel", type=Path)
    parser.add_argument("--pure-wheel", type=Path)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench-install-") as scratch:
        tmp = Path(scratch)
        if args.platform_wheel and args.pure_wheel:
            platform_wheel, pure_wheel = args.platform_wheel.resolve(), args.pure_wheel.resolve()
        else:
            platform_wheel, pure_wheel = build(tmp)
        (tmp / "platform").mkdir()
        (tmp / "pure").mkdir()
        platform = platform_runs(platform_wheel, tmp / "platform")
        pure = pure_runs(pure_wheel, tmp / "pure")
    report(f"the platform wheel ({platform_wheel.name})", platform)
    report(f"the pure wheel ({pure_wheel.name})", pure)


if __name__ == "__main__":
    main()
