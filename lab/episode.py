"""One seeded episode of a program on the twin: the scenario (with its seed's faults) surveyed,
every robot aimed at its goal and driven by the program through the safety filter, until
every robot with a goal is at it, the duration passes, or the program's job ends. What
happened is judged on the twin's ground truth: its contacts, a robot off the table."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from lab.confinement import Limits
from lab.pilot import ProgramPilot
from lab.process import ProgramFailed, ProgramProcess

if TYPE_CHECKING:
    from stack.config.schema import ArenaConfig
    from stack.runtime.mission import Mission

SURVEY_FRAMES = 150
"""Frames the survey may take: occlusions may hide a robot for part of it."""


@dataclass
class Episode:
    seed: int
    ended_by: str = ""
    sim_s: float = 0.0
    robots: int = 0
    reached: int = 0
    contacts: list[dict[str, Any]] = field(default_factory=list)
    off_table: list[dict[str, Any]] = field(default_factory=list)
    """Robots whose centre left the table: the first time for each."""
    failure: dict[str, Any] | None = None
    """How the program's job ended early: kind, message, traceback, t_s."""
    clipped_steps: int = 0
    worst_clip_ratio: float = 1.0
    together_clipped_steps: int = 0
    """Clipped robot-steps whose speed and turn were each within their most alone."""
    safety: dict[str, float] = field(default_factory=dict)
    steps: int = 0
    step_ms_mean: float = 0.0
    step_ms_max: float = 0.0
    unconfined: list[str] = field(default_factory=list)
    moving_at_end: list[int] = field(default_factory=list)
    """Robots whose wheels the twin still drove after the loop had ended (none, or a stop
    went missing)."""
    output: str = ""
    """Where the program's printed output is."""


def run_episode(
    program: Path,
    config: ArenaConfig,
    seed: int,
    folder: Path,
    *,
    duration_s: float,
    feedback: str = "camera",
    safety: str | None = "barriers",
    limits: Limits | None = None,
) -> Episode:
    """The program over one episode; its output and scratch folder go into ``folder``."""
    from run.opening import open_run
    from run.spec import RunSpec
    from stack.runtime.events import Ticked
    from twin.runs import twin_of

    folder.mkdir(parents=True, exist_ok=True)
    episode = Episode(seed, output=str(folder / "output.txt"))
    process = ProgramProcess(program, folder / "scratch", folder / "output.txt", limits)
    pilot = ProgramPilot.for_config(process, config)
    spec = RunSpec(
        config=config, feedback=feedback, seed=seed, controller=pilot, safety=safety, planner_workers=1
    )
    with open_run(spec) as run:
        twin, mission = twin_of(run.backend), run.mission
        width, height = config.table.width_m, config.table.height_m
        gone = np.zeros(len(twin.world.ids), bool)

        def watch(event: Ticked) -> None:
            xy = twin.world.poses()[:, :2]
            off = (xy[:, 0] < 0.0) | (xy[:, 0] > width) | (xy[:, 1] < 0.0) | (xy[:, 1] > height)
            for k in np.flatnonzero(off & ~gone):  # the first time each robot leaves
                gone[k] = True
                t = mission.clock.since_start(event.t_s)
                episode.off_table.append(
                    {"robot_id": int(twin.world.ids[k]), "t_s": t, "at_m": xy[k].tolist()}
                )

        mission.bus.subscribe(watch, Ticked)
        goals = [rid for rid, goal in pilot.goals.items() if goal is not None]
        episode.robots = len(goals)

        def start(mission: Mission) -> list[int]:
            started = pilot.start(mission)
            episode.unconfined = process.unconfined
            return started

        try:
            result = run.drive(
                duration_s,
                start=start,
                survey_frames=SURVEY_FRAMES,
                ends=(ProgramFailed,),
                interrupts="raise",
            )
        finally:
            process.close()
        episode.ended_by = result.ended_by
        failed = result.ending
        if isinstance(failed, ProgramFailed):
            episode.failure = {
                "kind": failed.kind,
                "message": str(failed),
                "traceback": failed.traceback,
                "t_s": result.sim_s,
            }
            episode.ended_by = f"the program: {failed}"
        episode.sim_s = result.sim_s
        episode.reached = len(set(result.reached) & set(goals))
        episode.moving_at_end = [
            int(rid)
            for rid, rpm in zip(twin.world.ids, twin.world.wheel_target_rpm, strict=True)
            if rpm.any()
        ]
        episode.contacts = [c.as_dict() for c in twin.world.contacts.contacts]
    episode.clipped_steps = pilot.check.clipping.robot_steps
    episode.worst_clip_ratio = pilot.check.clipping.worst_ratio
    episode.together_clipped_steps = pilot.check.clipping.together_steps
    episode.safety = result.snapshot.safety_counts
    episode.steps = process.steps
    episode.step_ms_mean = 1000 * process.step_s_total / max(process.steps, 1)
    episode.step_ms_max = 1000 * process.step_s_max
    return episode
