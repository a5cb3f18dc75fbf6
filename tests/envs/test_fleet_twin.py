"""FleetNavigate's compiled step against the pymunk twin: the same wheel commands on both."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from envs.fleet.parallel import FleetParallelEnv
from envs.navigate import NavigateEnv
from stack.config import CONFIG_DIR, config_from_dict
from twin.physics import TwinWorld


def scenario(folder: Path, name: str, robots: list[tuple[float, float, float]], obstacles: str = "") -> str:
    """A scenario file of robots at (x, y, heading [deg]), each with a goal far away."""
    text = f'include = "{(CONFIG_DIR / "arena.toml").as_posix()}"\n'
    for k, (x, y, heading) in enumerate(robots):
        text += (
            f"[[scenario.robots]]\nid = {k + 1}\nstart_xy_m = [{x}, {y}]\n"
            f"start_heading_deg = {heading}\ngoal_xy_m = [0.6, 0.79]\n"
        )
    path = folder / f"{name}.toml"
    path.write_text(text + obstacles)
    return str(path)


def twin_of(name: str) -> TwinWorld:
    tree = NavigateEnv._load(name).model_dump(mode="json")
    tree["robot"]["firmware_watchdog_s"] = 1e9  # one command per step, never stale
    return TwinWorld(config_from_dict(tree, source="<test>"))


def drive_both(name: str, wheels, seconds: float):
    """Both engines driven by ``wheels(t, n)`` ((n, 2) fractions of the top wheel speed) for
    ``seconds``; each step's largest position [m] and heading [rad] difference, and each robot's
    first contact step on either (None where it has none)."""
    twin = twin_of(name)
    fleet = FleetParallelEnv(
        layout=name, safety=None, action="wheels", end_on_contact=False, time_limit_s=1e3
    )
    fleet.reset(seed=0)
    n, dt = fleet.n, fleet.model.step_s
    worst_m = worst_rad = 0.0
    fleet_first: dict[int, int] = {}
    for k in range(int(round(seconds / dt))):
        command = wheels(k * dt, n)
        twin.command_fleet(command[:, 0] * 150.0, command[:, 1] * 150.0)
        twin.step(fleet.model.substeps)
        fleet.step({agent: command[i] for i, agent in enumerate(fleet.possible_agents)})
        for r in np.flatnonzero(fleet.engine._out.new_contacts):
            fleet_first.setdefault(int(r) + 1, k)
        a, b = twin.poses(), fleet.poses
        worst_m = max(worst_m, float(np.hypot(*(a[:, :2] - b[:, :2]).T).max()))
        worst_rad = max(worst_rad, float(np.abs((a[:, 2] - b[:, 2] + np.pi) % (2 * np.pi) - np.pi).max()))
    twin_first: dict[int, tuple[int, str]] = {}
    for contact in twin.contacts.contacts:
        step = int(contact.start_s / dt + 1e-9)
        twin_first.setdefault(contact.robot_id, (step, contact.other.kind))
        if contact.other.kind == "robot":
            twin_first.setdefault(contact.other.index, (step, "robot"))
    return worst_m, worst_rad, fleet_first, twin_first


def loops(t: float, n: int) -> np.ndarray:
    """Each robot drives loops of about 5 cm radius, its wheels swinging on its own period."""
    k = np.arange(n)
    swing = 0.08 * np.sin(2 * math.pi * t / (1.0 + 0.4 * k) + 1.3 * k)
    return np.column_stack([0.1 + swing, 0.35 - swing])


def straight(t: float, n: int) -> np.ndarray:
    return np.full((n, 2), 0.6)


def test_free_tracks_agree_with_the_twin_within_2_mm_and_1_degree_over_10_s(tmp_path):
    name = scenario(
        tmp_path, "open", [(0.3, 0.25, 0.0), (0.9, 0.25, 90.0), (0.3, 0.55, -45.0), (0.9, 0.55, 180.0)]
    )
    worst_m, worst_rad, fleet_first, twin_first = drive_both(name, loops, 10.0)
    assert twin_first == {} and fleet_first == {}  # no contact on either: the tracks are free
    assert worst_m < 0.002
    assert math.degrees(worst_rad) < 1.0
    assert worst_m < 1e-6, f"{worst_m * 1e3:.4f} mm: the free step is the twin's own, to rounding"


@pytest.mark.parametrize(
    ("robots", "obstacles", "kind"),
    [
        ([(0.4, 0.4, 0.0), (0.8, 0.4, 180.0)], "", "robot"),
        ([(0.4, 0.2, -90.0)], "", "wall"),
        (
            [(0.3, 0.4, 0.0)],
            '[[scenario.obstacles]]\nkind = "polygon"\npoints_m = [[0.82, 0.30], [0.90, 0.30], '
            "[0.90, 0.34], [0.86, 0.34], [0.86, 0.50], [0.82, 0.50]]\n",
            "obstacle",
        ),
        (
            [(0.3, 0.4, 10.0)],
            '[[scenario.obstacles]]\nkind = "circle"\ncenter_m = [0.7, 0.45]\nradius_m = 0.05\n',
            "obstacle",
        ),
    ],
)
def test_a_contact_on_the_twin_is_one_on_the_fleet_on_the_same_step(tmp_path, robots, obstacles, kind):
    name = scenario(tmp_path, "meet", robots, obstacles)
    worst_m, _, fleet_first, twin_first = drive_both(name, straight, 4.0)
    assert set(twin_first) == set(fleet_first) == set(range(1, len(robots) + 1))
    for robot, (step, what) in twin_first.items():
        assert what == kind
        assert abs(fleet_first[robot] - step) <= 1, (robot, fleet_first[robot], step)
