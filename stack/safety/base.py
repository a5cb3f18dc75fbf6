"""The contract of a safety filter in the registry, and what every filter shares.

A safety filter maps the commands the controllers want to commands that are
safe: ``(poses, v, w, active, t) -> (v, w, holds)``, in the manner of a
barrier certificate (the caller never needs to know which filter ran). It
alone owns holds (:class:`stack.safety.holds.HoldBook`): why a robot may not
move, and who caused it. Every filter also applies the watchdogs: a robot
whose pose is stale never moves, and an active robot whose pose is stale or
whose radio frames keep failing is held for it.

Subclasses implement :meth:`rules` (the holds between robots) and may take
part in replanning (:meth:`due_for_replan`, :meth:`replanned`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from stack.safety.holds import RADIO, STALE_POSE, WATCHDOGS, Hold, HoldBook, HoldReason

if TYPE_CHECKING:
    from stack.config.schema import ArenaConfig, PluginSettings
    from stack.occupancy import OccupancyMap


class SafetyFilter(ABC):
    name = ""
    """The registry name."""
    keeps_robots_apart = True
    """Whether the filter's rules keep robots from driving into each other (the plug-in
    contract runs a head-on meeting and a crossing through every filter that says so)."""
    displaces = False
    """Whether its commands may take a robot off its route (a barrier bends them, a crowd
    circles): the mission then re-routes a robot whose way to its target the map blocks."""
    route_clearance_m = 0.0
    """Clearance from the obstacles that routes keep on top of the map's guard band, so that
    the filter lets a robot drive along its route [m]."""
    on_predicted_poses = False
    """Whether it bends the commands on poses moved forward from their exposure to now by the
    commands sent since (:class:`~stack.runtime.prediction.PosePredictor`), whatever
    ``timing.predict_poses`` says for the controllers. A filter that pushes robots aside
    needs it: while the camera stalls, the pose it sees stands still, and it would push a
    robot on and on (into the table's edge) for the half second before the pose is stale."""
    settings_model: ClassVar[type[PluginSettings] | None] = None
    """The model of its ``[safety.<name>]`` table, where it has settings of its own."""
    hold_reasons: ClassVar[tuple[HoldReason, ...]] = ()
    """The reasons its rules hold robots for, declared beside them (the watchdogs' are
    every filter's: :data:`~stack.safety.holds.WATCHDOGS`); the console's page colours a held
    robot by what they declare."""
    min_gap_m = 0.0
    """The gap its rules keep between a moving robot and a robot in its lane ahead, 0 where
    they keep none; a pass the replanner routes round a holder starts this far out [m]."""
    drawn_circles: tuple[float, float, float] | None = None
    """(radius, front offset, rear offset) [m] of the circles a page draws round each robot,
    where the filter's rules are circles."""

    def __init__(self, robot_ids: list[int]) -> None:
        self.ids = np.array(robot_ids, dtype=int)
        self.index = {rid: k for k, rid in enumerate(robot_ids)}
        self.holds = HoldBook(list(robot_ids), (*type(self).hold_reasons, *WATCHDOGS))
        n = len(robot_ids)
        self.stop = np.zeros(n, bool)
        """This tick: the robot must not move at all."""
        self.must_stand = np.zeros(n, bool)
        """This tick: the robot is stopped for its own state (:data:`OWN_STATE`), or its pose is
        stale; it may not move even to make way."""
        self.no_forward = np.zeros(n, bool)
        """This tick: the robot may turn but not drive forward."""
        self.yielding = np.zeros(n, bool)
        """This tick: the robot stands by choice (home, or held by the rules) and a filter that
        can may move it aside to keep another clear (for :meth:`bend`)."""
        self.home = np.zeros(n, bool)
        """This tick: the robot stands at its goal (the ``yielding`` the caller passed)."""
        self.last_v = np.zeros(n)
        """The forward speeds this filter let through last tick [m/s]."""
        self.seen = np.ones(n, bool)
        """This tick: the robot's pose is fresh (for :meth:`bend`)."""
        self._changed = np.zeros(2)
        """Summed |v - v_wished| [m/s] and |w - w_wished| [rad/s] over robot-steps asked to move."""
        self._asked_steps = 0
        self._changed_steps = 0

    @classmethod
    @abstractmethod
    def from_config(cls, config: ArenaConfig, robot_ids: list[int]) -> SafetyFilter:
        """The filter for these robots, with its parameters from the config."""

    # ---------------------------------------------------------------- filter
    def __call__(
        self,
        poses: np.ndarray,
        v: np.ndarray,
        w: np.ndarray,
        active: np.ndarray,
        t_s: float,
        *,
        seen: np.ndarray | None = None,
        reachable: np.ndarray | None = None,
        yielding: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray, dict[int, Hold]]:
        """Safe (v, w) for the wanted (v [m/s], w [rad/s]) of (N, 3) poses, and the open holds.

        ``active``: the robot follows a route (only those are held); ``seen``: its
        pose is fresh (default all); ``reachable``: False where its radio frames
        keep failing (default all); ``yielding``: the robot stands at its goal and may be
        moved aside to let another through (default none; an operator's stop never is)."""
        n = len(self.ids)
        wished_v, wished_w = v, w
        seen = np.ones(n, bool) if seen is None else seen
        reasons = self.rules(poses, seen, active, t_s)
        all_seen = bool(seen.all())
        if not all_seen:
            for stale in np.flatnonzero(active & ~seen):
                reasons[int(stale)] = (STALE_POSE, set())
        if reachable is not None and not reachable.all():
            for cut_off in np.flatnonzero(active & ~reachable):
                reasons[int(cut_off)] = (RADIO, set())
        ids = self.ids
        self.holds.record({int(ids[k]): why for k, why in reasons.items()}, t_s)
        self.stop.fill(False)
        self.must_stand.fill(False)
        self.no_forward.fill(False)
        if reasons or not all_seen:
            for k, (reason, _) in reasons.items():
                if not reason.stops:
                    self.no_forward[k] = True
                else:
                    self.stop[k] = True
                    self.must_stand[k] = reason.own_state
            self.must_stand |= ~seen
            halt = self.stop | ~seen
            v = np.where(halt, 0.0, np.where(self.no_forward, np.minimum(v, 0.0), v))
            w = np.where(halt, 0.0, w)
        self.seen = seen
        if yielding is None:
            self.yielding.fill(False)
            self.home.fill(False)
        else:
            self.home = yielding
            self.yielding = yielding & ~self.must_stand
            if reachable is not None:
                self.yielding &= reachable
        v, w = self.bend(poses, v, w, t_s)
        asked = np.abs(wished_v) + np.abs(wished_w) > 0
        if asked.any():
            dv, dw = np.abs(v - wished_v)[asked], np.abs(w - wished_w)[asked]
            self._changed[0] += float(dv.sum())
            self._changed[1] += float(dw.sum())
            self._asked_steps += int(asked.sum())
            self._changed_steps += int(((dv > 1e-9) | (dw > 1e-9)).sum())
        self.last_v = v
        return v, w, self.holds.open

    def bend(
        self, poses: np.ndarray, v: np.ndarray, w: np.ndarray, t_s: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """The commands after the holds and stops, changed as the filter's own conditions
        need (a barrier certificate); as they are by default. ``last_v`` is still last tick's."""
        return v, w

    @abstractmethod
    def rules(
        self, poses: np.ndarray, seen: np.ndarray, active: np.ndarray, t_s: float
    ) -> dict[int, tuple[HoldReason, set[int]]]:
        """This tick's holds between robots: robot index -> (reason, ids of those causing it)."""

    def counts(self) -> dict[str, float]:
        """What the filter counts of its own work, for the run's summary: by default how much
        it changed the commands of robots asked to move, on average per robot-step, and on
        what share of those robot-steps it changed them at all."""
        steps = max(self._asked_steps, 1)
        return {
            "mean_change_v_m_s": float(self._changed[0] / steps),
            "mean_change_w_rad_s": float(self._changed[1] / steps),
            "changed_share": self._changed_steps / steps,
        }

    def use_map(self, occupancy: OccupancyMap) -> None:  # noqa: B027 (most filters need no map)
        """The table's map (the survey's), for a filter that keeps robots off the obstacles
        itself; the others leave that to the planned routes."""

    # -------------------------------------------------------------- commands
    def impose(self, robot_id: int, reason: HoldReason, t_s: float) -> None:
        """Hold a robot for a cause outside the rules (the camera watchdog)."""
        self.holds.impose(robot_id, reason, t_s)

    def override(self, robot_id: int, t_s: float, how: str = "override") -> None:
        """The operator releases a held robot (``how``: what the hold's end is put down to)."""
        self.holds.close(robot_id, t_s, how)

    def release(self, robot_id: int, t_s: float) -> None:
        """The robot has arrived (or was taken off its route): its hold ends as cleared."""
        self.holds.close(robot_id, t_s, "cleared")

    def end(self, t_s: float) -> None:
        self.holds.end(t_s)

    def due_for_replan(
        self, t_s: float, cooling: set[int] | frozenset[int] = frozenset()
    ) -> list[tuple[int, tuple[int, ...]]]:
        """Robots that should get a route round the robots holding them, with those ids."""
        return []

    def replanned(self, robot_id: int, t_s: float) -> None:
        """The robot has a new route round its holders."""
        self.override(robot_id, t_s, "replanned")

    @property
    def log(self) -> list[Hold]:
        return self.holds.log

    @property
    def open(self) -> dict[int, Hold]:
        return self.holds.open
