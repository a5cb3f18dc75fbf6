"""The control tick and the whole mission loop.

    python bench/bench_mission.py

Control tick = collision monitor + controllers + wheel conversion for the whole
fleet (no perception, no radio). Loop real-time factor = simulated seconds per
wall second of Mission.run on the twin, four_robots at 40 mm/s, with camera
feedback (every frame rendered and perceived) and with truth feedback; their
ratio is what the camera costs a tick. Then whole ``arena run four_robots``
processes as a user meets them: the loop's wall time from their summaries,
camera against truth feedback (no recording), and what writing the recording
adds to it (``make run`` writes one).
"""

from __future__ import annotations

import json
import logging
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from common import report  # noqa: E402

from stack.config import config_from_dict, load_config  # noqa: E402
from stack.control.heading_pid import HeadingPID  # noqa: E402
from stack.control.inverse_kinematics import InverseKinematics  # noqa: E402
from stack.kinematics import DiffDrive  # noqa: E402
from stack.occupancy import robot_radius_m  # noqa: E402
from stack.safety.monitor import CollisionMonitor  # noqa: E402
from twin.runs import twin_mission  # noqa: E402


def control_tick(n: int, repeats: int = 2000) -> tuple[float, float]:
    config = load_config()
    rng = np.random.default_rng(0)
    poses = np.column_stack([rng.uniform(0.1, 1.1, n), rng.uniform(0.1, 0.7, n), rng.uniform(-3, 3, n)])
    targets = poses[:, :2] + rng.uniform(-0.05, 0.05, (n, 2))
    monitor = CollisionMonitor(config.safety, list(range(1, n + 1)), robot_radius_m(config))
    pid = HeadingPID.from_config(config, n)
    ik = InverseKinematics.from_config(config, n)
    drive = DiffDrive(wheel_radius_m=0.016, wheel_base_m=0.05, max_wheel_rpm=150.0)
    seen = np.ones(n, bool)
    dt = np.full(n, 1 / 30)
    out = []
    for controller in (pid, ik):
        samples = []
        for k in range(repeats):
            started = time.perf_counter()
            v, w, _ = controller.step(poses, targets, dt)
            v, w, _ = monitor(poses, v, w, seen, k / 30, seen=seen)
            drive.saturate(*drive.wheel_rpm(v, w))
            samples.append(time.perf_counter() - started)
        out.append(statistics.median(samples) * 1e3)
    return out[0], out[1]


def loop(feedback: str, sim_s: float = 28.0) -> float:
    tree = load_config("four_robots").model_dump(mode="json")
    tree["control"]["pid"]["linear_speed_m_s"] = 0.04
    config = config_from_dict(tree)
    _, mission = twin_mission(config, feedback=feedback)
    try:
        mission.survey()
        mission.commands.plan_all()
        mission.commands.start_all()
        started = time.perf_counter()
        report_ = mission.run(sim_s)
        return report_.duration_s / (time.perf_counter() - started)
    finally:
        mission.close()


def main() -> None:
    logging.disable(logging.WARNING)
    rows = []
    for n in (4, 50):
        pid_ms, ik_ms = control_tick(n)
        rows.append((f"{n} robots, heading PID", f"{pid_ms:.3f} ms"))
        rows.append((f"{n} robots, inverse kinematics", f"{ik_ms:.3f} ms"))
    report("control tick: monitor + controllers + wheel RPM (median of 2000)", rows)
    factors = {fb: statistics.median(loop(fb) for _ in range(3)) for fb in ("camera", "truth")}
    rows = [(f"{fb} feedback", f"{rtf:.1f}x real time") for fb, rtf in factors.items()]
    rows.append(
        ("camera / truth, time per tick", f"{factors['truth'] / factors['camera']:.2f}x (aim: at most 3x)")
    )
    report("mission loop, four_robots, 28 s of the meeting in the middle (median of 3)", rows)
    runs: dict[tuple[str, str], list[dict]] = {}
    for _ in range(3):  # interleaved: the machine's drift falls on every kind alike
        for kind in (("camera", "off"), ("truth", "off"), ("camera", "save")):
            runs.setdefault(kind, []).append(whole_run(*kind))
    loop_s = {kind: statistics.median(r["wall_s"] for r in rs) for kind, rs in runs.items()}
    process_s = {kind: statistics.median(r["process_s"] for r in rs) for kind, rs in runs.items()}
    rows = [
        (
            f"{fb} feedback, recording {rerun}",
            f"loop {loop_s[fb, rerun]:.2f} s = {runs[fb, rerun][0]['duration_s'] / loop_s[fb, rerun]:.1f}x "
            f"real time; whole process {process_s[fb, rerun]:.2f} s",
        )
        for fb, rerun in runs
    ]
    rows.append(
        (
            "camera / truth, the loop",
            f"{loop_s['camera', 'off'] / loop_s['truth', 'off']:.2f}x (aim: at most 3x)",
        )
    )
    added = loop_s["camera", "save"] / loop_s["camera", "off"] - 1
    rows.append(("the recording, added to the loop", f"{100 * added:+.0f} % (aim: at most +10 %)"))
    report("arena run four_robots, fresh processes (medians of 3): the summaries' loop times", rows)


def whole_run(feedback: str, rerun: str) -> dict:
    """The summary of a fresh ``arena run four_robots`` process, and its wall time."""
    with tempfile.TemporaryDirectory() as out:
        started = time.perf_counter()
        subprocess.run(
            [sys.executable, "-m", "arena.cli", "run", "four_robots", "--feedback", feedback]
            + ["--rerun", rerun, "--no-progress", "--out", out, "--force"],
            check=True,
            capture_output=True,
        )
        summary = json.loads((Path(out) / "summary.json").read_text())
        summary["process_s"] = time.perf_counter() - started
        return summary


if __name__ == "__main__":
    main()
