"""The controller study on a table, on the nominal twin and on the twin fitted to the table:
do the findings the twin reproduces change once it is fitted?

python bench/bench_fidelity.py [--seeds 5] [--feedback truth] [--workers 2] [--pose-prediction none]

The table is the twin built as ``hidden_table`` (each wheel a few percent off, a 90 ms wheel
loop, a 90 ms pose latency: configs/profiles/hidden_table.toml). One ``four_robots`` run on
it (the IK controller, 27 s) is fitted (``arena twin fit``); then the reference's controller
study (``arena experiment controllers``: the heading PID at 4, 8 and 16 mm/s, the IK
controller at k = 3, 5 and 7, on the maze) runs three times, on the same seeds: on the table,
on the nominal twin and on the fitted twin. Printed: each finding's verdict on each, each
figure of each controller on each, and how far the nominal and the fitted twin are from
the table (the median over the figures of |twin - table| / |table|); the run's, the fit's
and each study's wall time, beside a fresh ``python -c "import numpy, cv2"``.

``--pose-prediction`` is what the controllers steer on everywhere (``timing.pose_prediction``):
"none" by default, as the reference steered, whose findings the study tests; "wheels", the
stack's default, takes the loop's dead time away, and with it the findings that came of it.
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
from common import baseline_import_s, report  # noqa: E402

FIGURES = (
    "time_s",
    "max_heading_error_deg",
    "ise_heading",
    "ise_position",
    "total_variation_rpm",
    "max_v_mm_s",
)


def arena(*args: str) -> tuple[float, str]:
    """``arena ARGS`` in a process of its own: its wall time and its standard output."""
    started = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "arena.cli", *args], capture_output=True, text=True)
    if done.returncode not in (0, 1):  # (1: a study with a robot short of its goal)
        raise SystemExit(f"arena {' '.join(args)} failed ({done.returncode}): {done.stderr[-2000:]}")
    return time.perf_counter() - started, done.stdout


def study(out: Path, profile: str | None, args: argparse.Namespace) -> tuple[float, dict]:
    given = ["--profile", profile] if profile else []
    seeds = ["--seeds", str(args.seeds), "--feedback", args.feedback, "--workers", str(args.workers)]
    wall_s, printed = arena("experiment", "controllers", *given, *seeds, "--json", "--out", str(out))
    return wall_s, json.loads(printed)


def label(row: dict) -> str:
    if row["controller"] == "pid":
        return f"PID {row['speed_m_s'] * 1000:.0f} mm/s"
    return f"IK k = {row['gain']:g}"


def off(twin: dict, table: dict) -> float:
    """The median over every controller's figures of |twin - table| / |table|."""
    gaps = [
        abs(a[name] - b[name]) / abs(b[name])
        for a, b in zip(twin["rows"], table["rows"], strict=True)
        for name in FIGURES
        if a.get(name) is not None and b.get(name)
    ]
    return statistics.median(gaps)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--feedback", choices=("truth", "camera"), default="truth")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--pose-prediction", choices=("none", "now", "wheels"), default="none")
    args = parser.parse_args()
    baseline_s = baseline_import_s()
    work = Path(tempfile.mkdtemp(prefix="bench-fidelity-"))

    def steering(name: str, profile: Path | None) -> str:
        """``profile`` (or nothing) with the controllers steering on ``--pose-prediction``."""
        path = work / f"{name}-steering.toml"
        include = "" if profile is None else f"include = {json.dumps(str(profile))}\n"
        path.write_text(f'{include}[timing]\npose_prediction = "{args.pose_prediction}"\n')
        return str(path)

    table = Path(__file__).resolve().parents[1] / "configs" / "profiles" / "hidden_table.toml"
    run_s, _ = arena(
        "run",
        "four_robots",
        "--profile",
        steering("run", table),
        "--controller",
        "ik",
        "--out",
        str(work / "run"),
        "--no-progress",
    )
    fit_s, _ = arena("twin", "fit", str(work / "run"), "--out", str(work / "fitted.toml"))
    studies = {}
    walls = {}
    for name, profile in (("table", table), ("nominal", None), ("fitted", work / "fitted.toml")):
        walls[name], studies[name] = study(work / f"study-{name}", steering(name, profile), args)
    rows = [
        ("run on the table (four_robots, IK)", f"{run_s:.1f} s ({run_s / baseline_s:.1f}x the import)"),
        ("fit to that run", f"{fit_s:.1f} s ({fit_s / baseline_s:.1f}x)"),
    ]
    rows += [(f"study on the {name}", f"{s:.1f} s ({s / baseline_s:.0f}x)") for name, s in walls.items()]
    rows.append(('python -c "import numpy, cv2"', f"{baseline_s:.2f} s"))
    report(
        f"the controller study, {args.seeds} seed(s), {args.feedback}-fed, steering on poses "
        f"predicted {args.pose_prediction!r}: cost",
        rows,
    )
    verdicts = [
        (
            f"{k + 1}. {finding['finding'][:70]}",
            "  ".join(f"{studies[n]['findings'][k]['verdict']:>30}" for n in studies),
        )
        for k, finding in enumerate(studies["table"]["findings"])
    ]
    report("each finding's verdict: " + "  ".join(f"{n:>30}" for n in studies), verdicts)
    figures = []
    for k, row in enumerate(studies["table"]["rows"]):
        for name in FIGURES:
            values = [studies[n]["rows"][k].get(name) for n in studies]
            shown = "  ".join("-" if v is None else f"{v:>12,.1f}" for v in values)
            figures.append((f"{label(row)}: {name}", shown))
    report("each figure (mean over the seeds): " + "  ".join(f"{n:>12}" for n in studies), figures)

    def agreeing(twin: str) -> int:
        """Findings whose conclusion (holds, does not hold) on ``twin`` is the table's; a
        verdict's qualifier ("within the seeds' spread") aside."""
        pairs = zip(studies[twin]["findings"], studies["table"]["findings"], strict=True)
        return sum(a["verdict"].split(":")[0] == b["verdict"].split(":")[0] for a, b in pairs)

    same, nominal_same = agreeing("fitted"), agreeing("nominal")
    total = len(studies["table"]["findings"])
    report(
        "the twins against the table",
        [
            ("findings concluded as on the table, nominal twin", f"{nominal_same} of {total}"),
            ("findings concluded as on the table, fitted twin", f"{same} of {total}"),
            (
                "figures off the table's (median), nominal twin",
                f"{off(studies['nominal'], studies['table']):.1%}",
            ),
            (
                "figures off the table's (median), fitted twin",
                f"{off(studies['fitted'], studies['table']):.1%}",
            ),
        ],
    )


if __name__ == "__main__":
    main()
