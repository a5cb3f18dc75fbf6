"""``arena plan`` on a map image and on a scenario; bad input gives exit status 2."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from arena.cli import main


@pytest.fixture
def wall_map(tmp_path):
    """600 x 400 px over the table (2 mm per pixel): a wall across the middle with a gap at the top."""
    image = np.full((400, 600), 255, np.uint8)
    image[100:, 295:305] = 0  # rows 100..399 are y 0..0.6 m: the gap is y > 0.6 m
    path = tmp_path / "wall.png"
    cv2.imwrite(str(path), image)
    return path


def test_a_map_image_route_goes_round_the_wall(wall_map, tmp_path, capsys):
    out = tmp_path / "route.png"
    code = main(
        [
            "plan",
            "--map",
            str(wall_map),
            "--start",
            "0.2,0.2",
            "--goal",
            "1.0,0.2",
            "--json",
            "--image",
            str(out),
        ]
    )
    assert code == 0
    result = json.loads(capsys.readouterr().out)
    assert result["solved"] is True
    path = np.array(result["path"])
    assert path[0] == pytest.approx([0.2, 0.2]) and path[-1] == pytest.approx([1.0, 0.2])
    assert path[:, 1].max() > 0.6 + 0.04  # over the wall's end, clear of the guard band
    assert set(result) >= {"solved", "path", "cost", "iterations", "time_s", "first_solution_s"}
    assert cv2.imread(str(out)).shape == (800, 1200, 3)


def test_a_scenario_plan_prints_a_summary(capsys):
    assert main(["plan", "--scenario", "concave_rooms", "--planner", "rrtstar", "--nodes", "800"]) == 0
    assert "rrtstar: solved; cost" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv, message",
    [
        (
            ["--map", "nowhere.png", "--start", "0.2,0.2", "--goal", "1,0.2"],
            "--map nowhere.png: no such file",
        ),
        (["--scenario", "maze", "--start", "0.30,0.30"], "start (0.300, 0.300) m is inside an obstacle"),
        (["--scenario", "maze", "--goal", "1.5,0.2"], "goal (1.500, 0.200) m is off the 1.2 x 0.8 m table"),
        (["--scenario", "maze", "--robot", "7"], "--robot 7: the scenario has robots [1]"),
    ],
)
def test_bad_input_is_one_line_and_exit_status_2(argv, message, capsys):
    assert main(["plan", *argv]) == 2
    assert message in capsys.readouterr().err


def test_a_malformed_point_is_refused_by_the_parser(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["plan", "--scenario", "maze", "--start", "0.2;0.2"])
    assert exit_info.value.code == 2
    assert "expected X,Y in metres, got '0.2;0.2'" in capsys.readouterr().err


def test_a_fresh_process_plans_for_its_whole_budget():
    """Loading the compiled planner is not planning time: a new process with a small budget
    still grows its tree past the first chunk and solves the maze (the benchmark measures
    how fast; this only catches a budget eaten by loading)."""
    import json
    import subprocess
    import sys

    def fresh(budget_s: str) -> dict:
        command = [sys.executable, "-m", "arena.cli", "plan", "--scenario", "maze", "--time-limit", budget_s]
        result = subprocess.run([*command, "--json"], capture_output=True, text=True)
        assert result.returncode in (0, 1), result.stderr
        return json.loads(result.stdout)

    assert fresh("0.1")["solved"]
    # loading alone took longer than this budget: every try stopped after the first chunk (32
    # iterations). A machine busy elsewhere may give a process no core for 5 ms; not three times
    assert any(fresh("0.005")["iterations"] > 32 for _ in range(3))


@pytest.mark.parametrize(
    ("argv", "why"),
    [
        (["--margin=-1"], "expected a margin from 0 to 0.5 m, got -1 (a negative one would let routes touch"),
        (["--nodes", "1000000000"], "expected from 2 to 200,000 nodes, got 1000000000"),
        (["--time-limit", "nan"], "expected a finite number, got nan"),
        (["--epsilon", "inf"], "expected a finite number, got inf"),
    ],
)
def test_out_of_range_numbers_are_refused_before_any_work(argv, why, capsys):
    with pytest.raises(SystemExit) as exit:
        main(["plan", "--scenario", "maze", *argv])
    assert exit.value.code == 2 and why in capsys.readouterr().err


@pytest.mark.parametrize(
    ("argv", "why"),
    [
        (["--time-limit", "5000"], "arena: error: --time-limit: Input should be less than or equal to 3600"),
        (["--radius", "3"], "arena: error: --radius: Input should be less than or equal to 2"),
    ],
)
def test_options_are_checked_as_the_config_s_own_values_are(argv, why, capsys):
    assert main(["plan", "--scenario", "maze", *argv]) == 2
    assert capsys.readouterr().err.strip().startswith(why)
