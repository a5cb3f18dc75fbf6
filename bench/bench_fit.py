"""``arena twin fit`` on the emulated hidden table: how close the fitted twin comes to the table,
how many runs a fit needs, and what replay and fit cost beside the run's own wall time.

    python bench/bench_fit.py [--table emulated|twin] [--runs 4] [--scenario four_robots]
                              [--controller ik] [--duration 90]

The table (``--table emulated``): ``arena hardware emulate SCENARIO --profile hidden_table``
in a process of its own (each wheel a few percent off, a 90 ms wheel lag, a 90 ms pose
latency), the host's ``arena run --backend hardware`` on the nominal scenario, in real time,
``--runs`` times (seeds 0, 1, ...). With ``--table twin`` the table is the twin built as
hidden_table (``arena run SCENARIO --profile hidden_table``): the same robots and timing with
no host's threads between a wish and its wheels, so what the fit finds is the drive model's
own, not the real-time emulation's timing. The last run is held out: the fits on the first
1, 2, ... runs are each tested on it. Printed, each beside what it is compared with:

- the open-loop replay's position RMSE on the held-out run (each robot and all) with the
  nominal twin, the table's own profile (``hidden_table``, the truth) and each fit;
- each fitted wheel's radius x gain against the table's (its error in percent), the fitted
  wheel lag and pose latency against the table's 90 ms and 90 ms;
- the closed-loop time to goal of each robot: the held-out run's, the nominal twin's, the
  twin's with the fit of every other run;
- the run's own wall time, the replay's and the fit's, and ``python -c "import numpy, cv2"``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from common import baseline_import_s, free_port, report  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
TABLE = "hidden_table"


def table_run(scenario: str, out: Path, *, seed: int, controller: str | None, duration_s: float) -> dict:
    """One run on the table emulated as hidden_table, in a process of its own; its summary."""
    link, port = out.parent / f"xbee-{seed}", free_port()
    argv = [sys.executable, "-m", "arena.cli", "hardware", "emulate", scenario, "--profile", TABLE]
    emulator = subprocess.Popen(
        [*argv, "--link", str(link), "--camera-port", str(port)], stdout=subprocess.PIPE, text=True, cwd=ROOT
    )
    try:
        assert emulator.stdout is not None
        for _ in range(3):
            emulator.stdout.readline()
        run = [
            sys.executable,
            "-m",
            "arena.cli",
            "run",
            scenario,
            "--backend",
            "hardware",
            "--serial",
            str(link),
        ]
        run += ["--camera", f"http://127.0.0.1:{port}/stream.mjpg", "--out", str(out), "--seed", str(seed)]
        run += ["--rerun", "off", "--no-progress", "--duration", str(duration_s)]
        run += [] if controller is None else ["--controller", controller]
        done = subprocess.run(run, cwd=ROOT, capture_output=True, text=True)
        if not (out / "summary.json").is_file():
            raise SystemExit(f"the run on the emulated table wrote no results: {done.stderr[-2000:]}")
    finally:
        emulator.terminate()
        emulator.communicate(timeout=30)
    return json.loads((out / "summary.json").read_text())


def twin_table_run(scenario: str, out: Path, *, seed: int, controller: str | None, duration_s: float) -> dict:
    """One run on the twin built as hidden_table (camera-fed); its summary."""
    run = [sys.executable, "-m", "arena.cli", "run", scenario, "--profile", TABLE, "--out", str(out)]
    run += ["--seed", str(seed), "--rerun", "off", "--no-progress", "--duration", str(duration_s)]
    run += [] if controller is None else ["--controller", controller]
    subprocess.run(run, cwd=ROOT, capture_output=True, text=True)
    if not (out / "summary.json").is_file():
        raise SystemExit(f"the run on the twin built as {TABLE} wrote no results")
    return json.loads((out / "summary.json").read_text())


def replay(folder: Path, profile: str | Path | None) -> tuple[float, dict]:
    from run.run_logs import read_robot_logs, read_summary
    from stack.config import load_config
    from twin.replay import replay_open_loop

    summary = read_summary(folder)
    config = load_config(summary["scenario"], profile=profile)
    started = time.perf_counter()
    result = replay_open_loop(config, read_robot_logs(folder), seed=summary["seed"])
    return time.perf_counter() - started, result.as_json()


def fit(folders: list[Path], out: Path) -> tuple[float, dict]:
    started = time.perf_counter()
    argv = [sys.executable, "-m", "arena.cli", "twin", "fit", *map(str, folders), "--out", str(out), "--json"]
    done = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True, check=True)
    return time.perf_counter() - started, json.loads(done.stdout)


def table_wheels(scenario: str) -> dict[str, tuple[float, float]]:
    """The table's own rim factors: each wheel's radius over the nominal times its gain."""
    from stack.config import load_config

    nominal = load_config(scenario).robot.wheel_radius_m
    units = load_config(scenario, profile=TABLE).robot.units
    return {
        rid: tuple(r / nominal * g for r, g in zip(u.wheel_radius_m or (), u.motor_gain or (), strict=True))
        for rid, u in units.items()
    }  # type: ignore[misc]


def closed_loop(folder: Path, profile: str | Path | None) -> dict:
    from run.closed_loop import replay_closed_loop
    from run.run_logs import read_summary
    from stack.config import load_config

    summary = read_summary(folder)
    return replay_closed_loop(load_config(summary["scenario"], profile=profile), summary)


def rmse_row(figures: dict) -> str:
    robots = ", ".join(
        f"{rid}: {r['open_loop_position_rmse_mm']}" for rid, r in figures["robots"].items() if r["samples"]
    )
    return f"{figures['open_loop_position_rmse_mm']} mm ({robots})"


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--table", choices=("emulated", "twin"), default="emulated")
    parser.add_argument("--runs", type=int, default=4, help="table runs; the last is held out")
    parser.add_argument("--scenario", default="four_robots")
    parser.add_argument("--controller", default=None, help="default: the scenario's")
    parser.add_argument("--duration", type=float, default=90.0, help="each run's limit [s]")
    args = parser.parse_args()
    rows: list[tuple[str, str]] = []

    def add(row: tuple[str, str]) -> None:
        """A row of the report, printed as it comes too (a run on the table takes minutes)."""
        rows.append(row)
        print(f"{row[0]}: {row[1]}", flush=True)

    add(("python -c 'import numpy, cv2' (baseline)", f"{baseline_import_s() * 1e3:.0f} ms"))
    truth = table_wheels(args.scenario)
    with tempfile.TemporaryDirectory() as scratch:
        folders = []
        for seed in range(args.runs):
            folder = Path(scratch) / f"run-{seed}"
            make = table_run if args.table == "emulated" else twin_table_run
            summary = make(
                args.scenario, folder, seed=seed, controller=args.controller, duration_s=args.duration
            )
            folders.append(folder)
            reached = sum(r["reached"] for r in summary["robots"].values())
            add(
                (
                    f"table run {seed}: the run's own wall time",
                    f"{summary['wall_s'] * 1e3:.0f} ms ({reached}/{len(summary['robots'])} robots at their "
                    f"goals, {summary['ended_by']})",
                )
            )
        held_out, training = folders[-1], folders[:-1]
        run_wall_s = json.loads((held_out / "summary.json").read_text())["wall_s"]
        for name, profile in (("the nominal twin", None), (f"the table's own {TABLE}", TABLE)):
            replay_s, figures = replay(held_out, profile)
            add((f"held-out run replayed on {name}: position RMSE", rmse_row(figures)))
            add(
                (
                    "  replay time (in-process)",
                    f"{replay_s * 1e3:.0f} ms ({replay_s / run_wall_s:.2f}x the run's)",
                )
            )
        for k in range(1, len(training) + 1):
            out = Path(scratch) / f"fit-{k}.toml"
            fit_s, fitted = fit(training[:k], out)
            _, figures = replay(held_out, out)
            add(
                (
                    f"fit on {k} run(s): fit time (whole process)",
                    f"{fit_s * 1e3:.0f} ms ({fit_s / run_wall_s:.2f}x a run's)",
                )
            )
            add(("  held-out run replayed on the fitted twin: RMSE", rmse_row(figures)))
            errors = [
                100 * (wheel["value"] / truth[rid][side] - 1)
                for rid, wheels in fitted["wheel_rim"].items()
                for side, wheel in enumerate(wheels)
            ]
            add(
                (
                    "  wheels' radius x gain against the table's",
                    f"worst {max(map(abs, errors)):.2f} %, each "
                    + " ".join(f"{e:+.2f}" for e in errors)
                    + " %",
                )
            )
            add(
                (
                    "  wheel lag, pose latency (the table: 90 ms, 90 ms)",
                    f"{fitted['motor_time_constant_s']['value'] * 1e3:.1f} +- "
                    f"{fitted['motor_time_constant_s']['sigma'] * 1e3:.1f} ms, "
                    f"{fitted['pose_latency_s']['value'] * 1e3:.1f} +- "
                    f"{fitted['pose_latency_s']['sigma'] * 1e3:.1f} ms; "
                    f"radio pace {fitted['frame_spacing_s']} s",
                )
            )
            add(("  not identified", "; ".join(sorted(fitted["not_identified"]))))
        last = Path(scratch) / f"fit-{len(training)}.toml"
        for name, profile in (
            ("the nominal twin", None),
            (f"the twin fitted on {len(training)} run(s)", last),
        ):
            started = time.perf_counter()
            figures = closed_loop(held_out, profile)
            goals = ", ".join(
                f"{rid}: {robot['time_to_goal_s']['twin']} s (run {robot['time_to_goal_s']['run']} s)"
                for rid, robot in figures["robots"].items()
            )
            add((f"closed loop on {name}: time to goal", goals))
            closed_s = time.perf_counter() - started
            add(
                (
                    "  closed-loop replay time",
                    f"{closed_s * 1e3:.0f} ms ({closed_s / run_wall_s:.2f}x the run's)",
                )
            )
    table = f"the emulated {TABLE} table" if args.table == "emulated" else f"the twin built as {TABLE}"
    report(f"arena twin fit on {table} ({args.scenario})", rows)


if __name__ == "__main__":
    main()
