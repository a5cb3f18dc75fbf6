"""Stop every robot and confirm it: each robot's stop frame is resent until the radio reports it
delivered, or the time allowed runs out.

Both radios report each frame's delivery (the XBee's transmit status, the
twin's simulated one), so a stop that was lost on the air is caught and sent
again; a robot whose stop is never confirmed is named, and its firmware
watchdog is what stops it.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

from stack.messages import Delivery
from stack.runtime.backend import Clock, Radio

log = logging.getLogger(__name__)

CONFIRM_S = 1.0
"""How long a stop may take to be confirmed before the robot is reported unconfirmed [s]."""
POLL_S = 0.01
"""How often the delivery statuses are read meanwhile [s]."""


@dataclass(frozen=True)
class StopOutcome:
    confirmed: bool
    attempts: int
    """Stop frames sent to the robot."""
    last_status: str
    """The last delivery status its stop frames got ("delivered", "lost", "no status")."""

    def as_json(self) -> dict[str, bool | int | str]:
        return {"confirmed": self.confirmed, "attempts": self.attempts, "last_status": self.last_status}


def stop_and_confirm(radio: Radio, clock: Clock, timeout_s: float = CONFIRM_S) -> dict[int, StopOutcome]:
    """Send every robot a stop and wait, resending lost ones, until each is confirmed or
    ``timeout_s`` of the clock's time has passed. Returns each robot's outcome."""
    pending = radio.stop_all()
    attempts = dict.fromkeys(pending, 1)
    status = dict.fromkeys(pending, "no status")
    confirmed: set[int] = set()
    deadline = clock.now() + timeout_s
    while pending and clock.now() < deadline and radio.lost() is None:
        clock.sleep_until(min(deadline, clock.now() + POLL_S))
        again = []
        for report in radio.poll().statuses:
            rid = report.robot_id
            if pending.get(rid) != report.seq:
                continue
            if report.status == Delivery.SUCCESS:
                confirmed.add(rid)
                status[rid] = "delivered"
                del pending[rid]
            else:
                status[rid] = "lost"
                again.append(rid)
        if again:
            pending.update(radio.stop_all(again))
            for rid in again:
                attempts[rid] += 1
    outcomes = {rid: StopOutcome(rid in confirmed, attempts[rid], status[rid]) for rid in attempts}
    missing = sorted(rid for rid, o in outcomes.items() if not o.confirmed)
    if missing:
        why = radio.lost() or f"not confirmed within {timeout_s:.1f} s"
        log.warning("robots %s: stop %s; their firmware watchdogs stop them", missing, why)
    return outcomes
