"""The scripted baseline for ``Navigate``: the project's own planner and controller.

At reset it plans a route on the episode's map (Informed RRT*, shortcut,
guard band of a robot radius plus a margin); then each step it runs the
inverse-kinematics controller along the route and turns (v, w) into the
environment's normalised action.
"""

from __future__ import annotations

import numpy as np

from envs.navigate import NavigateEnv
from stack.config.schema import ControlConfig
from stack.control.inverse_kinematics import IKSettings, InverseKinematics
from stack.control.route import RouteProgress
from stack.geometry import obstacle_outline
from stack.occupancy import build_map, robot_radius_m
from stack.planning.planner import plan_route
from stack.planning.result import PlanningError


class Expert:
    def __init__(self, env: NavigateEnv, margin_m: float = 0.02, gain: float = 3.0, seed: int = 0) -> None:
        self.env = env
        self.margin_m = margin_m
        self.seed = seed
        self.control = ControlConfig()
        self.ik = IKSettings()
        self.controller = InverseKinematics(gain=gain, offset_m=0.03, segment_m=self.ik.segment_m)

        self.progress: RouteProgress | None = None

    def plan(self) -> bool:
        """Plan this episode's route; False when there is none."""
        env = self.env
        config = env.config
        occupancy = build_map(
            [obstacle_outline(o) for o in config.scenario.obstacles],
            width_m=config.table.width_m,
            height_m=config.table.height_m,
            resolution_m=config.perception.grid_resolution_m,
            guard_m=robot_radius_m(config) + self.margin_m,
        )
        start = env.world.poses()[0, :2]
        try:
            result = plan_route(occupancy, start, env.goal, config.planner, seed=self.seed)
        except PlanningError:
            return False
        if not result.solved:
            return False
        self.controller = InverseKinematics(
            gain=self.controller.gain,
            offset_m=config.robot.control_offset_m,
            segment_m=self.ik.segment_m,
        )
        route = self.controller.prepare_route(result.route)
        self.progress = RouteProgress(route, self.control.waypoint_radius_m, env.goal_tolerance_m / 3)
        return True

    def act(self) -> np.ndarray:
        env = self.env
        pose = env.world.poses()[:1]
        if self.progress is None:
            return np.zeros(2, np.float32)
        point = self.controller.control_point(pose)[0]
        self.progress.advance(point)
        target = self.progress.target.reshape(1, 2)
        if self.progress.on_last:
            # the last stretch: steer the axle centre, not the offset point, onto the goal
            target = target + (point - pose[0, :2]).reshape(1, 2)
        v, w, _ = self.controller.step(pose, target, np.array([env.substeps * env.world.step_s]))
        action = np.array([v[0] / env.drive.max_speed_m_s, w[0] / env.max_w])
        peak = np.abs(action).max()
        return (action / peak if peak > 1 else action).astype(np.float32)


def success_rate(episodes: int = 100, seed: int = 0, **env_kwargs) -> tuple[float, list[dict]]:
    """Run the expert on seeded episodes; returns the fraction that reached the goal, and each episode."""
    env = NavigateEnv(**{"random_obstacles": 6, **env_kwargs})
    outcomes = []
    for k in range(episodes):
        env.reset(seed=seed + k)
        expert = Expert(env, seed=seed + k)
        planned = expert.plan()
        info = {"is_success": False, "contacts": 0}
        steps = 0
        while planned:
            _, _, terminated, truncated, info = env.step(expert.act())
            steps += 1
            if terminated or truncated:
                break
        outcomes.append(
            {
                "episode": seed + k,
                "planned": planned,
                "success": bool(info["is_success"]),
                "contacts": int(info["contacts"]),
                "steps": steps,
            }
        )
    return sum(o["success"] for o in outcomes) / episodes, outcomes
