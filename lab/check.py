"""``arena lab check``: a program over seeded episodes on the twin, and the verdict.

It fails on a contact, a robot off the table, an exception (the program's traceback), a
step over its time budget, a command that is malformed, not finite or for a robot not on
the table, and on a process that crashed or ran out of memory, CPU time or output room.
It warns on commands past the wheels' limits (clipped) and on what could not be confined
here, and reports how often and how much the safety filter changed the program's commands.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from lab.confinement import Limits
from lab.episode import Episode, run_episode

if TYPE_CHECKING:
    from stack.config.schema import ArenaConfig

VIOLATIONS = frozenset({"timeout", "malformed", "non_finite", "unknown_robot"})
"""Ways a job ends that break the contract; the rest (an exception, a crash, a limit) are
errors."""


@dataclass
class CheckReport:
    program: str
    scenario: str
    faults: str
    feedback: str
    safety: str
    limits: Limits
    runs: list[Episode] = field(default_factory=list)
    check_s: float = 0.0

    @property
    def contacts(self) -> int:
        return sum(len(e.contacts) for e in self.runs)

    def violations(self) -> list[dict[str, Any]]:
        found = []
        for k, e in enumerate(self.runs):
            where = {"episode": k, "seed": e.seed}
            for c in e.contacts:
                found.append({**where, "kind": "contact", "t_s": c.get("start_s"), "message": _contact(c)})
            for o in e.off_table:
                message = (
                    f"robot {o['robot_id']} left the table at ({o['at_m'][0]:.3f}, {o['at_m'][1]:.3f}) m"
                )
                found.append({**where, "kind": "off_table", "t_s": o["t_s"], "message": message})
            for rid in e.moving_at_end:
                message = f"robot {rid} was still driven after the episode ended: its stop went missing"
                found.append({**where, "kind": "not_stopped", "t_s": e.sim_s, "message": message})
            if e.failure is not None and e.failure["kind"] in VIOLATIONS:
                found.append(
                    {
                        **where,
                        "kind": e.failure["kind"],
                        "t_s": e.failure["t_s"],
                        "message": e.failure["message"],
                    }
                )
        return found

    def errors(self) -> list[dict[str, Any]]:
        return [
            {"episode": k, "seed": e.seed, **e.failure}
            for k, e in enumerate(self.runs)
            if e.failure is not None and e.failure["kind"] not in VIOLATIONS
        ]

    def warnings(self) -> list[str]:
        found = []
        clipped = sum(e.clipped_steps for e in self.runs)
        if clipped:
            worst = max(e.worst_clip_ratio for e in self.runs)
            together = sum(e.together_clipped_steps for e in self.runs)
            both = (
                f"; on {together} of them speed and turn were each within info.max_speed_m_s and "
                "info.max_turn_rad_s but not together: each is the most alone (a robot at its top "
                "speed cannot turn), and |v| / max_speed_m_s + |w| / max_turn_rad_s is at most 1"
                if together
                else ""
            )
            found.append(
                f"commands past the wheels' limits on {clipped} robot-steps (up to {worst:.2f}x the "
                f"fastest a wheel turns): scaled to the limit{both}"
            )
        home, robots = sum(e.reached for e in self.runs), sum(e.robots for e in self.runs)
        if self.runs and home < robots:
            found.append(
                f"{home} of {robots} robots reached their goals: a pass says the program kept the "
                "contract and the robots safe, not that it brought them home"
            )
        unconfined = sorted({part for e in self.runs for part in e.unconfined})
        found += [f"not confined on this machine: {part}" for part in unconfined]
        return found

    @property
    def passed(self) -> bool:
        return not self.violations() and not self.errors()

    def safety_summary(self) -> dict[str, float]:
        """How much the filter changed the program's commands, over every episode's robot-steps
        asked to move (episodes weighted by their steps)."""
        weights = [max(e.steps, 1) for e in self.runs]
        total = max(sum(weights), 1)
        keys = ("changed_share", "mean_change_v_m_s", "mean_change_w_rad_s")
        return {
            key: sum(w * e.safety.get(key, 0.0) for w, e in zip(weights, self.runs, strict=True)) / total
            for key in keys
        }

    def as_json(self) -> dict[str, Any]:
        steps = sum(e.steps for e in self.runs)
        return {
            "passed": self.passed,
            "program": self.program,
            "scenario": self.scenario,
            "faults": self.faults,
            "feedback": self.feedback,
            "safety_filter": self.safety,
            "episodes": len(self.runs),
            "robots_home": sum(e.reached for e in self.runs),
            "robots": sum(e.robots for e in self.runs),
            "contacts": self.contacts,
            "violations": self.violations(),
            "warnings": self.warnings(),
            "errors": self.errors(),
            "safety": self.safety_summary(),
            "steps": steps,
            "step_ms": {
                "mean": sum(e.step_ms_mean * e.steps for e in self.runs) / max(steps, 1),
                "max": max((e.step_ms_max for e in self.runs), default=0.0),
                "budget": self.limits.step_s * 1000,
            },
            "check_s": self.check_s,
            "limits": asdict(self.limits),
            "runs": [asdict(e) for e in self.runs],
        }


def _contact(contact: dict[str, Any]) -> str:
    t = contact.get("start_s", 0.0)
    return f"robot {contact.get('robot_id')} touched {contact.get('other')} at {t:.2f} s"


def check_program(
    program: Path,
    scenario: str,
    *,
    episodes: int,
    faults: str,
    seed: int,
    out: Path,
    duration_s: float = 60.0,
    feedback: str = "camera",
    safety: str = "barriers",
    limits: Limits | None = None,
    profile: str | None = None,
    config: ArenaConfig | None = None,
) -> CheckReport:
    """``episodes`` seeded episodes (seeds ``seed``, ``seed + 1``...); each one's output and
    scratch folder under ``out/episode-<k>``. ``config``, when given, is the scenario's
    config made already (a lab job's: ``scenario`` then only names it, and ``profile`` and
    ``faults`` are in it)."""
    if config is None:
        from stack.config import load_config

        config = load_config(scenario, profile=profile, faults=faults)
    limits = limits or Limits()
    # the program's name alone: its folder is this machine's business (a server's state)
    report = CheckReport(program.name, scenario, faults, feedback, safety, limits)
    started = time.perf_counter()
    for k in range(episodes):
        report.runs.append(
            run_episode(
                program,
                config,
                seed + k,
                out / f"episode-{k}",
                duration_s=duration_s,
                feedback=feedback,
                safety=safety,
                limits=limits,
            )
        )
    report.check_s = time.perf_counter() - started
    return report
