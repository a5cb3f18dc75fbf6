"""What a lab program costs: its process's start, a step across the process boundary, and a
whole ``arena lab check`` of a 60-s four-robot program, each beside a baseline in the same run.

    python bench/bench_lab.py [--duration S] [--feedback camera|truth] [--queue N]

- start: a confined program process up and its program imported, beside a bare
  ``python -c pass``;
- step: ``step(obs)`` of the shipped example for four robots, through the process (JSON
  both ways, the commands checked), beside the same call in this process;
- check: ``arena lab check lab/examples/go_to_goal.py --episodes 1`` as a user types it (a
  fresh process: imports, the twin, the survey, the program's process), beside ``arena run
  four_robots`` over the same simulated time, and beside ``python -c "import numpy, cv2"``;
- the lab server: one job's turnaround from submission to results fetched (on the twin its
  check goes beside its run), beside its run phase alone in a fresh process; then
  ``--queue`` jobs submitted at once (each submission's answer time, and how long the queue
  takes to drain); then one job's turnaround on the emulated table, where the run takes its
  real time.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from common import median_seconds, report  # noqa: E402

from lab.client import LabClient  # noqa: E402
from lab.commands import CommandCheck  # noqa: E402
from lab.contract import Observation  # noqa: E402
from lab.process import ProgramProcess  # noqa: E402

ROOT = Path(__file__).parents[1]
EXAMPLE = ROOT / "lab" / "examples" / "go_to_goal.py"
OBS = Observation(
    t_s=1.0,
    dt_s=1 / 30,
    poses={1: (0.2, 0.2, 0.0), 2: (1.0, 0.2, 3.1), 3: (0.2, 0.6, 0.0), 4: (1.0, 0.6, 3.1)},
    goals={1: (1.0, 0.6), 2: (0.2, 0.6), 3: (1.0, 0.2), 4: (0.2, 0.2)},
    obstacles=[[(0.5, 0.3), (0.7, 0.3), (0.7, 0.5), (0.5, 0.5)]],
)
INFO = {
    "robot_ids": [1, 2, 3, 4],
    "table_m": [1.2, 0.8],
    "dt_s": 1 / 30,
    "goals": [[rid, list(goal)] for rid, goal in OBS.goals.items()],
    "max_speed_m_s": 0.2,
    "max_turn_rad_s": 5.0,
    "robot_radius_m": 0.042,
    "goal_tolerance_m": 0.01,
}


def fresh(command: list[str]) -> float:
    started = time.perf_counter()
    subprocess.run(command, check=False, capture_output=True, cwd=ROOT)
    return time.perf_counter() - started


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0)
    parser.add_argument("--feedback", choices=("camera", "truth"), default="camera")
    parser.add_argument("--queue", type=int, default=50)
    args = parser.parse_args()
    scratch = Path(tempfile.mkdtemp(prefix="bench-lab-"))

    def start_and_close() -> None:
        with ProgramProcess(EXAMPLE, scratch / "s", scratch / "out.txt"):
            pass

    start = median_seconds(start_and_close, repeats=5)
    bare = median_seconds(lambda: fresh([sys.executable, "-c", "pass"]), repeats=5)
    report(
        "a program's process",
        [
            ("confined, program imported", f"{start * 1000:.0f} ms"),
            ("bare python -c pass", f"{bare * 1000:.0f} ms ({start / bare:.2f}x)"),
        ],
    )

    spec = importlib.util.spec_from_file_location("example", EXAMPLE)
    assert spec is not None and spec.loader is not None
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    example.setup(type("Info", (), {"max_turn_rad_s": 5.0, "robot_ids": (1, 2, 3, 4), "table_m": (1.2, 0.8)}))
    check = CommandCheck([1, 2, 3, 4], 0.2, 0.04)
    obs = OBS.as_json(obstacles=False)  # as the pilot sends a step: the obstacles went with the first
    with ProgramProcess(EXAMPLE, scratch / "s", scratch / "out.txt") as process:
        process.setup(INFO)
        process.step(OBS.as_json())
        across = median_seconds(lambda: check(process.step(obs)), repeats=2001, warmup=50)
    inside = median_seconds(lambda: example.step(OBS), repeats=2001, warmup=50)
    report(
        "one step of the example, four robots (median of 2,001)",
        [
            ("through the program's process", f"{across * 1e6:.0f} us"),
            ("the same call in this process", f"{inside * 1e6:.1f} us ({across / inside:.0f}x)"),
            ("share of a 33 ms control period", f"{100 * across / (1 / 30):.2f} %"),
        ],
    )

    out = scratch / "check"
    arena = [sys.executable, "-m", "arena.cli"]
    check_s = fresh(
        [
            *arena,
            "lab",
            "check",
            str(EXAMPLE),
            "four_robots",
            "--episodes",
            "1",
            "--duration",
            str(args.duration),
            "--feedback",
            args.feedback,
            "--json",
            "--out",
            str(out),
        ]
    )
    verdict = json.loads((out / "check.json").read_text())
    simulated = verdict["runs"][0]["sim_s"]
    run_s = fresh(
        [
            *arena,
            "run",
            "four_robots",
            "--duration",
            str(simulated),
            "--feedback",
            args.feedback,
            "--rerun",
            "off",
            "--no-progress",
            "--out",
            str(scratch / "run"),
        ]
    )
    run_summary = json.loads((scratch / "run" / "summary.json").read_text())
    imports = fresh([sys.executable, "-c", "import numpy, cv2"])
    report(
        f"arena lab check of the example, four robots, {args.feedback}-fed, a fresh process",
        [
            (
                "check, one episode",
                f"{check_s:.1f} s for {simulated:.0f} s simulated ({simulated / check_s:.1f}x real time)",
            ),
            (
                "arena run four_robots (the PID)",
                f"{run_s:.1f} s for {run_summary['duration_s']:.0f} s simulated "
                f"({run_summary['duration_s'] / run_s:.1f}x real time)",
            ),
            ("python -c 'import numpy, cv2'", f"{imports:.2f} s ({check_s / imports:.0f}x)"),
            ("the program's steps", f"{verdict['steps']}, {verdict['step_ms']['mean']:.2f} ms mean"),
        ],
    )
    server_figures(args.duration, args.queue, scratch)


def start_server(state: Path, *extra: str) -> tuple[subprocess.Popen[bytes], LabClient]:
    """``arena lab serve`` on a free port, once it answers."""
    import socket

    from lab.client import LabClient, LabClientError

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    server = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "arena.cli",
            "lab",
            "serve",
            "--state",
            str(state),
            "--port",
            str(port),
            *extra,
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        cwd=ROOT,
    )
    client = LabClient(f"http://127.0.0.1:{port}")
    while True:
        try:
            client.jobs()
            return server, client
        except LabClientError:
            time.sleep(0.05)


def wait(client: LabClient, job_id: str) -> dict:
    while (status := client.status(job_id))["state"] not in ("done", "failed", "cancelled"):
        time.sleep(0.05)
    return status


def turnaround(
    client: LabClient, scenario: str, duration_s: float, out: Path
) -> tuple[float, dict, dict, dict]:
    """One job of the example, submitted to results fetched [s]; its status, run summary and
    check verdict."""
    started = time.perf_counter()
    job = client.submit(EXAMPLE, scenario, {"duration_s": duration_s})
    status = wait(client, job["id"])
    client.results(job["id"], out)
    took = time.perf_counter() - started
    run = json.loads((out / "results" / "summary.json").read_text())
    return took, status, run, json.loads((out / "check.json").read_text())


RUN_ALONE = """
import sys
from pathlib import Path
from lab.job import JobOptions, run
from lab.server_settings import ServerSettings
run(Path(sys.argv[1]), sys.argv[2], JobOptions(duration_s=float(sys.argv[3])), ServerSettings())
"""
"""The job's run phase alone, as its own process would run it without the lab (imports, the
survey, the run, the results and the video): the baseline of a job's turnaround."""


def run_alone(scenario: str, duration_s: float, folder: Path) -> tuple[float, float]:
    """The run phase alone in a fresh process: its wall time and its loop's [s]."""
    folder.mkdir(parents=True)
    (folder / "program.py").write_bytes(EXAMPLE.read_bytes())
    took = fresh([sys.executable, "-c", RUN_ALONE, str(folder), scenario, str(duration_s)])
    return took, json.loads((folder / "results" / "summary.json").read_text())["wall_s"]


def server_figures(duration_s: float, queued: int, scratch: Path, repeats: int = 3) -> None:
    """A job's turnaround on a twin server (its check beside its run), beside the run phase
    alone in a fresh process, taken in turn ``repeats`` times; medians."""
    server, client = start_server(scratch / "state")
    try:
        jobs, alone, loops, checks = [], [], [], []
        for k in range(repeats):
            took, status, run, check = turnaround(client, "four_robots", duration_s, scratch / f"results-{k}")
            assert status["state"] == "done", status
            jobs.append(took)
            checks.append(check["check_s"])
            took, loop = run_alone("four_robots", run["duration_s"], scratch / f"alone-{k}")
            alone.append(took)
            loops.append(loop)
        job, by_itself, loop = (sorted(x)[len(x) // 2] for x in (jobs, alone, loops))
        report(
            f"the lab server, one job of the example ({duration_s:g} s, four robots, twin; "
            f"medians of {repeats})",
            [
                (
                    "submitted to results fetched",
                    f"{job:.1f} s (each: {', '.join(f'{t:.1f}' for t in jobs)})",
                ),
                (
                    "the run phase alone, a fresh process",
                    f"{by_itself:.1f} s ({job / by_itself:.2f}x); its loop {loop:.1f} s ({job / loop:.2f}x)",
                ),
                ("its check (truth-fed, beside the run)", f"{sorted(checks)[len(checks) // 2]:.1f} s"),
            ],
        )
        if queued:
            queue_figures(client, queued)
    finally:
        server.terminate()
        server.wait()
    table_figures(scratch)


def queue_figures(client: LabClient, queued: int) -> None:
    answers = []
    ids = []
    started = time.perf_counter()
    for _ in range(queued):
        t = time.perf_counter()
        ids.append(client.submit(EXAMPLE, "four_robots", {"duration_s": 5.0})["id"])
        answers.append(time.perf_counter() - t)
    submitted = time.perf_counter() - started
    t = time.perf_counter()
    last = client.status(ids[-1])
    status_s = time.perf_counter() - t
    states = [wait(client, i)["state"] for i in ids]
    drained = time.perf_counter() - started
    answers.sort()
    report(
        f"{queued} jobs submitted at once (5 s each)",
        [
            ("all submitted in", f"{submitted:.2f} s"),
            (
                "one submission's answer",
                f"median {answers[len(answers) // 2] * 1000:.0f} ms, slowest {answers[-1] * 1000:.0f} ms",
            ),
            (
                "a status with them queued",
                f"{status_s * 1000:.0f} ms (the last one's position {last['position']})",
            ),
            (
                "the queue drained in",
                f"{drained:.0f} s ({drained / queued:.1f} s a job); {states.count('done')} done",
            ),
        ],
    )


def table_figures(scratch: Path, duration_s: float = 30.0) -> None:
    """The same on the emulated table (``arena hardware emulate``: the coordinator on a serial
    line, the camera a stream, the twin in real time), where the run takes its real time."""
    sys.path.insert(1, str(ROOT))
    from tests.emulated_table import EmulatedTable

    table = EmulatedTable(scratch, own_process=True)
    try:
        server, client = start_server(
            scratch / "table-state",
            "--backend",
            "hardware",
            "--serial",
            str(table.link),
            "--camera",
            table.url,
        )
        try:
            took, status, run, check = turnaround(client, "hardware_smoke", duration_s, scratch / "table")
        finally:
            server.terminate()
            server.wait()
    finally:
        table.stop()
    report(
        f"the lab server on the emulated table, one job of the example ({duration_s:g} s, two robots)",
        [
            ("submitted to results fetched", f"{took:.1f} s ({status['state']}: {status['reason']})"),
            ("its run phase alone", f"{run['wall_s']:.1f} s ({took / run['wall_s']:.2f}x)"),
            ("its check phase (the twin, truth-fed)", f"{check['check_s']:.1f} s"),
        ],
    )


if __name__ == "__main__":
    main()
