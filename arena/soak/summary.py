"""The soak's one JSON summary, from its episodes' rows: what went wrong, how often, how the
stack handled each kind of fault, and its verdict (:func:`soak_verdict`).

The verdict keeps apart what a soak can prove. Safety: no crash, no contact, every blinded
robot stopped within its budget, every robot at rest after every episode. Completion: every
robot home, or every episode that fell short ended as its faults allow (its camera lost to a
stall, its survey foiled by what the camera missed). Neither is proved by an episode in which
no robot moved: robots at rest pass every stop check and touch nothing. A soak whose
episodes all stood still "proved nothing", and does not pass.
"""

from __future__ import annotations

from collections import Counter
from typing import Any

PASSED, FAILED, PROVED_NOTHING = "passed", "failed", "proved nothing"
COMPLETE, INCOMPLETE = "complete", "incomplete"
NOTHING_MOVED = "no robot moved: robots at rest pass every stop check and touch nothing"


def _total(rows: list[dict[str, Any]], name: str) -> int:
    return int(sum(row[name] or 0 for row in rows))


def _worst(rows: list[dict[str, Any]], name: str) -> float | None:
    values = [row[name] for row in rows if row[name] is not None]
    return max(values) if values else None


def _with(rows: list[dict[str, Any]], name: str) -> list[dict[str, Any]]:
    """The episodes in which a fault of this figure happened."""
    return [row for row in rows if row[name]]


def _reached(rows: list[dict[str, Any]]) -> dict[str, int]:
    return {"robots": _total(rows, "robots"), "reached": _total(rows, "robots_reached")}


def moved(row: dict[str, Any]) -> bool:
    """Whether a robot moved in the episode: the twin saw one move (``robots_moved``). A row of
    a soak from before that figure was kept proves it by one robot at its goal, one still
    moving when it was blinded (it took time to come to rest) or after the episode's end, or a
    contact; without such evidence it counts as one in which nothing moved."""
    if row.get("robots_moved") is not None:
        return bool(row["robots_moved"])
    moving_when_blinded = (row["worst_stop_s"] or 0) > 0 or any(
        row[f"stops_{o}"] for o in ("watchdog", "late", "undecided")
    )
    return (
        bool(row["robots_reached"])
        or moving_when_blinded
        or not row["stopped_at_end"]
        or bool(row["contacts"])
    )


def _ended_as_faults_allow(row: dict[str, Any]) -> bool:
    """An episode cut short that its faults explain: its camera lost with a stall in it, or its
    survey failed while the camera missed frames or markers."""
    ended_by = row["ended_by"]
    if ended_by == "camera lost":
        return bool(row["stalls"])
    if ended_by.startswith("survey failed"):
        return bool(row["stalls"] or row["occlusions"] or row["frames_dropped"])
    return False


def _named(row: dict[str, Any], k: int) -> str:
    return f"seed {row['seed']}" if row.get("seed") is not None else f"episode {k}"


def soak_verdict(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Safety, "passed" or "failed" (with what failed); completion, "complete" or "incomplete"
    (with the episodes short of home that their faults do not explain); either "proved
    nothing" when no robot moved in any episode that ran and nothing failed. The episodes in
    which no robot moved are named: they prove nothing, whatever the others do."""
    done = [(k, row) for k, row in enumerate(rows) if row.get("error") is None]
    crashed = [_named(row, k) for k, row in enumerate(rows) if row.get("error") is not None]
    ran = [row for _, row in done]
    judged = [(k, row) for k, row in done if moved(row)]
    idle = [_named(row, k) for k, row in done if not moved(row)]
    failures = []
    if crashed:
        failures.append(f"crashed: {', '.join(crashed[:5])}")
    contacts = [(_named(row, k), row["contacts"]) for k, row in done if row["contacts"]]
    if contacts:
        failures.append(f"contacts: {sum(n for _, n in contacts)} in {', '.join(n for n, _ in contacts[:5])}")
    late = [(_named(row, k), row["stops_late"]) for k, row in done if row["stops_late"]]
    if late:
        failures.append(f"late stops: {sum(n for _, n in late)} in {', '.join(n for n, _ in late[:5])}")
    moving = [_named(row, k) for k, row in done if not row["stopped_at_end"]]
    if moving:
        failures.append(f"robots moving after the end: {', '.join(moving[:5])}")
    safety = FAILED if failures else PASSED if judged else PROVED_NOTHING

    short = [(k, row) for k, row in done if row["robots_reached"] < row["robots"]]
    allowed = [(k, row) for k, row in short if _ended_as_faults_allow(row)]
    shortfalls = [
        f"{_named(row, k)}: {row['robots_reached']} of {row['robots']} home, ended by {row['ended_by']}"
        for k, row in short
        if not _ended_as_faults_allow(row)
    ]
    completion = INCOMPLETE if shortfalls else COMPLETE if judged else PROVED_NOTHING
    return {
        "safety": safety,
        "safety_failures": failures,
        "completion": completion,
        "completion_shortfalls": shortfalls[:10],
        "episodes_short_of_home": len(short),
        "episodes_cut_short_by_faults": len(allowed),
        "robots_home": [_total(ran, "robots_reached"), _total(ran, "robots")],
        "episodes_judged": len(judged),
        "episodes_proving_nothing": len(idle),
        "proving_nothing": idle[:10],
        "why_nothing": NOTHING_MOVED if idle else "",
    }


def soak_summary(
    rows: list[dict[str, Any]], *, faults: str, scenario: str, wall_s: float, profile: str | None = None
) -> dict[str, Any]:
    """``rows``: one per episode, the soak cell's figures plus the sweep's ``error`` column."""
    crashed = [row for row in rows if row.get("error") is not None]
    done = [row for row in rows if row.get("error") is None]
    stops = {o: _total(done, f"stops_{o}") for o in ("stack", "watchdog", "late", "undecided")}
    stalls, occluded = _with(done, "stalls"), _with(done, "occlusions")
    camera_lost = [row for row in done if row["ended_by"] == "camera lost"]
    spikes, lossy = _with(done, "latency_spikes"), _with(done, "radio_frames_lost")
    slipping, sagging = _with(done, "wheel_slip"), _with(done, "battery_sag_max")
    return {
        "scenario": scenario,
        "profile": profile,
        "faults": faults,
        "episodes": len(rows),
        "crashes": len(crashed),
        "crash_errors": sorted({row["error"] for row in crashed})[:5],
        "contacts": _total(done, "contacts"),
        "episodes_with_contacts": len(_with(done, "contacts")),
        "robots": _total(done, "robots"),
        "robots_reached": _total(done, "robots_reached"),
        "episodes_all_reached": sum(bool(row["reached"]) for row in done),
        "episodes_ended_by": dict(Counter(row["ended_by"] for row in done).most_common()),
        "stopped_at_end": sum(bool(row["stopped_at_end"]) for row in done),
        "stops": {
            "checks": sum(stops.values()),
            **stops,
            "worst_s": _worst(done, "worst_stop_s"),
            "stack_budget_s": _worst(done, "stop_budget_s"),
        },
        "faults_seen": {
            "frame_drop": {
                "count": _total(done, "frames_dropped"),
                "episodes": len(_with(done, "frames_dropped")),
                "handled": "the tracker keeps the last pose; a robot unseen for the pose timeout is stopped",
            },
            "stall": {
                "count": _total(done, "stalls"),
                "frames": _total(done, "frames_stalled"),
                "episodes": len(stalls),
                "longest_s": _worst(done, "longest_stall_s"),
                "ended_as_camera_lost": len(camera_lost),
                "handled": "every robot stopped on stale poses; no frame for the camera timeout ends "
                "the episode as camera lost",
            },
            "occlusion": {
                "count": _total(done, "occlusions"),
                "episodes": len(occluded),
                **_reached(occluded),
                "handled": "the hidden robot stopped on its stale pose, the others drove on",
            },
            "radio_loss": {
                "frames_lost": _total(done, "radio_frames_lost"),
                "frames_sent": _total(done, "radio_frames_sent"),
                "episodes": len(lossy),
                "worst_prob": _worst(done, "radio_loss_prob"),
                "watchdog_stops": _total(done, "watchdog_stops"),
                **_reached(lossy),
                "handled": "every tick resends each robot's command; a robot that hears nothing for "
                "its watchdog stops itself",
            },
            "latency_spike": {
                "count": _total(done, "latency_spikes"),
                "episodes": len(spikes),
                **_reached(spikes),
                "handled": "late frames arrive in order; the loop closes on the camera's poses",
            },
            "wheel_slip": {
                "episodes": len(slipping),
                "worst": _worst(done, "wheel_slip"),
                **_reached(slipping),
                "handled": "the controllers close the loop on the measured poses",
            },
            "battery_sag": {
                "episodes": len(sagging),
                "worst": _worst(done, "battery_sag_max"),
                "lowest_read_pct": min(
                    (row["battery_low_pct"] for row in done if row["battery_low_pct"] is not None),
                    default=None,
                ),
                **_reached(sagging),
                "handled": "slower wheels are closed-loop like slip; the stack reads the batteries",
            },
        },
        "verdict": soak_verdict(rows),
        "wall_s": wall_s,
    }


def soak_passed(summary: dict[str, Any]) -> bool:
    """The soak proved the stack safe: zero crashes, zero contacts, every blinded robot stopped
    in time, every robot at rest at the end of every episode, and robots moved in at least one
    episode (a soak that proved nothing does not pass). Completion is reported beside it, in
    ``summary["verdict"]``."""
    return summary["verdict"]["safety"] == PASSED
