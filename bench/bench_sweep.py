"""Sweeps: cells per second of a 100-cell planning sweep in the local pool and on a local Ray,
with the same two workers, and each one's overhead per cell against the cell's own time.

    python bench/bench_sweep.py            (the Ray part needs the cluster extra)

The cells: Informed RRT* on the maze (N 3000, no time limit), seeds 0..99.
"Own time" is the sum of the cells' wall times measured inside the workers;
overhead = (wall x workers - own time) / own time, so 0 % is a perfect
split over the workers. "Warm": the executor's workers are up and their
libraries loaded; "fresh": the whole ``arena sweep`` process as a user starts
it, against ``python -c "import numpy, cv2"`` timed in the same run.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pyarrow.parquet as pq

sys.path.insert(0, str(Path(__file__).parent))
from common import report  # noqa: E402

from arena.sweep.runner import run_sweep  # noqa: E402
from arena.sweep.spec import load_spec  # noqa: E402
from arena.sweep.version import code_version  # noqa: E402
from arena.sweep.worker import CellTask, prepare_cells, run_cell  # noqa: E402

SPEC = """
[sweep]
name = "bench"
cell = "plan"
seeds = 100

[grid]
scenario = ["maze"]
"planner.planner" = ["informed"]
"""
WORKERS = 2


def timed_sweep(spec: Path, folder: Path, executor: str) -> tuple[float, float]:
    """(wall, the cells' own time) of one sweep through ``executor``."""
    loaded = load_spec(spec, code_version())
    shutil.rmtree(folder, ignore_errors=True)
    started = time.perf_counter()
    outcome = run_sweep(loaded, folder, executor=executor, workers=WORKERS, progress=False)
    wall = time.perf_counter() - started
    assert outcome.ran == 100 and outcome.failed == 0, outcome
    own = sum(r["wall_s"] for r in pq.read_table(folder / "results.parquet").to_pylist())
    return wall, own


def row(name: str, wall: float, own: float, serial_own: float) -> tuple[str, str]:
    overhead = (wall * WORKERS - own) / own
    against_serial = (wall * WORKERS - serial_own) / serial_own
    return (
        name,
        f"{100 / wall:6.1f} cells/s, wall {wall:5.2f} s, own {own:5.2f} s, overhead {overhead:+.1%} "
        f"(against the serial own time {against_serial:+.1%})",
    )


def fresh_process(spec: Path, folder: Path, extra: list[str]) -> float:
    shutil.rmtree(folder, ignore_errors=True)
    started = time.perf_counter()
    command = [sys.executable, "-m", "arena.cli", "sweep", str(spec), "--out", str(folder), "--no-progress"]
    subprocess.run([*command, "--workers", str(WORKERS), *extra], check=True, capture_output=True)
    return time.perf_counter() - started


def main() -> None:
    work = Path(tempfile.mkdtemp(prefix="bench_sweep_"))
    spec = work / "bench.toml"
    spec.write_text(SPEC)
    baseline = time.perf_counter()
    subprocess.run([sys.executable, "-c", "import numpy, cv2"], check=True)
    baseline = time.perf_counter() - baseline

    loaded = load_spec(spec, code_version())
    prepare_cells("plan")
    started = time.perf_counter()
    serial_own = 0.0
    for cell in loaded.cells:
        serial_own += run_cell(CellTask(cell.key, "plan", cell.params, 1.0, code_version()))["wall_s"]
    serial = time.perf_counter() - started
    rows = [
        ("serial, in this process (no executor)", f"{100 / serial:6.1f} cells/s, own {serial_own:5.2f} s")
    ]

    timed_sweep(spec, work / "warmup", "local")
    rows.append(
        row(
            "local pool, 2 workers (forked from the forkserver, cell code loaded as they start)",
            *timed_sweep(spec, work / "pool", "local"),
            serial_own,
        )
    )
    fresh = fresh_process(spec, work / "pool-fresh", [])
    rows.append(
        ("local pool, fresh `arena sweep` process", f"{fresh:5.2f} s = {fresh / baseline:.1f}x the baseline")
    )

    try:
        import ray
    except ImportError:
        rows.append(("Ray", "not installed (pip install -e '.[cluster]')"))
    else:
        started = time.perf_counter()
        ray.init(num_cpus=WORKERS, include_dashboard=False, log_to_driver=False)
        ray_start = time.perf_counter() - started
        try:
            cold = timed_sweep(spec, work / "ray-cold", "ray")
            warm = timed_sweep(spec, work / "ray", "ray")
        finally:
            ray.shutdown()
        rows.append(("local Ray, 2 CPUs: ray.init", f"{ray_start:5.2f} s"))
        rows.append(row("local Ray, first sweep (workers start, import)", *cold, serial_own))
        rows.append(row("local Ray, warm workers", *warm, serial_own))
        fresh = fresh_process(spec, work / "ray-fresh", ["--ray"])
        rows.append(
            (
                "local Ray, fresh `arena sweep --ray` process",
                f"{fresh:5.2f} s = {fresh / baseline:.1f}x the baseline",
            )
        )
    rows.append(("baseline: python -c 'import numpy, cv2'", f"{baseline:5.2f} s"))
    report("100-cell planning sweep (maze, informed, N 3000), 2 workers", rows)
    shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
