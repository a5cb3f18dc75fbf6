"""The lab server beside its workers: how fast it answers while it packs a job's results, and
how soon a job whose worker was killed runs again.

    python bench/bench_lab_workers.py [--files N] [--lease S]

- status while packing: a server with an ended job of ``--files`` small files and a 32 MB
  video (the results a program that writes many files leaves); its results asked for once
  (the archive is built then, in a thread off the event loop), and status requests every
  10 ms meanwhile: their answer times, beside the same requests with nothing packed, and the
  pack's own time (the issue's aim: under 100 ms while another job's results are packed);
- kill -9 to running again: a ``--workers-only`` server with ``--lease`` and two twin
  workers; a job running on one, which is killed with SIGKILL; the time until the job runs
  on the other (the lease's lapse, a quarter-lease sweep, the other worker's poll and its
  job process's start), beside the lease itself.

Both beside ``python -c "import numpy, cv2"`` timed in the same run.
"""

from __future__ import annotations

import argparse
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from common import baseline_import_s, free_port, report  # noqa: E402

from lab.client import LabClient, LabClientError  # noqa: E402
from lab.job import job_folder  # noqa: E402
from lab.queue import JobQueue  # noqa: E402

ROOT = Path(__file__).parents[1]
STILL = "def step(obs):\n    return {}\n"


def serve(state: Path, *extra: str) -> tuple[subprocess.Popen[str], str]:
    port = free_port()
    argv = ["lab", "serve", "--state", str(state), "--port", str(port), *extra]
    server = subprocess.Popen(
        [sys.executable, "-m", "arena.cli", *argv],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    assert server.stdout is not None
    for line in server.stdout:
        if line.startswith("lab server on"):
            break
    url = f"http://127.0.0.1:{port}"
    while True:
        try:
            LabClient(url).jobs()
            return server, url
        except LabClientError:
            time.sleep(0.05)


def ended_job(state: Path, files: int) -> str:
    queue = JobQueue(state / "lab.sqlite")
    job = queue.submit("local", "p.py", "maze", "{}")
    queue.claim()
    queue.move(job.id, "done", "for the bench")
    scratch = job_folder(state, job.id) / "results" / "scratch"
    scratch.mkdir(parents=True)
    for k in range(files):
        (scratch / f"f{k:06d}.txt").write_text(f"{k}\n")
    (job_folder(state, job.id) / "results" / "camera.webm").write_bytes(os.urandom(32 << 20))
    return job.id


def status_times(client: LabClient, job_id: str, until: threading.Event, most: int) -> list[float]:
    times: list[float] = []
    while not until.is_set() and len(times) < most:
        started = time.perf_counter()
        client.status(job_id)
        times.append(time.perf_counter() - started)
        time.sleep(0.01)
    return times


def while_packing(files: int) -> list[tuple[str, str]]:
    with tempfile.TemporaryDirectory() as scratch:
        state = Path(scratch) / "state"
        job_id = ended_job(state, files)
        server, url = serve(state, "--workers-only")
        client = LabClient(url)
        try:
            idle = status_times(client, job_id, threading.Event(), 50)
            packed = threading.Event()
            took: list[float] = []

            def fetch() -> None:
                started = time.perf_counter()
                try:
                    LabClient(url, timeout_s=900.0).archive(job_id)
                    took.append(time.perf_counter() - started)
                finally:
                    packed.set()

            fetcher = threading.Thread(target=fetch)
            fetcher.start()
            busy = status_times(client, job_id, packed, 100_000)
            fetcher.join()
        finally:
            server.send_signal(signal.SIGTERM)
            server.wait(60)
    return [
        ("status, idle (median / max)", f"{1000 * statistics.median(idle):.1f} / {1000 * max(idle):.1f} ms"),
        (
            f"status while {files:,} files + 32 MB are packed (median / max, {len(busy)} requests)",
            f"{1000 * statistics.median(busy):.1f} / {1000 * max(busy):.1f} ms",
        ),
        ("  over 100 ms", f"{sum(t > 0.1 for t in busy)} of {len(busy)}"),
        ("the results request (the pack and the transfer)", f"{took[0]:.2f} s"),
    ]


def worker(url: str, name: str, state: Path) -> subprocess.Popen[str]:
    argv = ["lab", "worker", "--server", url, "--name", name, "--state", str(state), "--poll", "0.1"]
    process = subprocess.Popen(
        [sys.executable, "-m", "arena.cli", *argv],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    assert process.stdout is not None
    for line in process.stdout:
        if line.startswith("lab worker"):
            break
    return process


def wait(client: LabClient, job_id: str, holds, timeout_s: float = 600.0) -> dict:
    deadline = time.monotonic() + timeout_s
    while not holds(status := client.status(job_id)):
        if time.monotonic() > deadline:
            raise TimeoutError(status)
        time.sleep(0.02)
    return status


def kill_to_running(lease_s: float) -> list[tuple[str, str]]:
    with tempfile.TemporaryDirectory() as scratch:
        folder = Path(scratch)
        server, url = serve(folder / "state", "--workers-only", "--lease", str(lease_s))
        workers = {name: worker(url, name, folder / name) for name in ("twin-a", "twin-b")}
        client = LabClient(url)
        try:
            (folder / "still.py").write_text(STILL)
            job_id = client.submit(folder / "still.py", "four_robots", {"duration_s": 600.0})["id"]
            first = wait(client, job_id, lambda s: s["state"] == "running")["worker"]
            killed_at = time.monotonic()
            workers[first].send_signal(signal.SIGKILL)
            workers[first].wait()
            again: dict = {}
            seen: dict[str, float] = {}  # when each step was first seen, after the kill
            while "running" not in seen:
                status = client.status(job_id)
                mine = status["worker"] == first and status["state"] in ("checking", "running")
                if not mine:
                    seen.setdefault("left", time.monotonic() - killed_at)
                    if status["state"] in ("checking", "running"):
                        seen.setdefault("leased", time.monotonic() - killed_at)
                        again = status
                        if status["state"] == "running":
                            seen["running"] = time.monotonic() - killed_at
                time.sleep(0.02)
            client.cancel(job_id)
            wait(client, job_id, lambda s: s["state"] == "cancelled")
        finally:
            for process in workers.values():
                if process.poll() is None:
                    process.send_signal(signal.SIGTERM)
                    process.wait(60)
            server.send_signal(signal.SIGTERM)
            server.wait(60)
    assert again["attempts"] == 2, again
    return [
        ("the lease", f"{lease_s:g} s"),
        ("kill -9 -> out of the killed worker's hands (its lease lapsed)", f"{seen['left']:.2f} s"),
        ("kill -9 -> leased by the other worker", f"{seen['leased']:.2f} s"),
        (
            "kill -9 -> running again",
            f"{seen['running']:.2f} s  ({seen['running'] / lease_s:.2f}x the lease)",
        ),
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--files", type=int, default=10_000)
    parser.add_argument("--lease", type=float, default=3.0)
    args = parser.parse_args()
    baseline = baseline_import_s()
    report("while a job's results are packed", while_packing(args.files))
    report("a worker killed mid-job", kill_to_running(args.lease))
    report("baseline", [('python -c "import numpy, cv2"', f"{baseline:.2f} s")])


if __name__ == "__main__":
    main()
