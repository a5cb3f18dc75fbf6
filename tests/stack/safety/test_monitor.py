"""Each monitor rule on constructed two-robot geometries: who stops, and how it ends."""

from __future__ import annotations

import math

import numpy as np

from stack.config import load_config
from stack.safety.holds import STALE_POSE
from stack.safety.monitor import FOLLOWING, FRONT_FRONT, SIDE, TOO_CLOSE, YIELD, CircleRules, CollisionMonitor

SAFETY = load_config().safety
CIRCLES = SAFETY.settings(CircleRules, "circle_rules")
RADIUS = 0.06 * math.sqrt(0.5)
ALL_SEEN = np.array([True, True])
BOTH_ACTIVE = np.array([True, True])
STILL = np.zeros(2)


def monitor(ids=(1, 2)):
    return CollisionMonitor(SAFETY, list(ids), RADIUS)


def update(m, poses, t=0.0, active=BOTH_ACTIVE):
    m(np.array(poses, dtype=float), STILL, STILL, active, t, seen=ALL_SEEN)
    return m


def reasons(m):
    return {rid: h.reason for rid, h in m.open.items()}


PERPENDICULAR = [[0.40, 0.50, 0.0], [0.47, 0.40, math.pi / 2]]
"""1 drives +x, 2 drives +y towards the point ahead of 1: only their front circles meet."""


def test_front_circles_meeting_stops_the_higher_id():
    m = update(monitor(), PERPENDICULAR)
    assert reasons(m) == {2: FRONT_FRONT}
    assert m.stop.tolist() == [False, True]
    assert m.open[2].by == (1,)
    # the same meeting with the ids the other way round stops the other robot
    m = update(monitor(ids=(2, 1)), PERPENDICULAR)
    assert reasons(m)[2] == FRONT_FRONT
    assert m.stop.tolist() == [True, False]  # 1 keeps the right of way (it may not drive into 2)


def test_the_follower_stops_whoever_has_the_lower_id():
    for leader, follower in ((1, 2), (2, 1)):
        m = monitor()
        poses = {leader: [0.60, 0.4, 0.0], follower: [0.50, 0.4, 0.0]}  # same heading, one behind
        update(m, [poses[1], poses[2]])
        assert reasons(m) == {follower: FOLLOWING}


def test_a_side_approach_stops_both_until_the_operator_decides():
    m = monitor()
    # 1 points at the middle of 2's flank: 1's front circle meets both of 2's circles
    update(m, [[0.40, 0.42, math.pi / 2], [0.40, 0.50, 0.0]])
    assert reasons(m) == {1: SIDE, 2: SIDE}
    # even apart again they wait (the side approach needs the operator)
    update(m, [[0.40, 0.20, math.pi / 2], [0.40, 0.50, 0.0]], t=1.0)
    assert set(reasons(m)) == {1, 2}
    m.override(1, 1.1)
    update(m, [[0.40, 0.20, math.pi / 2], [0.40, 0.50, 0.0]], t=1.2)
    assert reasons(m) == {}
    assert [h.ended_by for h in m.log] == ["override", "cleared"]


def test_holds_release_with_hysteresis():
    m = update(monitor(), PERPENDICULAR)
    front1 = np.array([0.40 + CIRCLES.front_offset_m, 0.50])
    front2_x = 0.47

    def robot2_with_front_gap(gap):
        """2 moved straight back until its front circle centre is ``gap`` from 1's."""
        dy = math.sqrt(gap**2 - (front2_x - front1[0]) ** 2)
        return [front2_x, front1[1] - dy - CIRCLES.front_offset_m, math.pi / 2]

    meet = 2 * CIRCLES.circle_radius_m
    update(m, [PERPENDICULAR[0], robot2_with_front_gap(meet + CIRCLES.release_margin_m / 2)], t=1.0)
    assert 2 in m.open  # apart, but not by the release margin yet
    update(m, [PERPENDICULAR[0], robot2_with_front_gap(meet + 2 * CIRCLES.release_margin_m)], t=2.0)
    assert m.open == {}
    [hold] = [h for h in m.log if h.robot_id == 2]
    assert hold.ended_by == "cleared" and hold.duration_s == 2.0


def test_a_robot_never_drives_on_into_one_right_ahead():
    # head-on in a corridor, 1 has right of way by the rules but 2 is in its lane
    gap = 2 * RADIUS + CIRCLES.min_gap_m / 2
    m = update(monitor(), [[0.40, 0.4, 0.0], [0.40 + gap, 0.4, math.pi]])
    assert reasons(m)[1] == TOO_CLOSE and reasons(m)[2] == FRONT_FRONT
    assert m.no_forward[0] and not m.stop[0]  # it may still turn away
    # beside it, out of its lane, it may drive
    m = update(monitor(), [[0.40, 0.4, 0.0], [0.40 + gap, 0.4 + 2.2 * RADIUS, math.pi]])
    assert 1 not in m.open


HEAD_ON_GAP = 2 * RADIUS + CIRCLES.min_gap_m / 2
HEAD_ON = [[0.40, 0.4, 0.0], [0.40 + HEAD_ON_GAP, 0.4, math.pi]]
"""1 drives +x, 2 drives -x, right in each other's lane."""


def held_head_on():
    """Two robots met head on and have waited as long as a replan takes."""
    m = monitor()
    update(m, HEAD_ON, t=0.0)
    update(m, HEAD_ON, t=CIRCLES.replan_after_s)
    return m


def test_a_robot_held_too_long_is_due_to_replan_lowest_id_first():
    m = monitor()
    gap, head_on = HEAD_ON_GAP, HEAD_ON
    update(m, head_on, t=0.0)
    assert m.due_for_replan(CIRCLES.replan_after_s - 0.1) == []
    update(m, head_on, t=CIRCLES.replan_after_s)
    assert m.due_for_replan(CIRCLES.replan_after_s) == [(1, (2,))]
    m.replanned(1, CIRCLES.replan_after_s)
    update(m, head_on, t=CIRCLES.replan_after_s + 0.1)
    # the replanned robot is free of the circle rules (the gap rule lets it only turn
    # while 2 is right ahead); the other stands still until it has passed
    assert reasons(m) == {1: TOO_CLOSE, 2: YIELD}
    assert m.stop.tolist() == [False, True]
    assert m.log[1].ended_by == "replanned" or m.log[0].ended_by == "replanned"
    assert 2 not in dict(m.due_for_replan(CIRCLES.replan_after_s + 10))  # a yielding robot does not replan
    # robot 1 goes round and away: robot 2 takes up its route again
    update(m, [[0.40 + gap / 2, 0.4 + 3 * gap, 0.0], head_on[1]], t=CIRCLES.replan_after_s + 5)
    assert reasons(m) == {}


def test_a_robot_passing_alongside_the_one_that_yields_is_not_held_for_a_side_approach():
    m = held_head_on()
    m.replanned(1, CIRCLES.replan_after_s)
    # robot 1 goes round: beside robot 2, its circles meet both of 2's (a side
    # approach, were robot 1 not passing round a robot that yields)
    alongside = [[0.40 + HEAD_ON_GAP, 0.4 + 1.65 * RADIUS, 0.0], HEAD_ON[1]]
    update(m, alongside, t=CIRCLES.replan_after_s + 2)
    assert reasons(m) == {2: YIELD}
    past = [[0.40 + HEAD_ON_GAP + 0.3, 0.4 + 1.65 * RADIUS, 0.0], HEAD_ON[1]]
    update(m, past, t=CIRCLES.replan_after_s + 6)
    assert reasons(m) == {}  # and no side approach is left latched between them


def test_a_yield_ends_when_the_pass_is_held_up_as_long_as_a_replan_takes():
    m = held_head_on()
    m.replanned(1, CIRCLES.replan_after_s)
    # robot 1 turned onto its detour but the gap rule still stops it: 2 stays right ahead
    stuck = [[0.40, 0.4, 0.3], HEAD_ON[1]]
    t = CIRCLES.replan_after_s + 0.1
    update(m, stuck, t=t)
    assert reasons(m) == {1: TOO_CLOSE, 2: YIELD}
    update(m, stuck, t=t + CIRCLES.replan_after_s - 0.05)
    assert m.open[2].reason == YIELD
    update(m, stuck, t=t + CIRCLES.replan_after_s + 0.05)
    assert m.open[2].reason != YIELD
    assert m.log[-2].robot_id == 2 and m.log[-2].ended_by == "cleared"


def test_a_robot_that_found_no_way_round_lets_the_next_of_its_group_replan():
    m = held_head_on()
    assert [rid for rid, _ in m.due_for_replan(CIRCLES.replan_after_s)] == [1]
    assert [rid for rid, _ in m.due_for_replan(CIRCLES.replan_after_s, cooling={1})] == [2]


def test_parked_robots_are_not_held_and_unseen_ones_are():
    m = monitor()
    m(np.array(PERPENDICULAR), STILL, STILL, np.array([False, True]), 0.0, seen=np.array([True, False]))
    assert reasons(m) == {2: STALE_POSE}


def test_a_robot_the_camera_lost_still_blocks_the_lane_where_it_was_last_seen():
    # 2 stands in 1's lane; then its marker is hidden: 1 must still not drive into it
    m = monitor()
    poses = np.array(HEAD_ON)
    m(poses, np.array([0.04, 0.0]), STILL, BOTH_ACTIVE, 0.0, seen=ALL_SEEN)
    blind = np.array([True, False])
    v, _, _ = m(poses, np.array([0.04, 0.0]), STILL, BOTH_ACTIVE, 0.1, seen=blind)
    assert reasons(m) == {1: TOO_CLOSE, 2: STALE_POSE}
    assert v[0] <= 0.0


def test_a_blind_robot_counts_as_far_as_it_may_have_driven_on():
    # 2 crossed 1's lane at 40 mm/s when it went unseen: its last pose is out of 1's reach,
    # the distance it may have covered since brings it within
    from stack.safety.monitor import STOP_LAG_S

    drift = 0.04 * (SAFETY.pose_timeout_s + STOP_LAG_S)
    gap = 2 * RADIUS + CIRCLES.min_gap_m + drift / 2
    poses = np.array([[0.40, 0.4, 0.0], [0.40 + gap, 0.4, math.pi / 2]])
    seen_m = monitor()
    seen_m(poses, STILL, np.zeros(2), BOTH_ACTIVE, 0.0, seen=ALL_SEEN)
    assert 1 not in seen_m.open, "seen where it is, 2 is beyond the gap rule's reach"
    m = monitor()
    for t in (0.0, 0.033):  # the speed 2 was let through while seen
        m(poses, np.array([0.0, 0.04]), STILL, BOTH_ACTIVE, t, seen=ALL_SEEN)
    m(poses, np.array([0.04, 0.04]), STILL, BOTH_ACTIVE, 0.1, seen=np.array([True, False]))
    assert reasons(m)[1] == TOO_CLOSE
