"""What the lab's sandbox costs a program: its process's start and a step's round trip in the
bubblewrap sandbox, beside the same under the process's own confinement alone (rlimits,
Landlock, the seccomp allowlist: the lab before the sandbox, and its fallback without
bubblewrap), timed in the same run, beside ``python -c "import numpy, cv2"``.

    python bench/bench_sandbox.py [--repeats 15] [--steps 2001] [--duration 20]

- start: ``ProgramProcess.start`` to the program imported (the shipped example), and its
  close (the scratch taken out of the sandbox);
- step: ``step(obs)`` of the example for four robots, through the process;
- bubblewrap alone: ``bwrap`` with the sandbox's view running ``true``;
- a check: ``check_program`` of the example on ``four_robots``, one truth-fed episode of
  ``--duration`` s, in this process (its imports done), each way.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from bench_lab import EXAMPLE, INFO, OBS  # noqa: E402
from common import median_seconds, report  # noqa: E402

from lab.commands import CommandCheck  # noqa: E402
from lab.process import ProgramProcess  # noqa: E402
from lab.sandbox.bwrap import SandboxSpec, bwrap_command  # noqa: E402
from lab.sandbox.probe import Machine, probe  # noqa: E402

ROOT = Path(__file__).parents[1]


def fresh(command: list[str]) -> float:
    started = time.perf_counter()
    subprocess.run(command, check=False, capture_output=True, cwd=ROOT)
    return time.perf_counter() - started


def starts(machines: list[Machine], scratch: Path, repeats: int) -> list[float]:
    """A program's start (and close) under each of ``machines``, taken in turn ``repeats``
    times (a load that drifts falls on both alike): the medians [s]."""
    taken: list[list[float]] = [[] for _ in machines]
    for k in range(repeats + 1):
        for machine, samples in zip(machines, taken, strict=True):
            started = time.perf_counter()
            with ProgramProcess(EXAMPLE, scratch / "s", scratch / "out.txt", machine=machine):
                pass
            if k:  # the first round warms up
                samples.append(time.perf_counter() - started)
    return [statistics.median(samples) for samples in taken]


def step_s(machine: Machine, scratch: Path, steps: int) -> float:
    """A step's round trip under ``machine``, the median of ``steps`` [s]."""
    check = CommandCheck([1, 2, 3, 4], 0.2, 0.04)
    obs = OBS.as_json(obstacles=False)
    with ProgramProcess(EXAMPLE, scratch / "s", scratch / "out.txt", machine=machine) as process:
        process.setup(INFO)
        process.step(OBS.as_json())
        return median_seconds(lambda: check(process.step(obs)), repeats=steps, warmup=50)


def check_s(machine: Machine, out: Path, duration_s: float) -> float:
    """One episode's check of the example with every program process under ``machine`` [s]."""
    import lab.process
    from lab.check import check_program

    lab.process.probe = lambda: machine  # (the check makes its processes with the default)
    report_ = check_program(
        EXAMPLE,
        "four_robots",
        episodes=1,
        faults="none",
        seed=0,
        out=out,
        duration_s=duration_s,
        feedback="truth",
    )
    assert report_.passed, report_.as_json()["errors"]
    return report_.check_s


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--steps", type=int, default=2001)
    parser.add_argument("--duration", type=float, default=20.0)
    args = parser.parse_args()
    machine = probe()
    if machine.bwrap is None:
        raise SystemExit(f"no sandbox on this machine: {'; '.join(machine.missing)}")
    alone = Machine(bwrap=None, as_root=machine.as_root, cgroup=None)
    scratch = Path(tempfile.mkdtemp(prefix="bench-sandbox-"))
    start_alone, start_sandboxed = starts([alone, machine], scratch, args.repeats)
    confined = start_alone, step_s(alone, scratch, args.steps)
    sandboxed = start_sandboxed, step_s(machine, scratch, args.steps)
    read, write = os.pipe()
    example = os.open(EXAMPLE, os.O_RDONLY)
    spec = SandboxSpec(((EXAMPLE.name, example),), 1 << 20, write, machine.as_root)
    bwrap_true = median_seconds(
        lambda: subprocess.run(
            bwrap_command(machine.bwrap, spec, ["true"]), pass_fds=(write, example), check=True
        ),
        repeats=args.repeats,
    )
    for fd in (write, read, example):
        os.close(fd)
    check_s(alone, scratch / "warm", args.duration)  # the imports, once
    checks = [check_s(m, scratch / f"check-{k}", args.duration) for k, m in enumerate((alone, machine))]
    bare = median_seconds(lambda: fresh([sys.executable, "-c", "pass"]), repeats=args.repeats)
    imports = median_seconds(lambda: fresh([sys.executable, "-c", "import numpy, cv2"]), repeats=args.repeats)
    version = subprocess.run([machine.bwrap, "--version"], capture_output=True, text=True).stdout.strip()
    print(version)
    print(f"as root: {machine.as_root}; missing: {'; '.join(machine.missing) or 'nothing'}")
    report(
        f"a program's process, the shipped example (medians of {args.repeats}, the two taken in turn)",
        [
            ("start and close, process confinement alone", f"{confined[0] * 1000:.0f} ms"),
            (
                "start and close, in the sandbox",
                f"{sandboxed[0] * 1000:.0f} ms ({sandboxed[0] / confined[0]:.2f}x, "
                f"+{(sandboxed[0] - confined[0]) * 1000:.0f} ms)",
            ),
            ("bubblewrap alone, the sandbox's view, `true`", f"{bwrap_true * 1000:.1f} ms"),
            ("python -c pass", f"{bare * 1000:.0f} ms"),
            (
                "python -c 'import numpy, cv2'",
                f"{imports * 1000:.0f} ms (the sandboxed start is {sandboxed[0] / imports:.2f}x it)",
            ),
        ],
    )
    report(
        f"one step of the example, four robots, through the process (median of {args.steps})",
        [
            ("process confinement alone", f"{confined[1] * 1e6:.0f} us"),
            ("in the sandbox", f"{sandboxed[1] * 1e6:.0f} us ({sandboxed[1] / confined[1]:.2f}x)"),
            ("share of a 33 ms control period", f"{100 * sandboxed[1] / (1 / 30):.2f} %"),
        ],
    )
    report(
        f"a check of the example, one truth-fed episode of {args.duration:g} s, four robots",
        [
            ("process confinement alone", f"{checks[0]:.2f} s"),
            ("in the sandbox", f"{checks[1]:.2f} s ({checks[1] / checks[0]:.2f}x)"),
        ],
    )


if __name__ == "__main__":
    main()
