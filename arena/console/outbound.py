"""What the console sends a browser: one typed model per message, built from the mission.

The page (``static/*.js``) reads these fields by name; a test checks
every name it reads against these models, so a field renamed here cannot
silently blank a part of the page. Messages are JSON objects with a ``type``;
camera frames go as binary JPEGs, each announced by the state before it.
"""

from __future__ import annotations

import base64
import time
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict

from stack.camera import Lens

if TYPE_CHECKING:
    from stack.config.schema import ArenaConfig, BatteryConfig
    from stack.planning.result import PlanResult
    from stack.planning.search import SearchProgress
    from stack.runtime.mission import Mission
    from stack.runtime.view import MissionView

Points = list[list[float]]


class _Out(BaseModel):
    model_config = ConfigDict(extra="forbid")

    def json_dict(self) -> dict[str, Any]:
        return self.model_dump()


class PackedTree(BaseModel):
    """A search tree: nodes as little-endian float32 (x, y) pairs, parents as int32, each
    base64. 20,000 nodes as JSON numbers were a megabyte to format and to parse four times
    a second: enough to hold up the radio's frames past the firmware's watchdog."""

    count: int
    nodes: str
    parents: str

    @classmethod
    def of(cls, nodes: np.ndarray, parents: np.ndarray) -> PackedTree:
        count = len(parents)
        return cls(
            count=count,
            nodes=base64.b64encode(np.asarray(nodes[:count], dtype="<f4").tobytes()).decode("ascii"),
            parents=base64.b64encode(np.asarray(parents[:count], dtype="<i4").tobytes()).decode("ascii"),
        )


class Tree(_Out):
    """A plan's tree as it grows."""

    type: Literal["tree"] = "tree"
    robot: int
    count: int
    nodes: str
    parents: str
    max: int
    solved: bool

    @classmethod
    def of(cls, robot_id: int, progress: SearchProgress) -> Tree:
        packed = PackedTree.of(progress.tree_nodes, progress.tree_parents)
        return cls(robot=robot_id, **packed.model_dump(), max=progress.max_nodes, solved=progress.solved)


class Route(_Out):
    type: Literal["route"] = "route"
    robot: int
    route: Points
    waypoints: int
    tree: PackedTree
    solved: bool
    cost_m: float
    time_s: float
    goal_distance_m: float
    replanned: bool

    @classmethod
    def of(cls, robot_id: int, result: PlanResult, route_m: np.ndarray, replanned: bool) -> Route:
        return cls(
            robot=robot_id,
            route=rounded(result.route),
            waypoints=len(route_m),
            tree=PackedTree.of(result.tree_nodes, result.tree_parents),
            solved=result.solved,
            cost_m=round(result.cost, 4),
            time_s=round(result.time_s, 4),
            goal_distance_m=round(result.goal_distance_m, 4),
            replanned=replanned,
        )


class Hold(_Out):
    type: Literal["hold"] = "hold"
    t_s: float
    robot_id: int
    reason: str
    by: list[int]
    start_s: float
    end_s: float | None
    duration_s: float | None
    ended_by: str | None


class Lost(_Out):
    type: Literal["lost"] = "lost"
    t_s: float
    what: str
    why: str


class Crossings(_Out):
    type: Literal["crossings"] = "crossings"
    crossings: list[dict[str, Any]]


class Finished(_Out):
    type: Literal["finished"] = "finished"
    robot: int
    reached: bool
    reason: str


class Plot(_Out):
    type: Literal["plot"] = "plot"
    robot: int
    url: str


class Error(_Out):
    type: Literal["error"] = "error"
    message: str


class Reply(_Out):
    """The answer to a browser's command (its ``id`` echoed): a result, or the reason it was refused."""

    type: Literal["reply"] = "reply"
    id: int | None
    command: str | None = None
    ok: bool
    result: dict[str, Any] | None = None
    reason: str | None = None


class RobotRow(_Out):
    id: int
    state: str
    reason: str
    hold: str
    hold_text: str
    hold_by: list[int]
    pose: list[float]
    seen: bool
    v_m_s: float
    w_rad_s: float
    goal: list[float] | None
    battery_v: float | None
    battery_pct: float | None
    delivery: float | None
    replans: int


class State(_Out):
    """The loop's state, at most ``frame_hz`` times a second (twice, paused or with no mission)."""

    type: Literal["state"] = "state"
    paused: bool
    speed: float | None
    error: str
    wall_ms: float
    t_s: float | None = None
    iteration: int | None = None
    """The loop's ticks so far."""
    robots: list[RobotRow] | None = None
    lost: dict[str, Any] | None = None
    frame_age_s: float | None = None
    frame: int | None = None
    """The number of the JPEG that follows this message, when one does."""

    def json_dict(self) -> dict[str, Any]:
        return self.model_dump(exclude_none=self.robots is None)

    @classmethod
    def of(
        cls,
        view: MissionView | None,
        battery: BatteryConfig | None,
        *,
        paused: bool,
        speed: float | None,
        error: str,
    ) -> State:
        """The state of the mission's ``view`` (None: no mission), its batteries as a share of
        ``battery``'s range."""
        state = cls(paused=paused, speed=speed, error=error, wall_ms=time.time() * 1e3)
        if view is None or battery is None:
            return state
        state.robots = [
            RobotRow(
                id=robot.id,
                state=robot.state,
                reason=robot.reason,
                hold=robot.hold.reason.name if robot.hold else "",
                hold_text=robot.hold.reason.label if robot.hold else "",
                hold_by=list(robot.hold.by) if robot.hold else [],
                pose=[round(v, 4) for v in robot.pose],
                seen=robot.seen,
                v_m_s=round(robot.v_m_s, 4),
                w_rad_s=round(robot.w_rad_s, 3),
                goal=None if robot.goal_m is None else [round(v, 4) for v in robot.goal_m],
                battery_v=None if robot.battery is None else round(robot.battery.volts, 3),
                battery_pct=None
                if robot.battery is None
                else round(robot.battery.percent(battery.empty_v, battery.full_v)),
                delivery=robot.delivery,
                replans=robot.replans,
            )
            for robot in view.robots
        ]
        state.t_s = round(view.t_s, 3)
        state.iteration = view.iteration
        state.lost = None if view.lost is None else view.lost.as_json()
        state.frame_age_s = None if view.frame_age_s is None else round(view.frame_age_s, 3)
        return state


class HoldKind(_Out):
    """A reason a robot may be held for, as the filter that raises it declares it
    (:class:`~stack.safety.holds.HoldReason`): the page colours a robot so held by it."""

    name: str
    label: str
    colour: str
    stops: bool


class Hello(_Out):
    """Everything a page draws that changes seldom: table, homography, map, routes."""

    type: Literal["hello"] = "hello"
    backend: str
    scenario: str
    scenarios: list[str]
    planners: list[str]
    error: str
    paused: bool
    speed: float | None
    hold_reasons: list[HoldKind]
    """Every reason a robot may be held for (every registered filter's): a robot's ``hold`` in
    the state is one of their names."""
    lab: bool = False
    """A lab server is behind this console (``--lab``): the page shows its panel and polls it
    (without one it asks nothing of the ``/lab`` routes)."""
    table_m: list[float] | None = None
    image_px: list[int] | None = None
    frame_width_px: int | None = None
    table_to_pixel: Points | None = None
    """Table metres -> undistorted pixels; the page then bends them through ``lens``."""
    lens: dict[str, list[float]] | None = None
    """The camera's lens, ``{"k": [fx, fy, cx, cy], "dist": [k1, k2, p1, p2, k3]}``, or None for a
    lens without distortion: the page draws its overlays through it onto the delivered frame."""
    circles: dict[str, float] | None = None
    controller: str | None = None
    """The mission's controller and safety filter, by their registry names."""
    safety: str | None = None
    robot_size_m: float | None = None
    planner: dict[str, Any] | None = None
    drive: dict[str, float] | None = None
    manual_timeout_s: float | None = None
    robots: list[int] | None = None
    obstacles: list[Points] | None = None
    guard_band: list[Points] | None = None
    routes: list[Route] | None = None
    tracks: dict[str, Points] | None = None
    crossings: list[dict[str, Any]] | None = None
    plots: list[int] | None = None

    def json_dict(self) -> dict[str, Any]:
        return self.model_dump(exclude_none=True)

    def describe_table(self, config: ArenaConfig, mission: Mission | None, frame_width_px: int) -> None:
        """What the config says of the table, the camera and the robots."""
        done = mission.snapshot() if mission is not None else None
        inverse = done.calibration.table_to_pixels if done is not None else None
        self.table_m = [config.table.width_m, config.table.height_m]
        self.image_px = [config.camera.width_px, config.camera.height_px]
        self.frame_width_px = min(frame_width_px, config.camera.width_px)
        self.table_to_pixel = None if inverse is None else np.asarray(inverse).tolist()
        lens = Lens(config.camera)
        if lens.distorted:
            (fx, _, cx), (_, fy, cy), _ = lens.K.tolist()
            self.lens = {"k": [fx, fy, cx, cy], "dist": lens.dist.tolist()}
        drawn = done.drawn_circles if done is not None else None
        self.circles = (
            None if drawn is None else dict(zip(("radius_m", "front_m", "rear_m"), drawn, strict=True))
        )
        if done is not None:
            self.controller, self.safety = done.controller, done.safety_filter
        self.robot_size_m = config.robot.body_size_m
        from stack.planning.registry import own_settings

        self.planner = config.planner.model_dump() | own_settings(config.planner)  # its own beside
        self.drive = {"max_v_m_s": round(mission.commands.max_speed_m_s, 4) if mission else 0.25}
        self.manual_timeout_s = config.safety.manual_timeout_s

    def describe_mission(self, mission: Mission, plots: list[int]) -> None:
        """The map, the routes and the tracks so far."""
        from stack.perception.annotate import guard_band_edges

        done = mission.snapshot()
        occupancy = done.occupancy
        self.robots = list(mission.ids)
        self.obstacles = [rounded(o) for o in done.obstacles]
        self.guard_band = [rounded(e) for e in guard_band_edges(occupancy)] if occupancy is not None else []
        self.routes = [
            Route.of(rid, slot.plan, slot.progress.route, slot.replans > 0)
            for rid, slot in done.slots.items()
            if slot.plan is not None and slot.progress is not None
        ]
        self.tracks = {
            str(rid): rounded([[r.x_m, r.y_m] for r in done.records.rows(rid)[::10]]) for rid in mission.ids
        }
        self.crossings = done.crossings
        self.plots = plots


OUTBOUND: tuple[type[_Out], ...] = (
    Hello,
    State,
    Route,
    Tree,
    Hold,
    Lost,
    Crossings,
    Finished,
    Plot,
    Error,
    Reply,
)
"""Every message the console sends (the page's names are checked against these)."""


def rounded(points: Any, digits: int = 4) -> Any:
    return np.round(np.asarray(points, dtype=float), digits).tolist()
