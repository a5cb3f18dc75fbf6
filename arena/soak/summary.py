"""The soak's one JSON summary, from its episodes' rows: what went wrong, how often, and how
the stack handled each kind of fault."""

from __future__ import annotations

from collections import Counter
from typing import Any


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
        "wall_s": wall_s,
    }


def soak_passed(summary: dict[str, Any]) -> bool:
    """Zero crashes, zero contacts, every blinded robot stopped in time, every robot at rest
    at the end of every episode."""
    return (
        summary["crashes"] == 0
        and summary["contacts"] == 0
        and summary["stops"]["late"] == 0
        and summary["stopped_at_end"] == summary["episodes"]
    )
