"""One contract over every entry of every registry: planners, controllers, safety filters,
backends (the twin, and the hardware backend on the emulated table), sweep cell kinds. A new
entry is tested the day it is registered."""

from __future__ import annotations

import math

import numpy as np
import pytest

from arena.sweep.cells.registry import CELL_KINDS
from run.backends import BACKENDS, open_backend
from stack.control.registry import CONTROLLERS, build_controller
from stack.messages import WheelCommand
from stack.occupancy import build_map
from stack.planning.collision import route_is_valid
from stack.planning.planner import plan_route
from stack.planning.registry import PLANNERS
from stack.registry import Registry, UnknownEntry
from stack.runtime.backend import Backend, BackendOptions, BackendUnavailable, Camera, Clock, Radio
from stack.runtime.events import Ticked
from stack.runtime.mission import Mission
from stack.safety.base import SafetyFilter
from stack.safety.holds import CAMERA, RADIO, STALE_POSE, Hold, HoldReason
from stack.safety.registry import SAFETY_FILTERS, build_safety_filter
from tests.conftest import build_config

CONFIG = build_config("four_robots")


def test_a_registry_refuses_a_second_entry_under_a_taken_name_and_names_the_known_ones():
    registry: Registry[object] = Registry("widget", {"a": "math:sqrt"})
    with pytest.raises(ValueError, match="widget 'a' is registered already \\(as math:sqrt\\)"):
        registry.add("a", "math:cos")
    with pytest.raises(ValueError, match="expected 'module:attribute', got 'math.cos'"):
        registry.add("b", "math.cos")
    with pytest.raises(UnknownEntry, match="unknown widget 'c': expected one of 'a'"):
        registry.load("c")
    assert registry.load("a") is math.sqrt and registry.names() == ("a",)


# ------------------------------------------------------------------ planners
WALL = [np.array([[0.55, 0.0], [0.65, 0.0], [0.65, 0.6], [0.55, 0.6]])]


@pytest.mark.parametrize("name", PLANNERS.names())
def test_every_planner_finds_a_valid_route_round_a_wall_and_repeats_it_per_seed(name):
    occupancy = build_map(WALL, width_m=1.2, height_m=0.8, resolution_m=0.004, guard_m=0.04)
    params = CONFIG.planner.model_copy(update={"planner": name, "nodes": 800})
    start, goal = (0.2, 0.2), (1.0, 0.2)
    result = plan_route(occupancy, start, goal, params, seed=5)
    assert result.solved and result.planner == name
    assert np.allclose(result.route[0], start) and np.allclose(result.route[-1], goal)
    assert route_is_valid(occupancy, result.route)
    assert result.route[:, 1].max() > 0.6 + 0.04  # over the wall's end
    assert 2 <= result.nodes <= 800 and len(result.tree_parents) == result.nodes
    again = plan_route(occupancy, start, goal, params, seed=5)
    assert np.array_equal(result.route, again.route)


def rect(x0, y0, x1, y1):
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])


RING = [
    rect(0.8, 0.1, 1.1, 0.13),
    rect(0.8, 0.37, 1.1, 0.4),
    rect(0.8, 0.1, 0.83, 0.4),
    rect(1.07, 0.1, 1.1, 0.4),
]
"""Four walls round a closed room: its middle is free, and nothing outside reaches it."""


@pytest.mark.parametrize("name", PLANNERS.names())
def test_every_planner_reports_an_enclosed_goal_as_unsolved_with_the_closest_branch(name):
    occupancy = build_map(RING, width_m=1.2, height_m=0.8, resolution_m=0.004, guard_m=0.03)
    params = CONFIG.planner.model_copy(update={"planner": name, "nodes": 300})
    result = plan_route(occupancy, (0.2, 0.2), (0.95, 0.25), params, seed=1)
    assert not result.solved and result.goal_distance_m > 0.1
    assert route_is_valid(occupancy, result.route)


# --------------------------------------------------------------- controllers
@pytest.mark.parametrize("name", CONTROLLERS.names())
def test_every_controller_brings_a_fleet_of_unicycles_to_its_targets(name):
    """Closed loop on the exact unicycle model: three robots, three targets, 60 s at 30 Hz. Each
    control point comes within the waypoint radius (where the mission takes the next waypoint)."""
    controller = build_controller(CONFIG, 3, name)
    assert controller.name == name
    poses = np.array([[0.2, 0.2, 0.0], [0.6, 0.4, 2.0], [1.0, 0.6, -3.0]])
    targets = np.array([[0.35, 0.3], [0.5, 0.3], [1.0, 0.45]])
    dt = 1.0 / 30
    controller.reset(np.arange(3))
    closest = np.full(3, np.inf)
    for _ in range(1800):
        v, w, error = controller.step(poses, targets, np.full(3, dt))
        assert v.shape == w.shape == error.shape == (3,) and np.all(np.isfinite(v + w + error))
        poses[:, 0] += v * np.cos(poses[:, 2]) * dt
        poses[:, 1] += v * np.sin(poses[:, 2]) * dt
        poses[:, 2] = np.angle(np.exp(1j * (poses[:, 2] + w * dt)))
        closest = np.minimum(closest, np.linalg.norm(controller.control_point(poses) - targets, axis=1))
    assert np.all(closest < CONFIG.control.waypoint_radius_m), closest


@pytest.mark.parametrize("name", CONTROLLERS.names())
def test_every_controller_keeps_a_routes_ends(name):
    controller = build_controller(CONFIG, 1, name)
    route = np.array([[0.1, 0.1], [0.5, 0.1], [0.5, 0.4]])
    prepared = controller.prepare_route(route)
    assert np.allclose(prepared[0], route[0]) and np.allclose(prepared[-1], route[-1])
    assert len(prepared) >= len(route)


# ------------------------------------------------------------ safety filters
APART = np.array([[0.2, 0.2, 0.0], [1.0, 0.6, math.pi]])


@pytest.mark.parametrize("name", SAFETY_FILTERS.names())
def test_every_safety_filter_lets_robots_far_apart_drive(name):
    safety = build_safety_filter(CONFIG, [1, 2], name)
    assert isinstance(safety, SafetyFilter) and safety.name == name
    v, w, holds = safety(APART, np.array([0.05, 0.04]), np.array([0.5, -0.2]), np.ones(2, bool), 0.0)
    assert v.tolist() == [0.05, 0.04] and w.tolist() == [0.5, -0.2] and holds == {}


@pytest.mark.parametrize("name", SAFETY_FILTERS.names())
def test_every_safety_filter_stops_a_robot_it_cannot_see_or_reach(name):
    safety = build_safety_filter(CONFIG, [1, 2], name)
    wanted = np.array([0.05, 0.05]), np.array([0.3, 0.3])
    v, w, holds = safety(APART, *wanted, np.ones(2, bool), 0.0, seen=np.array([True, False]))
    assert v.tolist() == [0.05, 0.0] and w.tolist() == [0.3, 0.0]
    assert holds[2].reason == STALE_POSE and isinstance(holds[2], Hold)
    v, _, holds = safety(APART, *wanted, np.ones(2, bool), 0.1, reachable=np.array([False, True]))
    assert v.tolist() == [0.0, 0.05] and holds[1].reason == RADIO
    assert safety.log[0].end_s == pytest.approx(0.1)  # the stale-pose hold ended when it was seen
    # a robot that is not following a route is not held (the operator drives it)
    _, _, holds = safety(APART, *wanted, np.zeros(2, bool), 0.2, reachable=np.array([False, True]))
    assert holds == {}
    safety.impose(1, CAMERA, 0.3)
    safety.end(0.4)
    assert all(h.end_s is not None for h in safety.log) and safety.log[-1].ended_by == "run ended"


def test_a_filter_that_holds_a_robot_for_a_reason_it_did_not_declare_is_stopped_naming_it():
    """The reasons a filter declares are the only ones its book takes: the page has a colour
    for each, the results a line."""
    from stack.safety.holds import UndeclaredReason
    from stack.safety.watchdogs import Watchdogs

    secret = HoldReason("secret", "a reason nobody was told", "#123")

    class Secretive(Watchdogs):
        def rules(self, poses, seen, active, t_s):
            return {0: (secret, {2})}

    safety = Secretive([1, 2])
    wanted = np.array([0.05, 0.05]), np.array([0.3, 0.3])
    with pytest.raises(UndeclaredReason, match=r"robot 1 held for 'secret', a reason its filter did not"):
        safety(APART, *wanted, np.ones(2, bool), 0.0)
    Secretive.hold_reasons = (secret,)
    _, _, holds = Secretive([1, 2])(APART, *wanted, np.ones(2, bool), 0.0)
    assert holds[1].reason == secret and holds[1].by == (2,)


MEETINGS = {
    "head-on": [
        {"id": 1, "start_xy_m": [0.30, 0.40], "start_heading_deg": 0.0, "goal_xy_m": [0.90, 0.40]},
        {"id": 2, "start_xy_m": [0.90, 0.40], "start_heading_deg": 180.0, "goal_xy_m": [0.30, 0.40]},
    ],
    "crossing": [
        {"id": 1, "start_xy_m": [0.30, 0.40], "start_heading_deg": 0.0, "goal_xy_m": [0.90, 0.40]},
        {"id": 2, "start_xy_m": [0.60, 0.10], "start_heading_deg": 90.0, "goal_xy_m": [0.60, 0.70]},
    ],
}
"""Two robots sent through the same point at the same time, on an empty table."""


def meet(filter_name: str, robots: list[dict]) -> tuple[int, float]:
    """The meeting on the twin (truth-fed, 40 mm/s) with this filter: the contacts the
    physics recorded and the closest the two came [m]."""
    from twin.backend import TwinBackend

    config = build_config("four_robots", robots, [], control={"pid": {"linear_speed_m_s": 0.04}})
    twin = TwinBackend(config, seed=0)
    mission = Mission(config, twin.as_backend(), feedback="truth", safety=filter_name, planner_workers=1)
    closest = [math.inf]

    def watch(event: Ticked) -> None:
        closest[0] = min(
            closest[0], float(np.hypot(*(twin.world.poses()[0, :2] - twin.world.poses()[1, :2])))
        )

    mission.bus.subscribe(watch, Ticked)
    try:
        mission.survey()
        mission.commands.plan_all()
        mission.commands.start_all()
        mission.run(60.0)
    finally:
        mission.close()
    return len(twin.world.contacts), closest[0]


@pytest.mark.parametrize("meeting", sorted(MEETINGS))
@pytest.mark.parametrize("name", SAFETY_FILTERS.names())
def test_every_filter_that_keeps_robots_apart_does_so_where_they_meet(name, meeting):
    if not SAFETY_FILTERS.load(name).keeps_robots_apart:
        pytest.skip(f"{name} has no rule between robots (its own test says so)")
    contacts, closest = meet(name, MEETINGS[meeting])
    assert contacts == 0 and closest > CONFIG.robot.body_size_m, (contacts, closest)


def test_the_watchdogs_say_they_keep_no_robots_apart_and_do_not():
    """A filter that does not filter robots from each other says so (and the meeting shows it)."""
    from stack.safety.watchdogs import Watchdogs

    assert Watchdogs.keeps_robots_apart is False
    contacts, closest = meet("watchdogs", MEETINGS["head-on"])
    assert contacts > 0 and closest < CONFIG.robot.body_size_m


# ---------------------------------------------------------------- cell kinds
@pytest.mark.parametrize("kind", CELL_KINDS.names())
def test_every_cell_kind_returns_the_figures_it_declares_of_their_types(kind):
    """One short cell of each kind, as a sweep's worker runs it: its figures are exactly the
    declared ones, each None or of its declared type."""
    from arena.sweep.cells.base import CellInput

    cell = CELL_KINDS.load(kind)
    cell.prepare()
    config = build_config("hardware_smoke")
    figures = cell.run(CellInput(config=config, feedback="truth", seed=1, duration_s=20.0))
    assert set(figures) == set(cell.figure_names())
    for figure in cell.figures:
        value = figures[figure.name]
        wanted = (int, float) if figure.kind is float else figure.kind
        assert value is None or isinstance(value, wanted), (figure.name, value)


# ------------------------------------------------------------------ backends
def test_the_twin_backend_bundles_working_devices_and_its_truth():
    backend = open_backend("twin", CONFIG, BackendOptions(seed=1))
    try:
        assert isinstance(backend, Backend) and backend.name == "twin"
        assert isinstance(backend.camera, Camera) and isinstance(backend.radio, Radio)
        assert isinstance(backend.clock, Clock)
        frame = backend.camera.read()
        assert frame is not None and frame.image.shape == (720, 1280)
        backend.radio.send_wheels([WheelCommand(1, 30.0, 30.0)])
        backend.clock.sleep_until(backend.clock.now() + 0.2)
        assert [s.robot_id for s in backend.radio.poll().statuses] == [1]
        assert backend.truth is not None and backend.truth().shape == (4, 3)
        assert backend.contacts is not None and backend.contacts() == []
    finally:
        backend.close()


@pytest.fixture(
    params=[pytest.param(n, marks=[pytest.mark.realtime] if n != "twin" else []) for n in BACKENDS.names()]
)
def any_backend(request, tmp_path):
    """Each registered backend opened as a user would: the twin, and the hardware backend on
    the emulated table (its coordinator on a pseudo-terminal, its camera an MJPEG stream)."""
    if request.param == "twin":
        yield open_backend("twin", CONFIG, BackendOptions(seed=1)), CONFIG
        return
    from emulation.table import RealTimeTwin

    config = build_config("hardware_smoke")
    table = RealTimeTwin(config, tmp_path / "xbee")
    try:
        options = BackendOptions(devices={"serial_port": str(table.link), "camera_source": table.url})
        yield open_backend(request.param, config, options), config
    finally:
        table.close()


def test_every_backend_brings_a_camera_a_radio_and_a_clock_that_work(any_backend):
    """The contract the mission relies on, whatever the backend: a frame of the configured
    size with its exposure on the backend's clock, a wheel command's delivery status, a
    battery reply, stops for every robot, a clock that moves, and a close that stops all."""
    backend, config = any_backend
    ids = [r.id for r in config.scenario.robots]
    try:
        assert isinstance(backend, Backend) and backend.name in BACKENDS
        assert isinstance(backend.camera, Camera) and isinstance(backend.radio, Radio)
        assert isinstance(backend.clock, Clock)
        frame = next(f for f in iter(backend.camera.read, "never") if f is not None)
        assert frame.image.shape[:2] == (config.camera.height_px, config.camera.width_px)
        assert frame.t_s <= backend.clock.now()
        backend.radio.send_wheels([WheelCommand(ids[0], 10.0, 10.0)])
        backend.radio.request_battery(ids[0])
        statuses, batteries = [], []
        started = backend.clock.now()
        while not (statuses and batteries):
            backend.clock.sleep_until(backend.clock.now() + 0.05)
            report = backend.radio.poll()
            statuses += report.statuses
            batteries += report.batteries
            assert backend.clock.now() - started < 30, "no delivery status or battery reply"
        assert statuses[0].robot_id == ids[0] and batteries[0].robot_id == ids[0]
        assert config.robot.battery.empty_v <= batteries[0].volts <= config.robot.battery.full_v
        assert set(ids) <= set(backend.radio.stop_all())  # (the radio may know more robots)
        assert backend.radio.lost() is None and set(backend.radio.delivery_rates()) >= set(ids)
    finally:
        backend.close()


def test_every_backend_is_registered_and_one_missing_its_devices_says_which():
    assert set(BACKENDS.names()) == {"twin", "hardware"}
    with pytest.raises(
        BackendUnavailable, match="--backend hardware needs --serial PORT and --camera SOURCE"
    ):
        open_backend("hardware", CONFIG, BackendOptions())
    with pytest.raises(UnknownEntry, match="unknown backend 'sim'"):
        open_backend("sim", CONFIG)
