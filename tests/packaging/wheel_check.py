"""The wheels as a user gets them (``make wheel-check``; CI runs it after the tests).

Builds the sdist and, from it, the platform wheel (``python -m build``: the
compiled kernels inside, manylinux-tagged), then the pure wheel
(``MICROBOT_ARENA_PURE_WHEEL=1``). Each is installed in a clean virtual
environment and run from a folder that is not the checkout:

- the platform wheel: its tag and contents; its first ``arena run`` (under the
  barriers) imports no numba and takes no longer than its second, each beside
  ``python -c "import numpy, cv2"``; a first run under the circle rules imports
  none either;
  the version, the shipped configs, a plan against the JIT's, the lab's
  example checked;
- the pure wheel: its first run on the JIT while the kernels compile in the
  background into a kernel cache of its own, that build found, and a fresh
  process that then loads it without numba.

Prints each step's wall time (and its ratio to the baseline); exits 1 on the first step that
fails. ``python bench/bench_install.py`` gives the first and second runs' figures alone.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import tempfile
import time
import tomllib
import zipfile
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
BUILD_WAIT_S = 600.0
FIRST_RUN_SLACK = 1.5
"""The platform wheel's first run may take this much longer than its second, and still count
as as fast (a loaded machine's noise; the pure wheel's first run took 5 to 6 times its second)."""
RUN = ["run", "four_robots", "--no-progress", "--rerun", "off"]
NUMBA_IMPORTED = re.compile(r"^import time:.*\|\s+numba$", re.MULTILINE)
"""numba's own line in ``-X importtime``'s listing."""


@dataclass(frozen=True)
class Ran:
    """A step's output and its wall time."""

    stdout: str
    stderr: str
    wall_s: float


@dataclass
class Installed:
    """A wheel installed in a clean virtual environment, and a folder to run it from."""

    bin: Path
    elsewhere: Path
    env: dict[str, str]
    baseline_s: float = 0.0
    """``python -c "import numpy, cv2"`` there (its second time)."""

    def step(self, what: str, argv: list[str], env: dict[str, str] | None = None) -> Ran:
        return step(what, argv, self.elsewhere, env or self.env, self.baseline_s)

    def arena(self, what: str, *args: str, env: dict[str, str] | None = None) -> Ran:
        return self.step(what, [str(self.bin / "arena"), *args], env)

    def python(self, what: str, code: str) -> Ran:
        return self.step(what, [str(self.bin / "python"), "-c", code])


def step(what: str, argv: list[str], cwd: Path, env: dict[str, str], baseline_s: float = 0.0) -> Ran:
    started = time.perf_counter()
    result = subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - started
    ratio = f" = {wall / baseline_s:.1f}x the baseline" if baseline_s else ""
    print(f"{what}: exit {result.returncode} in {wall:.1f} s{ratio}", flush=True)
    if result.returncode != 0:
        print(result.stdout[-4000:], result.stderr[-4000:], sep="\n", file=sys.stderr)
        raise SystemExit(1)
    return Ran(result.stdout, result.stderr, wall)


def check(condition: bool, what: str) -> None:
    if not condition:
        print(f"FAILED: {what}", file=sys.stderr)
        raise SystemExit(1)


def clean_env(tmp: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("MICROBOT_ARENA", "VIRTUAL_ENV"))}
    env["MICROBOT_ARENA_CACHE"] = str(tmp / "cache")
    return env


def install(wheel: Path, folder: Path, env: dict[str, str]) -> Installed:
    """``wheel`` in a new virtual environment in ``folder``, its baseline measured."""
    step(
        f"make a clean venv ({folder.name})",
        [sys.executable, "-m", "venv", str(folder / "venv")],
        folder,
        env,
    )
    bin_dir = folder / "venv" / "bin"
    step(f"install {wheel.name}", [str(bin_dir / "pip"), "install", "--quiet", str(wheel)], folder, env)
    elsewhere = folder / "elsewhere"
    elsewhere.mkdir()
    installed = Installed(bin_dir, elsewhere, env)
    installed.python("baseline: import numpy, cv2 (a first time)", "import numpy, cv2")
    installed.baseline_s = installed.python("baseline: import numpy, cv2", "import numpy, cv2").wall_s
    return installed


def main_job(at: Installed, what: str, out: str, *options: str) -> Ran:
    """``arena run four_robots`` with its imports listed (``-X importtime``, on stderr)."""
    env = {**at.env, "PYTHONPROFILEIMPORTTIME": "1"}
    run = at.arena(
        f"{' '.join(['arena run four_robots', *options])} ({what})", *RUN, *options, "--out", out, env=env
    )
    check("4/4 robots reached their goals" in run.stdout, f"four robots home: {run.stdout.strip()}")
    summary = json.loads((at.elsewhere / out / "summary.json").read_text())
    check(summary["complete"] and not summary["fleet"]["contacts"], "complete, no contact")
    return run


def check_kernel_list(wheel: Path) -> None:
    """The wheel lists the kernel modules the checkout has (its installed processes read the
    list, not every file)."""
    sys.path.insert(0, str(ROOT))
    from stack.kernel_source import MANIFEST, kernel_source

    with zipfile.ZipFile(wheel) as archive:
        listed = tuple(archive.read(f"stack/{MANIFEST}").decode().split())
    check(listed == kernel_source().modules, f"{wheel.name} lists the kernel modules: {listed}")


def check_platform_wheel(wheel: Path, tmp: Path, version: str) -> None:
    tag = re.fullmatch(
        rf"microbot_arena-{re.escape(version)}-(cp3\d+)-\1-(manylinux_\d+_\d+_\w+?)(\..+)?\.whl", wheel.name
    )
    check(tag is not None, f"the platform wheel is tagged for CPython and manylinux: {wheel.name}")
    with zipfile.ZipFile(wheel) as archive:
        names = archive.namelist()
        wheel_info = archive.read(next(n for n in names if n.endswith(".dist-info/WHEEL"))).decode()
    check(any(re.fullmatch(r"stack/_aot_kernels\..*\.so", n) for n in names), "the wheel holds the kernels")
    check("Root-Is-Purelib: false" in wheel_info, "the wheel installs as a platform package")
    check_kernel_list(wheel)
    at = install(wheel, tmp, clean_env(tmp))

    first = main_job(at, "first run", "first", "--safety", "barriers")
    check(not NUMBA_IMPORTED.search(first.stderr), "the platform wheel's first run imports no numba")
    check("in the background" not in first.stderr, "no kernel build is started")
    second = main_job(at, "second run", "second", "--safety", "barriers")
    ratio = first.wall_s / second.wall_s
    print(f"first run / second run: {ratio:.2f}")
    check(ratio < FIRST_RUN_SLACK, f"the first run is as fast as the second ({ratio:.2f}x)")

    circles = main_job(at, "first run, the circle rules", "circles")
    check(not NUMBA_IMPORTED.search(circles.stderr), "a first run under the circle rules imports no numba")

    shown = at.arena("arena --version", "--version").stdout.strip()
    check(shown == f"arena (microbot-arena) {version}", f"--version says {version}: {shown!r}")
    source = at.arena("arena precompile --check", "precompile", "--check").stdout
    check("compiled ahead of time" in source and "site-packages" in source, f"the wheel's kernels: {source}")
    listed = json.loads(at.arena("arena configs", "configs", "list", "--json").stdout)
    shipped = {(e["kind"], e["name"]) for e in listed}
    for kind, name in [
        ("scenario", "four_robots"),
        ("profile", "reference_table"),
        ("sweep spec", "rrt_nodes"),
    ]:
        check((kind, name) in shipped, f"the wheel ships the {kind} {name}")
    at.arena("arena configs copy", "configs", "copy", "maze", "mine.toml")
    plan = ["plan", "--scenario", "mine.toml", "--time-limit", "0.2", "--json", "--seed", "1"]
    ahead = json.loads(at.arena("arena plan (compiled)", *plan).stdout)
    jit = json.loads(
        at.arena("arena plan (the JIT)", *plan, env={**at.env, "MICROBOT_ARENA_JIT": "1"}).stdout
    )
    check(ahead["solved"] and jit["solved"], "both plan the maze")

    find = "import pathlib, lab.examples; print(pathlib.Path(lab.examples.__file__).parent)"
    examples = Path(at.python("the lab's examples", find).stdout.strip())
    argv = ["lab", "check", str(examples / "go_to_goal.py"), "--episodes", "1", "--duration", "5"]
    verdict = json.loads(at.arena("arena lab check (the example)", *argv, "--json", "--out", "lab").stdout)
    check(verdict["passed"] and verdict["steps"] > 100, "the shipped example passes its check")
    print(f"the lab's warnings here: {verdict['warnings'] or 'none (fully confined)'}")


def check_pure_wheel(wheel: Path, tmp: Path, version: str) -> None:
    check(wheel.name == f"microbot_arena-{version}-py3-none-any.whl", f"the pure wheel: {wheel.name}")
    with zipfile.ZipFile(wheel) as archive:
        check(not any(n.endswith(".so") for n in archive.namelist()), "the pure wheel holds no build")
    check_kernel_list(wheel)
    env = clean_env(tmp)
    at = install(wheel, tmp, env)
    run = main_job(at, "first run: the JIT", "run")
    check("in the background" in run.stderr, "the first run started the kernels' build")

    started = time.perf_counter()
    while "compiled ahead of time" not in (
        source := at.arena("precompile --check", "precompile", "--check").stdout
    ):
        check(time.perf_counter() - started < BUILD_WAIT_S, f"the background build ends: {source}")
        time.sleep(5)
    print(f"background build found after {time.perf_counter() - started:.0f} s more: {source.strip()}")
    check(env["MICROBOT_ARENA_CACHE"] in source, "the build is in the kernel cache")

    again = main_job(at, "second run: the build", "again")
    check("in the background" not in again.stderr, "no second build")
    probe = "import sys, stack.planning.planner, stack.occupancy; print('numba' in sys.modules)"
    numba = at.python("a fresh process loads the build", probe)
    check(numba.stdout.strip() == "False", "numba is not imported where the build serves")


def build(tmp: Path) -> tuple[Path, Path]:
    """The sdist and the platform wheel from it, then the pure wheel; returns the wheels."""
    env = clean_env(tmp)
    step(
        "build the sdist and the platform wheel",
        [sys.executable, "-m", "build", "--outdir", str(tmp / "dist")],
        ROOT,
        env,
    )
    pure_env = {**env, "MICROBOT_ARENA_PURE_WHEEL": "1"}
    argv = [sys.executable, "-m", "build", "--wheel", "--outdir", str(tmp / "dist-pure")]
    step("build the pure wheel", argv, ROOT, pure_env)
    (platform_wheel,) = (tmp / "dist").glob("*.whl")
    (pure_wheel,) = (tmp / "dist-pure").glob("*.whl")
    return platform_wheel, pure_wheel


def main() -> int:
    version = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
    with tempfile.TemporaryDirectory(prefix="wheel-check-") as scratch:
        tmp = Path(scratch)
        platform_wheel, pure_wheel = build(tmp)
        for name, checked in [("platform", check_platform_wheel), ("pure", check_pure_wheel)]:
            folder = tmp / name
            folder.mkdir()
            print(f"\nthe {name} wheel")
            checked(platform_wheel if name == "platform" else pure_wheel, folder, version)
    print("wheel check passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
