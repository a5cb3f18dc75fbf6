"""Barrier certificates: the nearest safe command, exactly; robots kept apart, off the walls and
within their wheels; a crowd that would hold itself for good unwound."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import minimize

from stack.occupancy import build_map
from stack.safety.deadlocks import steered_points
from stack.safety.polygon_qp import nearest_in_polygon
from stack.safety.registry import build_safety_filter
from tests.conftest import build_config

CONFIG = build_config("four_robots")
STEP_S = 1 / 30


def test_the_nearest_point_of_a_polygon_is_what_a_general_solver_finds():
    rng = np.random.default_rng(0)
    solved = 0
    for _ in range(200):
        m = int(rng.integers(1, 12))
        A, b = rng.normal(size=(m, 2)), rng.uniform(-0.5, 1.0, m)
        q0 = rng.normal(size=2) * 2
        qx, qy, ok = nearest_in_polygon(A, b, m, q0[0], q0[1])
        if not ok:
            continue
        solved += 1
        assert (A @ np.array([qx, qy]) <= b + 1e-8).all()
        reference = minimize(
            lambda q, q0=q0: ((q - q0) ** 2).sum(),
            np.zeros(2),
            jac=lambda q, q0=q0: 2 * (q - q0),
            constraints=[{"type": "ineq", "fun": lambda q, A=A, b=b: b - A @ q, "jac": lambda q, A=A: -A}],
            method="SLSQP",
            options={"ftol": 1e-14, "maxiter": 500},
        )
        assert (qx - q0[0]) ** 2 + (qy - q0[1]) ** 2 <= reference.fun + 1e-9
    assert solved > 100


def go_to(poses: np.ndarray, goals: np.ndarray, speed: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
    """A plain go-to-goal unicycle controller: turn towards the goal, drive when facing it."""
    delta = goals - poses[:, :2]
    bearing = np.arctan2(delta[:, 1], delta[:, 0])
    error = np.arctan2(np.sin(bearing - poses[:, 2]), np.cos(bearing - poses[:, 2]))
    distance = np.hypot(*delta.T)
    v = np.where(distance > 0.005, speed * np.clip(np.cos(error), 0, 1), 0.0)
    w = np.where(distance > 0.005, 3.0 * error, 0.0)
    return v, w


def drive(
    safety, poses: np.ndarray, goals: np.ndarray, seconds: float, speed: float = 0.05, yielding: bool = False
):
    """Unicycles under the filter; returns the poses, the closest two came and the widest wheel.
    ``yielding``: a robot the controller stops at its goal stands there yielding, as the
    mission tells the filter (it may be moved aside to let another through)."""
    poses = poses.copy()
    closest, widest = math.inf, 0.0
    n = len(poses)
    for k in range(int(seconds / STEP_S)):
        v, w = go_to(poses, goals, speed)
        standing = (v == 0) & (w == 0) if yielding else None
        v, w, _ = safety(poses, v, w, np.ones(n, bool), k * STEP_S, yielding=standing)
        widest = max(widest, float(np.max(np.abs(v) + np.abs(w) * CONFIG.robot.wheel_base_m / 2)))
        poses[:, 0] += v * np.cos(poses[:, 2]) * STEP_S
        poses[:, 1] += v * np.sin(poses[:, 2]) * STEP_S
        poses[:, 2] += w * STEP_S
        if n > 1:
            gaps = np.hypot(*(poses[:, None, :2] - poses[None, :, :2]).transpose(2, 0, 1))
            closest = min(closest, float(gaps[~np.eye(n, dtype=bool)].min()))
    return poses, closest, widest


def swap_circle(n: int, radius: float) -> tuple[np.ndarray, np.ndarray]:
    angles = np.arange(n) * 2 * math.pi / n
    centre = np.array([0.6, 0.4])
    starts = centre + radius * np.column_stack([np.cos(angles), np.sin(angles)])
    poses = np.column_stack([starts, angles + math.pi])
    return poses, 2 * centre - starts


def test_two_robots_sent_head_on_pass_each_other_at_a_safe_distance():
    safety = build_safety_filter(CONFIG, [1, 2], "barriers")
    poses = np.array([[0.3, 0.4, 0.0], [0.9, 0.4001, math.pi]])
    goals = np.array([[0.9, 0.4], [0.3, 0.4]])
    poses, closest, _ = drive(safety, poses, goals, 40.0)
    assert np.hypot(*(poses[:, :2] - goals).T).max() < 0.01
    assert closest >= 2 * CONFIG.robot.body_size_m * math.sqrt(0.5)  # their circles never met


def test_two_robots_exactly_head_on_deadlock_and_are_turned_past_each_other():
    """Nothing tells two robots on one line which way to give: the filter stops both, sees the
    deadlock and turns the pair about its middle until they have passed."""
    safety = build_safety_filter(CONFIG, [1, 2], "barriers")
    poses = np.array([[0.3, 0.4, 0.0], [0.9, 0.4, math.pi]])
    goals = np.array([[0.9, 0.4], [0.3, 0.4]])
    poses, closest, _ = drive(safety, poses, goals, 60.0)
    assert np.hypot(*(poses[:, :2] - goals).T).max() < 0.01
    assert safety.deadlock.deadlocks >= 1
    assert closest >= 2 * CONFIG.robot.body_size_m * math.sqrt(0.5)


def test_a_robot_pushed_back_against_its_wish_is_stuck_and_the_pair_is_turned_past():
    """Exactly head on, robot 2 reaches its goal first and stands there yielding (as the
    mission has it); robot 1, stuck in front of it, has it step aside, straight back. Robot 2
    then wants its goal again, and the robots choose one after another: robot 1 drives on
    and robot 2, choosing second, backs off ahead of it. Both move, one of them against its
    wish: that is no progress, and the pair is turned past each other. (Counted as progress,
    robot 2 was pushed 0.6 m from its goal.)"""
    safety = build_safety_filter(CONFIG, [1, 2], "barriers")
    poses = np.array([[0.3, 0.4, 0.0], [0.9, 0.4, math.pi]])
    goals = np.array([[0.9, 0.4], [0.3, 0.4]])
    poses, closest, _ = drive(safety, poses, goals, 60.0, yielding=True)
    assert np.hypot(*(poses[:, :2] - goals).T).max() < 0.01
    assert closest >= 2 * CONFIG.robot.body_size_m * math.sqrt(0.5)


def test_a_pair_deadlocked_again_soon_after_turns_half_round_onto_each_others_place():
    """A quarter turn (``deadlock_circle_s``) frees most jams; a pair that jams again within
    ``deadlock_memory_s`` (two soak episodes drove so into the same jam for minutes) circles
    for a half turn instead, which puts each robot where the other stood. Here the wheels
    hold the pair in place until its second deadlock (no progress, whatever it is told),
    then the half turn is driven; a deadlock long after counts from one again."""
    config = build_config("four_robots", safety={"barriers": {"half_turn_after": 2}})
    safety = build_safety_filter(config, [1, 2], "barriers")
    s = safety.settings
    gap = safety.distance + 0.002  # between the steered points, ``offset_m`` ahead of each axle
    poses = np.array([[0.5, 0.4, 0.0], [0.5 + gap + 2 * s.offset_m, 0.4, math.pi]])
    goals = poses[::-1, :2].copy()
    circles = []

    def step(k: int, integrate: bool) -> None:
        v, w = go_to(poses, goals)
        deadlocks = safety.deadlock.deadlocks
        v, w, _ = safety(poses, v, w, np.ones(2, bool), k * STEP_S)
        if safety.deadlock.deadlocks > deadlocks:
            circles.append(float(safety.deadlock.circling_until[0]) - k * STEP_S)
        if integrate:
            poses[:, 0] += v * np.cos(poses[:, 2]) * STEP_S
            poses[:, 1] += v * np.sin(poses[:, 2]) * STEP_S
            poses[:, 2] += w * STEP_S

    k = 0
    while len(circles) < 2:
        step(k, integrate=False)
        k += 1
    start = poses.copy()
    while k * STEP_S < safety.deadlock.circling_until[0]:
        step(k, integrate=True)
        k += 1
    omega = s.deadlock_speed_m_s / (gap / 2)
    assert circles[0] == pytest.approx(s.deadlock_circle_s, abs=STEP_S)
    assert circles[1] == pytest.approx(math.pi / omega, abs=STEP_S) and safety.deadlock.half_turns == 1
    points = steered_points(poses, safety.settings.offset_m)
    np.testing.assert_allclose(
        points[::-1], steered_points(start, safety.settings.offset_m), atol=0.01
    )  # swapped
    k += int(s.deadlock_memory_s / STEP_S)  # long after: the next deadlock is a first again
    while len(circles) < 3:
        step(k, integrate=False)
        k += 1
    assert circles[2] == pytest.approx(s.deadlock_circle_s, abs=STEP_S) and safety.deadlock.half_turns == 1


def test_a_pair_against_the_table_s_edge_keeps_to_the_quarter_turn():
    """A half turn of a pair beside the table's edge would sweep robots into it: the map's
    clearance at the pair's centre must hold the turn's reach, else it turns a quarter."""
    config = build_config("four_robots", safety={"barriers": {"half_turn_after": 2}})
    table = build_map([], width_m=1.2, height_m=0.8, resolution_m=0.002, guard_m=0.0)
    for y, half_turns in ((0.40, 1), (0.09, 0)):
        safety = build_safety_filter(config, [1, 2], "barriers")
        safety.use_map(table)
        gap = safety.distance + 0.002
        poses = np.array([[0.5, y, 0.0], [0.5 + gap + 2 * safety.settings.offset_m, y, math.pi]])
        goals = poses[::-1, :2].copy()
        k = 0
        while safety.deadlock.deadlocks < 2:  # held in place: the wheels do not move
            v, w = go_to(poses, goals)
            safety(poses, v, w, np.ones(2, bool), k * STEP_S)
            k += 1
        assert safety.deadlock.half_turns == half_turns, y


def test_a_deadlocked_crowd_turns_rigidly_about_its_centre():
    """While it circles, no distance within the crowd changes (to first order, per step)."""
    ids = list(range(1, 9))
    safety = build_safety_filter(CONFIG, ids, "barriers")
    poses, goals = swap_circle(8, 0.12)
    for k in range(int(10.0 / STEP_S)):  # until the jam at the centre is seen and broken
        v, w = go_to(poses, goals)
        v, w, _ = safety(poses, v, w, np.ones(8, bool), k * STEP_S)
        poses[:, 0] += v * np.cos(poses[:, 2]) * STEP_S
        poses[:, 1] += v * np.sin(poses[:, 2]) * STEP_S
        poses[:, 2] += w * STEP_S
        if safety.deadlock.deadlocks:
            break
    assert safety.deadlock.deadlocks == 1
    t = k * STEP_S
    wished_v, wished_w = go_to(poses, goals)
    v, w = safety.deadlock.turning(poses, wished_v, wished_w, np.ones(8, bool), t + STEP_S)
    q = safety._steered(poses, v, w)
    points = steered_points(poses, safety.settings.offset_m)
    assert np.ptp(safety.deadlock.centre, axis=0).max() == 0.0  # all eight in one crowd, one centre
    arm = points - safety.deadlock.centre
    spin = (arm[:, 0] * q[:, 1] - arm[:, 1] * q[:, 0]) / (arm**2).sum(axis=1)
    np.testing.assert_allclose(spin, spin[0], rtol=1e-9)  # one angular speed, counter-clockwise
    assert spin[0] > 0
    np.testing.assert_allclose((arm * q).sum(axis=1), 0.0, atol=1e-12)  # no robot nearer or farther
    stale = np.ones(8, bool)
    stale[0] = False  # a circling robot whose pose goes stale is held, and stands
    v, w, holds = safety(poses, wished_v, wished_w, np.ones(8, bool), t + STEP_S, seen=stale)
    assert v[0] == 0.0 and w[0] == 0.0 and np.abs(v[1:]).max() > 0


def test_sixteen_robots_swap_across_a_circle_without_touching_or_locking():
    """Robots home stand yielding, as the mission has them: the last robot in reaches its
    slot on the ring, 11.7 cm between two neighbours already home, only when they step aside
    (standing firm, they can keep it 4 cm short for good)."""
    ids = list(range(1, 17))
    safety = build_safety_filter(CONFIG, ids, "barriers")
    poses, goals = swap_circle(16, 0.3)
    poses, closest, widest = drive(safety, poses, goals, 120.0, yielding=True)
    home = np.hypot(*(poses[:, :2] - goals).T) < 0.01
    assert home.all(), f"{int(home.sum())} of 16 home"
    assert safety.deadlock.deadlocks > 0  # the crowd jammed at the centre, and was set circling
    assert closest >= 2 * CONFIG.robot.body_size_m * math.sqrt(0.5)
    wheel = CONFIG.robot.max_wheel_rpm * 2 * math.pi / 60 * CONFIG.robot.wheel_radius_m
    assert widest <= wheel + 1e-9


def test_the_filter_reports_how_much_it_changed_the_wished_commands():
    free = build_safety_filter(CONFIG, [1], "barriers")
    drive(free, np.array([[0.3, 0.4, 0.0]]), np.array([[0.9, 0.4]]), 5.0)
    assert free.counts()["mean_change_v_m_s"] == 0.0 and free.counts()["mean_change_w_rad_s"] == 0.0
    meeting = build_safety_filter(CONFIG, [1, 2], "barriers")
    poses = np.array([[0.3, 0.4, 0.0], [0.9, 0.4001, math.pi]])
    drive(meeting, poses, np.array([[0.9, 0.4], [0.3, 0.4]]), 20.0)
    assert 0.0 < meeting.counts()["mean_change_v_m_s"] < 0.05  # at most the wished 5 cm/s


def test_a_robot_out_of_sight_is_given_room_for_how_far_it_may_have_driven_since():
    """Robot 2 drives at robot 1 and goes unseen: its stop may not reach it, so for up to its
    watchdog it may still be coming. Robot 1 is kept as far from where robot 2 may be by
    now as from a robot in sight, and never touches it, though robot 2 drives on blind."""
    safety = build_safety_filter(CONFIG, [1, 2], "barriers")
    poses = np.array([[0.40, 0.40, 0.0], [0.60, 0.40, math.pi]])
    known = poses.copy()  # what the camera last saw
    closest = math.inf
    for k in range(int(1.5 / STEP_S)):
        t = k * STEP_S
        seen = np.array([True, t < 0.3])
        known[seen] = poses[seen]
        v, w, _ = safety(known, np.array([0.1, 0.15]), np.zeros(2), np.ones(2, bool), t, seen=seen)
        if not seen[1]:
            v[1] = 0.15 if t < 0.3 + CONFIG.robot.firmware_watchdog_s else 0.0  # its stop lost
        poses[:, 0] += v * np.cos(poses[:, 2]) * STEP_S
        closest = min(closest, float(poses[1, 0] - poses[0, 0]))
    assert closest >= 2 * CONFIG.robot.body_size_m * math.sqrt(0.5)


def test_a_robot_at_its_goal_makes_way_but_one_stopped_for_its_own_state_never_moves():
    """Robot 1 stands (its wish is zero); robot 2 drives straight at it. At its goal
    (yielding) robot 1 backs away as robot 2 comes, and the two never come closer than the
    filter's distance; an operator's stop, or a stale pose, keeps it where it is."""
    distance = 2 * (CONFIG.robot.body_size_m * math.sqrt(0.5) + 0.003)
    moved = {}
    for case, seen, yielding in (("home", True, True), ("stopped", True, False), ("unseen", False, True)):
        safety = build_safety_filter(CONFIG, [1, 2], "barriers")
        poses = np.array([[0.60, 0.40, 0.0], [0.40, 0.40, 0.0]])
        closest = math.inf
        for k in range(int(8.0 / STEP_S)):
            v, w, _ = safety(
                poses,
                np.array([0.0, 0.05]),
                np.zeros(2),
                np.array([False, True]),
                k * STEP_S,
                seen=np.array([seen, True]),
                yielding=np.array([yielding, False]),
            )
            poses[:, 0] += v * np.cos(poses[:, 2]) * STEP_S
            poses[:, 2] += w * STEP_S
            closest = min(closest, float(poses[0, 0] - poses[1, 0]))
        moved[case] = float(poses[0, 0] - 0.60)
        assert closest >= distance - 1e-3, case
    assert moved["home"] > 0.05 and moved["stopped"] == moved["unseen"] == 0.0, moved


def test_a_robot_sent_into_a_wall_stops_short_of_it():
    wall = [np.array([[0.70, 0.0], [0.80, 0.0], [0.80, 0.8], [0.70, 0.8]])]
    occupancy = build_map(wall, width_m=1.2, height_m=0.8, resolution_m=0.002, guard_m=0.0)
    safety = build_safety_filter(CONFIG, [1], "barriers")
    safety.use_map(occupancy)
    poses, _, _ = drive(safety, np.array([[0.4, 0.4, 0.0]]), np.array([[1.0, 0.4]]), 20.0)
    body = CONFIG.robot.body_size_m * math.sqrt(0.5)
    # short of it, at most a few centimetres off (held there, it slides along, edging away)
    assert 0.70 - body - 0.03 < poses[0, 0] < 0.70 - body


def test_a_robot_held_by_a_wall_alone_slides_along_it():
    """Nobody to turn about: it turns about the wall's nearest point instead, at the circling
    speed, and so slides along the wall, never into it. (A turn about its own point would
    fling it outwards ever faster: one hit the table's edge so at top speed.)"""
    wall = [np.array([[0.70, 0.0], [0.80, 0.0], [0.80, 0.8], [0.70, 0.8]])]
    occupancy = build_map(wall, width_m=1.2, height_m=0.8, resolution_m=0.002, guard_m=0.0)
    safety = build_safety_filter(CONFIG, [1], "barriers")
    safety.use_map(occupancy)
    body = CONFIG.robot.body_size_m * math.sqrt(0.5)
    poses = np.array([[0.4, 0.4, 0.0]])
    lowest = math.inf
    for k in range(int(30.0 / STEP_S)):
        v, w = go_to(poses, np.array([[1.0, 0.45]]))
        v, w, _ = safety(poses, v, w, np.ones(1, bool), k * STEP_S)
        poses[:, 0] += v * np.cos(poses[:, 2]) * STEP_S
        poses[:, 1] += v * np.sin(poses[:, 2]) * STEP_S
        poses[:, 2] += w * STEP_S
        lowest = min(lowest, 0.70 - poses[0, 0])
    assert safety.deadlock.deadlocks > 0 and lowest > body  # held, set sliding, never touching
    assert poses[0, 1] > 0.42  # it slid along the wall, the way its goal lies


def test_robots_already_too_close_are_pushed_apart():
    safety = build_safety_filter(CONFIG, [1, 2], "barriers")
    poses = np.array([[0.50, 0.40, 0.0], [0.58, 0.40, math.pi]])  # 8 cm: inside the distance
    goals = np.array([[0.9, 0.4], [0.2, 0.4]])
    after, closest, _ = drive(safety, poses, goals, 0.5)
    assert closest >= 0.08 - 1e-6 and np.hypot(*(after[0, :2] - after[1, :2])) > 0.085


def test_a_robot_cornered_against_a_wall_comes_no_closer_and_it_is_counted():
    wall = [np.array([[0.30, 0.0], [0.40, 0.0], [0.40, 0.8], [0.30, 0.8]])]
    occupancy = build_map(wall, width_m=1.2, height_m=0.8, resolution_m=0.002, guard_m=0.0)
    safety = build_safety_filter(CONFIG, [1, 2], "barriers")
    safety.use_map(occupancy)
    body = CONFIG.robot.body_size_m * math.sqrt(0.5)
    x1 = 0.40 + body + 0.004  # its back to the wall
    poses = np.array([[x1, 0.40, 0.0], [x1 + 0.09, 0.40, math.pi]])  # 9 cm apart, face to face
    goals = np.array([[0.9, 0.4], [0.3, 0.4]])
    after, closest, _ = drive(safety, poses, goals, 1.0)
    assert closest >= 0.09 - 1e-6 and safety.relaxed_steps > 0 and safety.fallbacks > 0
    assert after[0, 0] - body > 0.40  # and it stayed off the wall


@pytest.mark.parametrize(
    ("name", "home_at_least", "home_at_most"),
    [("circle_rules", 0, 0), ("circle_rules_barriers", 0, 15), ("barriers", 16, 16)],
)
def test_on_the_twin_the_antipodal_swap_moves_without_contact_where_the_circle_rules_gridlock(
    twin_mission, name, home_at_least, home_at_most
):
    """The mission's own controller (the heading PID) on the twin, truth-fed, 150 s: the
    circle rules bring 0 of 16 home, and with the barriers under them not all (the rules
    still hold much of the crowd); barriers alone every one, the last at 127 s (robots home
    make way for the last ones); never a contact."""
    from stack.config import load_config

    config = load_config("antipodal_16")
    twin, mission = twin_mission(
        config.model_copy(update={"safety": config.safety.model_copy(update={"filter": name})}),
        feedback="truth",
    )
    mission.survey()
    mission.commands.plan_all()
    mission.commands.start_all()
    mission.run(150.0)
    home = sum(report.reached for report in mission.report(0.0).robots.values())
    assert len(twin.world.contacts) == 0
    assert home_at_least <= home <= home_at_most
    if name == "barriers":
        assert mission.snapshot().safety_counts["deadlocks_broken"] > 0


def test_robots_at_their_goals_step_aside_for_a_neighbour_they_keep_from_its_own():
    """Robots 3 and 5 of an antipodal swap stopped within their goals' tolerance, a little
    towards robot 4's goal, which is then nearer robot 5 than the filter's distance; robot
    4, a step short of it, turns on the spot and pushes no one (as a soak's episode ended,
    300 s in). Left so, it circles and stays out; seen stuck, its neighbours step aside
    about a goal's tolerance, and it gets home within seconds."""
    from stack.control.registry import build_controller

    poses = np.array([[0.3799, 0.1861, -2.9535], [0.476, 0.1407, -1.4145], [0.5939, 0.1049, -2.6107]])
    goals = np.array([[0.3879, 0.1879], [0.4852, 0.1228], [0.6, 0.1]])
    home = {}
    for give_way_m in (0.0, 0.01):
        config = build_config("four_robots", safety={"barriers": {"give_way_m": give_way_m}})
        safety = build_safety_filter(config, [3, 4, 5], "barriers")
        controller = build_controller(config, 3, "pid")
        at = poses.copy()
        home[give_way_m] = None
        for k in range(int(30.0 / STEP_S)):
            if np.hypot(*(at[1, :2] - goals[1])) <= config.control.goal_tolerance_m:
                home[give_way_m] = k * STEP_S
                break
            v, w, _ = controller.step(at, goals, np.full(3, STEP_S))
            v[[0, 2]] = w[[0, 2]] = 0.0
            driving, yielding = np.array([False, True, False]), np.array([True, False, True])
            v, w, _ = safety(at, v, w, driving, k * STEP_S, yielding=yielding)
            at[:, 0] += v * np.cos(at[:, 2]) * STEP_S
            at[:, 1] += v * np.sin(at[:, 2]) * STEP_S
            at[:, 2] += w * STEP_S
        if give_way_m:
            aside = np.hypot(*(at[[0, 2], :2] - poses[[0, 2], :2]).T)
            assert aside.max() < 0.012 and aside.min() >= 0.0  # still within reach of their goals
    assert home[0.0] is None, "without stepping aside robot 4 never gets home"
    assert home[0.01] is not None and home[0.01] < 10.0, home


def test_a_bent_command_is_no_faster_than_the_wish_or_the_bent_speed():
    """The nearest safe point to a wish may lie far out on an edge of the safe set: in the
    swap's crowd, robots asked for 3 cm/s are sent up to five times that without the cap.
    With it, no steered point goes faster than its wish or ``bent_speed_m_s``, whichever is
    more (within the octagon round that circle: 8 % past it at most)."""
    ratio = {}
    for bent_speed in (1.0, 0.06):
        config = build_config("four_robots", safety={"barriers": {"bent_speed_m_s": bent_speed}})
        safety = build_safety_filter(config, list(range(1, 17)), "barriers")
        poses, goals = swap_circle(16, 0.3)
        ratio[bent_speed] = 0.0
        for k in range(int(40.0 / STEP_S)):
            wished_v, wished_w = go_to(poses, goals, 0.03)
            v, w, _ = safety(poses, wished_v, wished_w, np.ones(16, bool), k * STEP_S)
            wished = np.hypot(*safety._steered(poses, *safety._within_wheels(wished_v, wished_w)).T)
            sent = np.hypot(*safety._steered(poses, v, w).T)
            ratio[bent_speed] = max(ratio[bent_speed], float((sent / np.maximum(wished, 0.06)).max()))
            poses[:, 0] += v * np.cos(poses[:, 2]) * STEP_S
            poses[:, 1] += v * np.sin(poses[:, 2]) * STEP_S
            poses[:, 2] += w * STEP_S
    assert ratio[1.0] > 2.0, ratio  # uncapped, the crowd flings robots about
    assert ratio[0.06] <= 1 / math.cos(math.pi / 8) + 1e-9, ratio
