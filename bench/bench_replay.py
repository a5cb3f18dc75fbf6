"""What ``arena twin replay`` costs beside the run it replays, and how far the twin was.

    python bench/bench_replay.py [--repeats 5] [--no-table]

Runs made here: ``four_robots`` and ``hardware_smoke`` on the twin (camera-fed), and
``hardware_smoke`` through the hardware backend on the emulated table built as
``hidden_table`` while the host runs the nominal scenario (in real time; ``--no-table`` skips
it). Each run's replay is timed in-process (``twin.replay.replay_open_loop``) and as a whole
``arena twin replay RUN --json`` process, beside the run's own wall time (its summary's, the
loop alone) and ``python -c "import numpy, cv2"`` timed in the same run; the replay's
position RMSE is printed with the nominal twin and, for the hidden table, with the table's
own profile laid over the twin. The closed-loop replay (``--closed-loop``: the scenario,
controller and safety filter on the twin) is timed once per run, with each robot's time to
goal beside the run's.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from common import median_seconds, report  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def process_wall(argv: list[str], repeats: int) -> tuple[float, str]:
    """Median wall time of a process, after one run that warms the page cache; its output."""
    out = ""
    samples = []
    for k in range(repeats + 1):
        started = time.perf_counter()
        done = subprocess.run(argv, capture_output=True, text=True, cwd=ROOT, check=True)
        if k:
            samples.append(time.perf_counter() - started)
        out = done.stdout
    return statistics.median(samples), out


def twin_run(scenario: str, out: Path) -> None:
    argv = [sys.executable, "-m", "arena.cli", "run", scenario, "--out", str(out)]
    subprocess.run([*argv, "--rerun", "off", "--no-progress"], cwd=ROOT, check=True, capture_output=True)


def table_run(out: Path) -> None:
    """hardware_smoke through the hardware backend on the table emulated as hidden_table."""
    from arena.cli import main as arena
    from emulation.table import RealTimeTwin
    from stack.config import load_config
    from tests.emulated_table import free_port

    table = RealTimeTwin(
        load_config("hardware_smoke", profile="hidden_table"), out.parent / "xbee", camera_port=free_port()
    )
    try:
        time.sleep(0.3)
        argv = ["run", "hardware_smoke", "--backend", "hardware", "--serial", str(table.link)]
        argv += ["--camera", table.url, "--out", str(out), "--rerun", "off", "--no-progress"]
        if arena([*argv, "--duration", "40"]) != 0:
            raise SystemExit("the run on the emulated table did not reach its goals")
    finally:
        table.close()


def in_process(folder: Path, profile: str | None, repeats: int) -> tuple[float, dict]:
    from run.run_logs import read_robot_logs, read_summary
    from stack.config import load_config
    from twin.replay import replay_open_loop

    summary = read_summary(folder)
    config = load_config(summary["scenario"], profile=profile)
    logs = read_robot_logs(folder)
    result = replay_open_loop(config, logs, seed=summary["seed"])
    return median_seconds(
        lambda: replay_open_loop(config, logs, seed=summary["seed"]), repeats
    ), result.as_json()


def closed_loop(folder: Path, profile: str | None) -> tuple[float, str]:
    from run.closed_loop import replay_closed_loop
    from run.run_logs import read_summary
    from stack.config import load_config

    summary = read_summary(folder)
    config = load_config(summary["scenario"], profile=profile)
    started = time.perf_counter()
    figures = replay_closed_loop(config, summary)
    goals = ", ".join(
        f"robot {rid} {robot['time_to_goal_s']['twin']} s (run {robot['time_to_goal_s']['run']} s)"
        for rid, robot in figures["robots"].items()
    )
    return time.perf_counter() - started, goals


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--no-table", action="store_true", help="skip the run on the emulated table")
    args = parser.parse_args()
    base = process_wall([sys.executable, "-c", "import numpy, cv2"], args.repeats)[0]
    rows = [("python -c 'import numpy, cv2' (baseline)", f"{base * 1e3:.0f} ms")]
    with tempfile.TemporaryDirectory() as scratch:
        runs: list[tuple[str, Path, list[str | None]]] = []
        for scenario in ("four_robots", "hardware_smoke"):
            folder = Path(scratch) / scenario
            twin_run(scenario, folder)
            runs.append((f"{scenario} on the twin", folder, [None]))
        if not args.no_table:
            folder = Path(scratch) / "table" / "run"
            folder.parent.mkdir()
            table_run(folder)
            runs.append(("hardware_smoke on the hidden table", folder, [None, "hidden_table"]))
        for name, folder, profiles in runs:
            run_wall_s = json.loads((folder / "summary.json").read_text())["wall_s"]
            rows.append((f"{name}: the run's own wall time", f"{run_wall_s * 1e3:.0f} ms"))
            for profile in profiles:
                twin = "nominal twin" if profile is None else f"twin with {profile}"
                replay_s, figures = in_process(folder, profile, args.repeats)
                argv = [sys.executable, "-m", "arena.cli", "twin", "replay", str(folder), "--json"]
                argv += [] if profile is None else ["--profile", profile]
                process_s, _ = process_wall(argv, args.repeats)
                rows += [
                    (
                        f"  replay on the {twin}, in-process",
                        f"{replay_s * 1e3:.0f} ms ({replay_s / run_wall_s:.2f}x the run's wall time)",
                    ),
                    (
                        f"  arena twin replay on the {twin}, whole process",
                        f"{process_s * 1e3:.0f} ms ({process_s / base:.1f}x the baseline, "
                        f"{process_s / run_wall_s:.2f}x the run's wall time)",
                    ),
                    (
                        f"  open-loop position RMSE on the {twin}",
                        f"{figures['open_loop_position_rmse_mm']} mm (heading "
                        f"{figures['open_loop_heading_rmse_deg']} deg, {figures['sim_s']} s simulated)",
                    ),
                ]
                closed_s, goals = closed_loop(folder, profile)
                rows += [
                    (
                        f"  closed-loop replay on the {twin}, in-process, once",
                        f"{closed_s * 1e3:.0f} ms ({closed_s / run_wall_s:.2f}x the run's wall time)",
                    ),
                    (f"  closed loop on the {twin}: time to goal", goals),
                ]
    report("arena twin replay (open and closed loop) beside the run it replays", rows)


if __name__ == "__main__":
    main()
