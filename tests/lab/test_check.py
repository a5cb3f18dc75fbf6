"""``arena lab check``: a program over seeded episodes on the twin, judged on its ground truth;
a program that fails ends its own episode with the robots stopped, and the next one runs."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from lab.check import CheckReport, check_program
from lab.confinement import Limits
from lab.episode import run_episode
from stack.config import CONFIG_DIR, load_config

EXAMPLE = Path(__file__).parents[2] / "lab" / "examples" / "go_to_goal.py"
HEAD_ON = f"""
include = "{(CONFIG_DIR / "arena.toml").as_posix()}"

[scenario]
name = "head_on"

[[scenario.robots]]
id = 1
start_xy_m = [0.30, 0.40]
start_heading_deg = 0.0
goal_xy_m = [0.90, 0.402]

[[scenario.robots]]
id = 2
start_xy_m = [0.90, 0.402]
start_heading_deg = 180.0
goal_xy_m = [0.30, 0.40]
"""


def head_on(tmp_path: Path) -> str:
    path = tmp_path / "head_on.toml"
    path.write_text(HEAD_ON)
    return str(path)


def check_head_on(tmp_path: Path, program: Path, duration_s: float, **options: str) -> CheckReport:
    """One truth-fed episode of the head-on scenario, its files under ``tmp_path / "out"``."""
    return check_program(
        program,
        head_on(tmp_path),
        episodes=1,
        faults="none",
        seed=0,
        out=tmp_path / "out",
        duration_s=duration_s,
        feedback="truth",
        **options,
    )


def test_the_example_drives_two_robots_past_each_other_through_the_barriers(tmp_path):
    report = check_head_on(tmp_path, EXAMPLE, 40.0)
    verdict = report.as_json()
    assert verdict["passed"] and verdict["contacts"] == 0, verdict["violations"]
    assert verdict["robots_home"] == 2
    assert 0.0 < verdict["safety"]["changed_share"] < 1.0  # it had to bend some commands, not all
    assert verdict["steps"] > 100 and verdict["step_ms"]["max"] < verdict["step_ms"]["budget"]
    assert "driving robots (1, 2)" in (tmp_path / "out" / "episode-0" / "output.txt").read_text()


def test_without_a_filter_between_robots_the_same_program_collides_and_fails(tmp_path):
    report = check_head_on(tmp_path, EXAMPLE, 20.0, safety="watchdogs")
    assert not report.passed and report.contacts > 0
    assert report.violations()[0]["kind"] == "contact"
    assert report.violations()[0]["message"].startswith(
        ("robot 1 touched robot 2", "robot 2 touched robot 1")
    )


def test_a_program_that_fails_mid_run_stops_the_robots_and_the_next_episode_starts_afresh(tmp_path):
    program = tmp_path / "late.py"
    program.write_text(
        "steps = []\n"
        "def step(obs):\n"
        "    steps.append(obs.t_s)\n"
        "    if len(steps) == 90:\n"
        "        raise RuntimeError(f'gave up after {len(steps)} steps')\n"
        "    return {1: (0.1, 0.0), 2: (0.1, 0.0)}\n"
    )
    config = load_config(head_on(tmp_path))
    for seed in (0, 1):  # a fresh process each time: its count starts again
        episode = run_episode(program, config, seed, tmp_path / f"e{seed}", duration_s=20.0, feedback="truth")
        assert episode.failure is not None and episode.failure["kind"] == "exception"
        assert "gave up after 90 steps" in episode.failure["message"]
        assert 2.9 < episode.failure["t_s"] < 3.1 and episode.steps == 89
        assert 'late.py", line 5, in step' in episode.failure["traceback"]


def test_commands_past_the_wheels_are_clipped_and_warned_about(tmp_path):
    """Robot 1 asks for 5 m/s; robot 2 for its top speed and its top turn at once, each
    within its own limit, past the wheels together: the warning says why."""
    program = tmp_path / "fast.py"
    program.write_text(
        "def setup(info):\n"
        "    global top\n"
        "    top = (info.max_speed_m_s, info.max_turn_rad_s)\n"
        "def step(obs):\n"
        "    return {1: (5.0, 0.0), 2: top}\n"
    )
    report = check_head_on(tmp_path, program, 2.0)
    warning = report.warnings()[0]
    episode = report.runs[0]
    assert warning.startswith(f"commands past the wheels' limits on {episode.clipped_steps} robot-steps")
    assert f"scaled to the limit; on {episode.together_clipped_steps} of them speed and turn" in warning
    assert "|v| / max_speed_m_s + |w| / max_turn_rad_s is at most 1" in warning
    assert episode.together_clipped_steps * 2 == episode.clipped_steps > 0  # robot 2's, every step
    assert episode.worst_clip_ratio > 10


def test_a_command_within_each_limit_alone_is_told_apart_from_one_past_either():
    from lab.commands import CommandCheck

    check = CommandCheck([1, 2], wheel_speed_m_s=0.2, half_base_m=0.025)  # max turn 8 rad/s
    v, w = check([[1, [0.2, 8.0]], [2, [0.1, 4.0]]])  # 2x the wheels; exactly at them
    assert v.tolist() == pytest.approx([0.1, 0.1]) and w.tolist() == pytest.approx([4.0, 4.0])
    assert (check.clipping.robot_steps, check.clipping.together_steps) == (1, 1)
    check([[1, [0.3, 0.0]], [2, [0.0, -9.0]]])  # each past its own limit
    assert (check.clipping.robot_steps, check.clipping.together_steps) == (3, 1)
    assert check.clipping.worst_ratio == pytest.approx(2.0)


def test_the_cli_prints_a_json_verdict_and_exits_1_on_failure(tmp_path):
    program = tmp_path / "nan.py"
    program.write_text("def step(obs):\n    return {2: (float('inf'), 0.0)}\n")
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "arena.cli",
            "lab",
            "check",
            str(program),
            head_on(tmp_path),
            "--episodes",
            "2",
            "--feedback",
            "truth",
            "--duration",
            "5",
            "--json",
            "--out",
            str(tmp_path / "o"),
        ],
        capture_output=True,
        text=True,
        timeout=240,
    )
    assert result.returncode == 1, result.stderr
    verdict = json.loads(result.stdout)
    assert {"passed", "episodes", "contacts", "violations", "warnings", "errors"} <= set(verdict)
    assert verdict["passed"] is False and verdict["episodes"] == 2
    assert [v["kind"] for v in verdict["violations"]] == ["non_finite", "non_finite"]
    assert "robot 2's command is (inf, 0.0): not finite" in verdict["violations"][0]["message"]
    assert json.loads((tmp_path / "o" / "check.json").read_text())["passed"] is False
    assert verdict["program"] == "nan.py"  # its name: where it lies is this machine's business


def test_a_missing_program_is_one_line_and_with_json_an_object_on_stdout(tmp_path):
    result = subprocess.run(
        [sys.executable, "-m", "arena.cli", "lab", "check", str(tmp_path / "nope.py"), "--json"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 2 and "nope.py: no such program file" in result.stderr
    assert json.loads(result.stdout) == {"error": f"{tmp_path / 'nope.py'}: no such program file"}


def test_a_pass_with_robots_short_of_home_says_so(tmp_path):
    from arena.commands.lab import describe

    program = tmp_path / "still.py"
    program.write_text("def step(obs):\n    return {}\n")
    report = check_head_on(tmp_path, program, 2.0)
    assert report.passed
    assert report.warnings()[0] == (
        "0 of 2 robots reached their goals: a pass says the program kept the contract and the "
        "robots safe, not that it brought them home"
    )
    text = describe(report.as_json(), tmp_path / "out")
    assert "PASSED: 0 of 2 robots home" in text and "warning: 0 of 2 robots reached their goals" in text


def test_robots_are_stopped_when_a_program_dies_mid_run(tmp_path):
    program = tmp_path / "dies.py"
    program.write_text(
        "import os\nn = [0]\ndef step(obs):\n    n[0] += 1\n    if n[0] == 60:\n        os._exit(1)\n"
        "    return {1: (0.1, 0.0), 2: (0.1, 0.0)}\n"
    )
    config = load_config(head_on(tmp_path))
    episode = run_episode(
        program, config, 0, tmp_path / "e", duration_s=10.0, feedback="truth", limits=Limits(step_s=1.0)
    )
    assert episode.failure["kind"] == "crashed" and "exited (code 1)" in episode.failure["message"]
    assert episode.moving_at_end == []  # driving at 0.1 m/s when it died; every wheel stopped since


def test_a_program_has_no_heading_setpoint_its_heading_errors_are_nan():
    """What a plot and a run's figures leave out for a program, rather than show zeros."""
    import numpy as np

    from lab.commands import CommandCheck
    from lab.pilot import ProgramPilot

    class Process:
        steps = 0

        def step(self, obs: dict) -> list:
            return [[1, [0.1, 0.0]]]

    pilot = ProgramPilot(Process(), [1, 2], {1: (1.0, 0.5), 2: None}, CommandCheck([1, 2], 0.2, 0.025))
    v, w, heading_error = pilot.step(np.zeros((2, 3)), np.zeros((2, 2)), np.full(2, 1 / 30))
    assert v.tolist() == [0.1, 0.0] and w.tolist() == [0.0, 0.0]
    assert np.isnan(heading_error).all() and heading_error.shape == (2,)
