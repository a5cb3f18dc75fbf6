"""A lab program: every robot turns towards its goal and drives there, slowing as it comes.

It knows nothing of the other robots: the lab's safety filter keeps them apart, and
``arena lab check`` reports how often it had to. Copy it and make it better.
"""

import math

SPEED_M_S = 0.05
TURN_GAIN = 2.0
STOP_M = 0.004

limits: dict[str, float] = {}


def setup(info):
    limits["turn"] = 0.5 * info.max_turn_rad_s
    print(f"driving robots {info.robot_ids} on a {info.table_m[0]} x {info.table_m[1]} m table")


def step(obs):
    commands = {}
    for robot_id, (x, y, heading) in obs.poses.items():
        goal = obs.goals.get(robot_id)
        if goal is None:
            continue
        dx, dy = goal[0] - x, goal[1] - y
        distance = math.hypot(dx, dy)
        if distance < STOP_M:
            continue  # left out: stopped
        error = math.atan2(dy, dx) - heading
        error = math.atan2(math.sin(error), math.cos(error))
        v = min(SPEED_M_S, distance) * max(math.cos(error), 0.0)
        w = max(-limits["turn"], min(limits["turn"], TURN_GAIN * error))
        commands[robot_id] = (v, w)
    return commands
