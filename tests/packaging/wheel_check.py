"""The wheel as a user gets it (``make wheel-check``; CI runs it after the tests).

Builds the sdist and the wheel (``python -m build``), installs the wheel in a clean virtual
environment, and from a folder that is not the checkout: asks for the version and the shipped
configs, runs the main job (``arena run four_robots``) on the JIT while the kernels compile in
the background into a kernel cache of its own, waits for that build, and checks that a fresh
``arena plan`` then loads it without importing numba, and that the JIT still plans where it is
asked for. Prints each step's wall time; exits 1 on the first step that fails.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
BUILD_WAIT_S = 600.0
BASELINE_S: list[float] = []
"""``python -c "import numpy, cv2"`` in the clean environment, once it is measured."""


def step(what: str, argv: list[str], cwd: Path, env: dict[str, str]) -> subprocess.CompletedProcess:
    started = time.perf_counter()
    result = subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - started
    ratio = f" = {wall / BASELINE_S[0]:.1f}x the baseline" if BASELINE_S else ""
    print(f"{what}: exit {result.returncode} in {wall:.1f} s{ratio}", flush=True)
    if result.returncode != 0:
        print(result.stdout[-4000:], result.stderr[-4000:], sep="\n", file=sys.stderr)
        raise SystemExit(1)
    return result


def check(condition: bool, what: str) -> None:
    if not condition:
        print(f"FAILED: {what}", file=sys.stderr)
        raise SystemExit(1)


def main() -> int:
    version = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
    with tempfile.TemporaryDirectory(prefix="wheel-check-") as scratch:
        tmp = Path(scratch)
        env = {k: v for k, v in os.environ.items() if not k.startswith(("MICROBOT_ARENA", "VIRTUAL_ENV"))}
        env["MICROBOT_ARENA_CACHE"] = str(tmp / "cache")
        step(
            "build sdist and wheel", [sys.executable, "-m", "build", "--outdir", str(tmp / "dist")], ROOT, env
        )
        wheel = next((tmp / "dist").glob("*.whl"))
        check(wheel.name.startswith(f"microbot_arena-{version}-"), f"the wheel is version {version}")
        step("make a clean venv", [sys.executable, "-m", "venv", str(tmp / "venv")], tmp, env)
        bin_dir = tmp / "venv" / "bin"
        step("install the wheel", [str(bin_dir / "pip"), "install", "--quiet", str(wheel)], tmp, env)
        elsewhere = tmp / "elsewhere"
        elsewhere.mkdir()
        baseline = [str(bin_dir / "python"), "-c", "import numpy, cv2"]
        step("baseline: import numpy, cv2 (a first time)", baseline, elsewhere, env)
        started = time.perf_counter()
        step("baseline: import numpy, cv2", baseline, elsewhere, env)
        BASELINE_S.append(time.perf_counter() - started)
        arena = str(bin_dir / "arena")

        shown = step("arena --version", [arena, "--version"], elsewhere, env).stdout.strip()
        check(shown == f"arena (microbot-arena) {version}", f"--version says {version}: {shown!r}")
        listed = json.loads(
            step("arena configs", [arena, "configs", "list", "--json"], elsewhere, env).stdout
        )
        names = {(e["kind"], e["name"]) for e in listed}
        for kind, name in [
            ("scenario", "four_robots"),
            ("profile", "reference_table"),
            ("sweep spec", "rrt_nodes"),
        ]:
            check((kind, name) in names, f"the wheel ships the {kind} {name}")
        step("arena configs copy", [arena, "configs", "copy", "maze", "mine.toml"], elsewhere, env)

        def main_job(what: str, out: str) -> subprocess.CompletedProcess:
            argv = [arena, "run", "four_robots", "--no-progress", "--rerun", "off", "--out", out]
            run = step(f"arena run four_robots ({what})", argv, elsewhere, env)
            check("4/4 robots reached their goals" in run.stdout, f"four robots home: {run.stdout.strip()}")
            return run

        run = main_job("first run: the JIT", "run")
        check("in the background" in run.stderr, "the first run started the kernels' build")
        summary = json.loads((elsewhere / "run" / "summary.json").read_text())
        check(summary["complete"] and not summary["fleet"]["contacts"], "complete, no contact")

        started = time.perf_counter()
        while "compiled ahead of time" not in (
            source := step(
                "arena precompile --check", [arena, "precompile", "--check"], elsewhere, env
            ).stdout
        ):
            check(time.perf_counter() - started < BUILD_WAIT_S, f"the background build ends: {source}")
            time.sleep(5)
        print(f"background build found after {time.perf_counter() - started:.0f} s more: {source.strip()}")
        check(str(tmp / "cache") in source, "the build is in the kernel cache")

        again = main_job("second run: the build", "again")
        check("in the background" not in again.stderr, "no second build")

        probe = "import sys, stack.planning.planner, stack.occupancy; print('numba' in sys.modules)"
        numba = step(
            "a fresh process loads the build", [str(bin_dir / "python"), "-c", probe], elsewhere, env
        )
        check(numba.stdout.strip() == "False", "numba is not imported where the build serves")
        plan = ["plan", "--scenario", "mine.toml", "--time-limit", "0.2", "--json", "--seed", "1"]
        ahead = json.loads(step("arena plan (compiled)", [arena, *plan], elsewhere, env).stdout)
        jit_env = {**env, "MICROBOT_ARENA_JIT": "1"}
        jit = json.loads(step("arena plan (the JIT)", [arena, *plan], elsewhere, jit_env).stdout)
        check(ahead["solved"] and jit["solved"], "both plan the maze")

        find = "import pathlib, lab.examples; print(pathlib.Path(lab.examples.__file__).parent)"
        examples = Path(
            step("the lab's examples", [str(bin_dir / "python"), "-c", find], elsewhere, env).stdout.strip()
        )
        argv = [arena, "lab", "check", str(examples / "go_to_goal.py"), "--episodes", "1", "--duration", "5"]
        verdict = json.loads(
            step("arena lab check (the example)", [*argv, "--json", "--out", "lab"], elsewhere, env).stdout
        )
        check(verdict["passed"] and verdict["steps"] > 100, "the shipped example passes its check")
        print(f"the lab's warnings here: {verdict['warnings'] or 'none (fully confined)'}")
    print("wheel check passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
