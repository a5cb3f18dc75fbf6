"""The mission's events, told to the pages: routes, holds, crossings, finishes, a lost device,
a plan's tree as it grows, a robot's plots once drawn; and the newest camera frame kept for
the next state message.

Subscribed to each mission's bus as it opens (:meth:`PageListeners.listen`); each event
becomes one message of :mod:`arena.console.outbound`, published at once.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from arena.console.outbound import Crossings, Finished, Hold, Lost, Plot, Route, Tree
from stack.runtime.events import CrossingsFound, DeviceLost, HoldChanged, RobotFinished, RoutePlanned, Ticked

if TYPE_CHECKING:
    from stack.messages import Frame
    from stack.planning.search import SearchProgress
    from stack.runtime.events import EventBus

Publish = Callable[[dict[str, Any] | bytes], None]

TREE_EVERY_S = 0.5
"""Shortest wall time between two trees sent to the pages while a plan grows one."""


class PageListeners:
    def __init__(self, publish: Publish) -> None:
        self.publish = publish
        self.last_frame: Frame | None = None
        """The newest camera frame not sent yet (the state feed takes it)."""
        self._tree_sent_s = -math.inf

    def listen(self, bus: EventBus) -> None:
        bus.subscribe(self._on_tick, Ticked)
        bus.subscribe(self._on_route, RoutePlanned)
        bus.subscribe(self._on_hold, HoldChanged)
        bus.subscribe(self._on_crossings, CrossingsFound)
        bus.subscribe(self._on_finished, RobotFinished)
        bus.subscribe(self._on_lost, DeviceLost)

    def take_frame(self) -> Frame | None:
        frame, self.last_frame = self.last_frame, None
        return frame

    def on_progress(self, robot_id: int, progress: SearchProgress) -> None:
        """The tree as it grows, at most :data:`TREE_EVERY_S` apart (the route's message
        carries the final one)."""
        now = time.perf_counter()
        if now - self._tree_sent_s < TREE_EVERY_S:
            return
        self._tree_sent_s = now
        self.publish(Tree.of(robot_id, progress).json_dict())

    def plotted(self, robot_id: int, rows: int) -> None:
        self.publish(Plot(robot=robot_id, url=f"/plots/{robot_id}.png?v={rows}").json_dict())

    def _on_tick(self, event: Ticked) -> None:
        if event.frame is not None:
            self.last_frame = event.frame

    def _on_route(self, event: RoutePlanned) -> None:
        self.publish(Route.of(event.robot_id, event.result, event.route_m, event.replanned).json_dict())

    def _on_hold(self, event: HoldChanged) -> None:
        self.publish(Hold(t_s=round(event.t_s, 3), **event.hold.as_json()).json_dict())

    def _on_lost(self, event: DeviceLost) -> None:
        """The page is told at once (the loop stops the robots: :class:`MissionLoop`)."""
        self.publish(Lost(**event.as_json()).json_dict())

    def _on_crossings(self, event: CrossingsFound) -> None:
        self.publish(Crossings(crossings=[c.as_json() for c in event.crossings]).json_dict())

    def _on_finished(self, event: RobotFinished) -> None:
        self.publish(Finished(robot=event.robot_id, reached=event.reached, reason=event.reason).json_dict())
