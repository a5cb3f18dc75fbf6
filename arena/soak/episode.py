"""One soak episode: the scenario on the twin with this seed's faults, surveyed, planned and
driven; then what the faults were and how the stack came through them.

The twin's true speeds are sampled at every control tick (and, after the loop
ends, for as long as a stop may take to land), so every check is against
ground truth, not against what the stack believed.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from arena.soak.stops import OUTCOMES, SpeedTrace, check_stops, stop_budget
from stack.runtime.events import Ticked

if TYPE_CHECKING:
    from run.script import RunResult
    from stack.runtime.mission import Mission

SURVEY_FRAMES = 150
"""Frames the survey may take: occlusions may hide a robot for part of it."""


def run_episode(config: Any, seed: int, duration_s: float, feedback: str = "camera") -> dict[str, Any]:
    """The figures of :data:`arena.sweep.cells.soak.FIGURES` for one episode."""
    from run.opening import open_run
    from run.spec import RunSpec
    from stack.runtime.errors import SurveyFailed
    from twin.runs import twin_of

    spec = RunSpec(config=config, feedback=feedback, seed=seed, planner_workers=1)
    with open_run(spec) as run:
        twin, mission = twin_of(run.backend), run.mission
        ids = [int(i) for i in twin.world.ids]
        trace = SpeedTrace(ids)
        mission.bus.subscribe(lambda event: trace.sample(event.t_s, twin.world.velocities()), Ticked)

        def start(mission: Mission) -> list[int]:
            mission.commands.plan_all()
            for rid in ids:
                mission.commands.battery(rid)
            return mission.commands.start_all()

        result: RunResult | None = None
        try:
            result = run.drive(duration_s, start=start, survey_frames=SURVEY_FRAMES, interrupts="raise")
        except SurveyFailed as exc:
            ended_by = str(exc)
        else:
            result.raise_fault()
            ended_by = result.ended_by
        started = mission.clock.started_s if result is not None else twin.world.time_s
        readings = [robot.battery for robot in mission.view().robots if robot.battery is not None]
        ended = twin.world.time_s
        faults = twin.faults
        windows = faults.windows(ended) if faults is not None else {}
        spike_max = max((w.extra_s for w in windows.get("latency_spike", [])), default=0.0)
        budget = stop_budget(twin.config, len(ids), spike_max)
        _settle(twin, trace, budget.by_watchdog_s)  # before the backend's own stop, as it closes
    t, still = trace.stopped()
    checks = check_stops(trace, windows, budget, started, ended)
    outcomes = {o: sum(c.outcome == o for c in checks) for o in OUTCOMES}
    rests = [c.stopped_after_s for c in checks if c.stopped_after_s is not None]
    goals = [r.id for r in config.scenario.robots if r.goal_xy_m is not None]
    reached = [] if result is None else list(result.reached)
    cell = config.robot.battery
    batteries = [r.percent(cell.empty_v, cell.full_v) for r in readings]
    return {
        "ended_by": ended_by,
        "robots": len(goals),
        "robots_reached": len(reached),
        "reached": len(reached) == len(goals),
        "contacts": len(twin.world.contacts.contacts),
        "sim_duration_s": ended - started,
        "frames_dropped": 0 if faults is None else faults.frames_dropped,
        "frames_stalled": 0 if faults is None else faults.frames_stalled,
        "stalls": len(windows.get("stall", [])),
        "longest_stall_s": max((w.end_s - w.start_s for w in windows.get("stall", [])), default=0.0),
        "occlusions": len(windows.get("occlusion", [])),
        "latency_spikes": len(windows.get("latency_spike", [])),
        "radio_loss_prob": twin.config.radio.loss_prob,
        "radio_frames_sent": twin.radio.sent,
        "radio_frames_lost": twin.radio.frames_lost,
        "wheel_slip": twin.config.robot.wheel_slip,
        "battery_sag_max": max(faults.battery_sag.values(), default=0.0) if faults is not None else 0.0,
        "battery_low_pct": min(batteries, default=None),
        "watchdog_stops": twin.world.watchdog_stops,
        "stop_checks": len(checks),
        **{f"stops_{o}": n for o, n in outcomes.items()},
        "worst_stop_s": max(rests, default=None),
        "stop_budget_s": budget.by_stack_s,
        "stopped_at_end": bool(still.size and still[-1].all()),
        "robots_moved": int((~still).any(axis=0).sum()) if still.size else 0,
    }


def _settle(twin: Any, trace: SpeedTrace, for_s: float) -> None:
    """Let the twin run on after the loop for as long as a stop may take, sampling speeds."""
    step = 1.0 / twin.config.camera.fps
    end = twin.world.time_s + for_s
    while twin.world.time_s < end:
        twin.advance_to(twin.world.time_s + step)
        trace.sample(twin.world.time_s, twin.world.velocities())
