"""A soak cell: one episode of the scenario on the twin with its seed's faults injected
(:mod:`arena.soak.episode`); the row says what went wrong and how the stack came through."""

from __future__ import annotations

from typing import Any

from arena.sweep.cells.base import CellInput, CellKind, Figure

FIGURES = (
    Figure("ended_by", str, 'how the episode ended: "finished", "camera lost", a failed survey ...'),
    Figure("robots", int, "robots given a goal"),
    Figure("robots_reached", int, "robots that reached their goals"),
    Figure("reached", bool, "every robot given a goal reached it"),
    Figure("contacts", int, "contacts the twin's physics recorded (ground truth)"),
    Figure("sim_duration_s", float, "simulated time from the start of the drive to its end [s]"),
    Figure("frames_dropped", int, "frames lost to the drawn drop probability"),
    Figure("frames_stalled", int, "frames lost to camera stalls"),
    Figure("stalls", int, "camera stalls"),
    Figure("longest_stall_s", float, "the longest stall [s]"),
    Figure("occlusions", int, "marker occlusions, over all robots"),
    Figure("latency_spikes", int, "radio latency spikes"),
    Figure("radio_loss_prob", float, "the drawn probability of losing a radio frame"),
    Figure("radio_frames_sent", int, "radio frames sent"),
    Figure("radio_frames_lost", int, "radio frames lost"),
    Figure("wheel_slip", float, "the drawn wheel slip"),
    Figure("battery_sag_max", float, "the worst robot's battery sag (fraction of its voltage)"),
    Figure("battery_low_pct", float, "the lowest battery charge the stack read over the radio [%]"),
    Figure("watchdog_stops", int, "robots the firmware watchdog stopped (no command in time)"),
    Figure("stop_checks", int, "robots left blind long enough that they had to stop"),
    Figure("stops_stack", int, "... that stopped within the stack's budget"),
    Figure("stops_watchdog", int, "... later, within the watchdog's (stop frames lost)"),
    Figure("stops_late", int, "... that did not stop within the watchdog's budget (failures)"),
    Figure(
        "stops_undecided", int, "... moving at the stack's deadline, the window over before the watchdog's"
    ),
    Figure("worst_stop_s", float, "the longest time from going blind to coming to rest [s]"),
    Figure("stop_budget_s", float, "the stack's budget for that [s]"),
    Figure("stopped_at_end", bool, "every robot at rest once the loop had ended"),
    Figure(
        "robots_moved",
        int,
        "robots the twin saw move at all (ground truth): none, and the episode proved nothing",
    ),
)


def prepare() -> None:
    from arena.sweep.cells.mission import prepare as prepare_mission

    prepare_mission()


def run(cell: CellInput) -> dict[str, Any]:
    from arena.soak.episode import run_episode

    return run_episode(cell.config, cell.seed, cell.duration_s, cell.feedback)


SOAK = CellKind("soak", FIGURES, run, prepare)
