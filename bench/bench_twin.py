"""Twin speed: physics steps per second, render time per frame, drive real-time factor.

python bench/bench_twin.py
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from common import median_seconds, report  # noqa: E402

from arena.cli import main as main_cli  # noqa: E402
from stack.config import config_from_dict, load_config  # noqa: E402
from twin.backend import TwinBackend  # noqa: E402
from twin.drive import WanderPattern, drive_open_loop  # noqa: E402
from twin.physics import TwinWorld  # noqa: E402
from twin.renderer import SyntheticCamera  # noqa: E402
from twin.settings import twin_settings  # noqa: E402


def fleet_config(n: int, step_s: float):
    """n robots on a grid 0.1 m apart, no obstacles."""
    base = load_config("four_robots").model_dump(mode="json")
    base["scenario"]["obstacles"] = []
    base["scenario"]["robots"] = [
        {
            "id": k + 1,
            "start_xy_m": [0.12 + 0.1 * (k % 10), 0.14 + 0.11 * (k // 10)],
            "start_heading_deg": 0.0,
        }
        for k in range(n)
    ]
    base["robot"]["firmware_watchdog_s"] = 1e6
    base["backend"]["twin"]["physics"]["step_s"] = step_s
    return config_from_dict(base, source=f"<{n} robots>")


def scenario_config(step_s: float):
    base = load_config("four_robots").model_dump(mode="json")
    base["backend"]["twin"]["physics"]["step_s"] = step_s
    return config_from_dict(base, source="<four_robots>")


def physics(config, spin: bool, duration_s: float = 10.0) -> tuple[float, float, int]:
    """Steps per second and real-time factor of TwinWorld.step with commands at 30 Hz.

    spin: every robot turns in place at its own rate (a grid that never collides);
    otherwise the robots wander (seeded) and touch whatever they meet.
    """
    rng = np.random.default_rng(0)
    ids = [r.id for r in config.scenario.robots]
    pattern = WanderPattern.seeded(ids, config.robot.max_wheel_rpm, rng)
    rates = rng.uniform(20, 80, len(ids))
    per_command = round(1 / 30 / twin_settings(config).physics.step_s)
    rounds = round(duration_s * 30)
    contacts = 0

    def run():
        nonlocal contacts
        world = TwinWorld(config)
        for _k in range(rounds):
            if spin:
                for rid, rate in zip(ids, rates, strict=True):
                    world.command_wheels(rid, -rate, rate)
            else:
                for c in pattern.commands(world.time_s):
                    world.command_wheels(c.robot_id, c.left_rpm, c.right_rpm)
            world.step(per_command)
        contacts = len(world.contacts)

    seconds = median_seconds(run, repeats=5)
    steps = rounds * per_command
    return steps / seconds, duration_s / seconds, contacts


def render(effects: dict, moving: bool = True, profile: str | None = None) -> float:
    """ms per frame for four robots driving (each frame a new pose for every robot: all are
    drawn again) or standing still (the camera's kept canvas draws nothing anew)."""
    base = load_config("four_robots", profile=profile).model_dump(mode="json")
    base["backend"]["twin"]["effects"].update(effects)
    camera_updates = effects.pop("camera", None)
    if camera_updates:
        base["camera"].update(camera_updates)
        base["backend"]["twin"]["effects"].pop("camera")
    config = config_from_dict(base)
    ids = [r.id for r in config.scenario.robots]
    camera = SyntheticCamera(config, ids, np.random.default_rng(0))
    start = np.array([[*r.start_xy_m, 0.3] for r in config.scenario.robots])
    velocities = np.tile([0.2, 0.05, 1.0], (len(ids), 1))
    frames = 200
    steps = np.arange(frames)[:, None, None] / 30.0 if moving else np.zeros((frames, 1, 1))
    poses = start[None] + steps * 0.05 * velocities[None]  # 10 mm/s and 3 deg/s: a few px a frame

    def run() -> None:
        for p in poses:  # each frame dropped before the next, as the loop does
            camera.render(p, velocities)

    return median_seconds(run, repeats=5) / frames * 1e3


def drive(duration_s: float = 20.0) -> float:
    def once():
        config = load_config("four_robots")
        backend = TwinBackend(config, seed=0)
        ids = [int(i) for i in backend.world.ids]
        pattern = WanderPattern.seeded(ids, config.robot.max_wheel_rpm, np.random.default_rng(0))
        return drive_open_loop(backend, pattern, duration_s)

    results = [once() for _ in range(3)]
    return float(np.median([r.real_time_factor for r in results]))


def drive_command(duration_s: float = 20.0) -> float:
    with tempfile.TemporaryDirectory() as folder:
        started = time.perf_counter()
        main_cli(["twin", "drive", "--duration", str(duration_s), "--out", folder, "--no-progress"])
        return duration_s / (time.perf_counter() - started)


def main() -> None:
    started = time.perf_counter()
    rows = []
    for step_s, label in ((1 / 240, "1/240 s (default)"), (1 / 120, "1/120 s")):
        for name, config, spin in (
            ("4 robots, four_robots scenario, wandering", scenario_config(step_s), False),
            ("50 robots, grid, turning in place", fleet_config(50, step_s), True),
        ):
            steps_per_s, rtf, contacts = physics(config, spin)
            rows.append(
                (
                    f"{name}, step {label}",
                    f"{steps_per_s:,.0f} steps/s = {rtf:,.0f}x real time ({contacts} contacts)",
                )
            )
    report("physics: TwinWorld.step, commands at 30 Hz, 10 s simulated (median of 5)", rows)

    cases = {
        "clean": {},
        "noise 4 + blur 1 px": {"noise_std": 4.0, "blur_sigma_px": 1.0},
        "noise + blur + motion blur + falloff": {
            "noise_std": 4.0,
            "blur_sigma_px": 1.0,
            "motion_blur": True,
            "lighting_falloff": 0.3,
        },
        "all of that + lens distortion": {
            "noise_std": 4.0,
            "blur_sigma_px": 1.0,
            "motion_blur": True,
            "lighting_falloff": 0.3,
            "camera": {"k1": -0.05},
        },
    }
    rows = [(f"{name}, moving", f"{render(dict(effects)):.3f} ms/frame") for name, effects in cases.items()]
    rows.insert(1, ("clean, standing still", f"{render({}, moving=False):.3f} ms/frame"))
    for effects, label in (({}, "all of it"), ({"jpeg_quality": None}, "all but the MJPEG compression")):
        rows.append(
            (
                f"the webcam profile (C920-class lens, noise, blur, falloff, motion blur, MJPEG): {label}",
                f"{render(effects, profile='webcam'):.3f} ms/frame",
            )
        )
    report("render 1280x720, four robots (median of 5 x 200 frames)", rows)
    report(
        "arena twin drive, four robots, 20 s simulated",
        [
            ("drive loop (camera + radio + physics), median of 3", f"{drive():.1f}x real time"),
            ("whole command with recording and snapshots", f"{drive_command():.1f}x real time"),
        ],
    )
    print(f"\n(total {time.perf_counter() - started:.1f} s)")


if __name__ == "__main__":
    main()
