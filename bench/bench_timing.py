"""The twin's timing chain: the mission loop's real-time factor with the timing model off and
on, beside the twin's physics alone in the same run.

    python bench/bench_timing.py

The maze route, heading PID at 16 mm/s. "chain": poses 76 ms old at 23 Hz, the loop
paced by them; "reference_table": the chain and a 12.2 ms loop (2.7x the iterations
per simulated second); "+ predict": the same with poses moved forward to now.
Wall per iteration is the loop's cost of one sense-control-actuate round.
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from common import report  # noqa: E402

from stack.config import config_from_dict, load_config  # noqa: E402
from twin.physics import TwinWorld  # noqa: E402
from twin.runs import twin_mission  # noqa: E402

CHAIN = {"pose_latency_s": 0.076, "perception_rate_hz": 23.0}
MODES = {
    "off": {"pose_prediction": "none"},
    "chain (76 ms, 23 Hz)": {**CHAIN, "pose_prediction": "none"},
    "reference_table (and a 12.2 ms loop)": {**CHAIN, "control_period_s": 0.0122, "pose_prediction": "none"},
    "reference_table + predict to now": {**CHAIN, "control_period_s": 0.0122, "pose_prediction": "now"},
    "reference_table + predict to the wheels": {**CHAIN, "control_period_s": 0.0122},
}


def config_for(timing: dict, feedback_speed: float = 0.016):
    tree = load_config("maze").model_dump(mode="json")
    tree["control"]["pid"]["linear_speed_m_s"] = feedback_speed
    tree["timing"].update(timing)
    return config_from_dict(tree)


def mission_rtf(timing: dict, feedback: str, seconds: float) -> tuple[float, float]:
    """(real-time factor, wall ms per iteration), median of three."""
    rtfs, per_tick = [], []
    for _ in range(3):
        twin, mission = twin_mission(config_for(timing), feedback=feedback, planner_workers=1)
        mission.survey()
        mission.commands.plan_all()
        mission.commands.start_all()
        result = mission.run(seconds)
        mission.close()
        rtfs.append(result.real_time_factor)
        per_tick.append(result.wall_s / result.iterations * 1e3)
    return statistics.median(rtfs), statistics.median(per_tick)


def physics_rtf(seconds: float) -> float:
    world = TwinWorld(config_for({}))
    world.command_wheels(1, 20.0, -20.0)  # turning on the spot: no contact to resolve
    steps = round(seconds / world.step_s)
    started = time.perf_counter()
    world.step(steps)
    return seconds / (time.perf_counter() - started)


def main() -> None:
    physics = physics_rtf(60.0)
    for feedback, seconds in (("truth", 60.0), ("camera", 20.0)):
        rows = [("baseline: the twin's physics alone (one robot)", f"{physics:6.0f}x real time")]
        off = None
        for name, timing in MODES.items():
            rtf, ms = mission_rtf(timing, feedback, seconds)
            off = off or rtf
            share = f"{rtf / off:.2f} of off, {rtf / physics:.3f} of the physics"
            rows.append((name, f"{rtf:6.1f}x real time ({share}), {ms:.3f} ms/iteration"))
        report(f"mission loop on the maze, {feedback} feedback, {seconds:.0f} s simulated", rows)


if __name__ == "__main__":
    main()
