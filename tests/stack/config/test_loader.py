"""Config loading: includes, overrides, and one clear line for each kind of mistake."""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

import numpy as np
import pytest

from stack.config import CONFIG_DIR, SCENARIO_DIR, ConfigError, load_config
from twin.settings import twin_settings

BASE = (CONFIG_DIR / "arena.toml").as_posix()


def write(tmp_path: Path, name: str, body: str) -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(body))
    return path


def scenario(tmp_path: Path, body: str, name: str = "s.toml") -> Path:
    return write(tmp_path, name, f'include = "{BASE}"\n' + textwrap.dedent(body))


@pytest.mark.parametrize("name", ["four_robots", "maze", "geometric", "concave_rooms"])
def test_every_shipped_scenario_loads(name):
    config = load_config(name)
    assert config.scenario.name == name
    assert config.scenario.robots and config.scenario.obstacles
    assert all(r.goal_xy_m is not None for r in config.scenario.robots)


def test_the_default_scenario_has_four_robots_with_ids_one_to_four():
    config = load_config()
    assert [r.id for r in config.scenario.robots] == [1, 2, 3, 4]
    assert config.table.width_m == 1.2 and config.camera.width_px == 1280


def test_an_antipodal_table_places_each_robot_facing_the_centre_and_sends_it_across():
    robots = load_config("antipodal_50").scenario.robots
    assert [r.id for r in robots] == list(range(1, 51))
    centre = np.array([1.6, 1.0])
    for k, robot in enumerate(robots):
        start = np.array(robot.start_xy_m)
        angle = 2 * math.pi * k / 50
        np.testing.assert_allclose(
            start, centre + 0.93 * np.array([math.cos(angle), math.sin(angle)]), atol=1e-4
        )
        np.testing.assert_allclose(np.array(robot.goal_xy_m), 2 * centre - start, atol=1e-4)
        facing = np.radians(robot.start_heading_deg)
        towards = centre - start
        assert np.cos(facing) * towards[0] + np.sin(facing) * towards[1] == pytest.approx(0.93, abs=1e-4)


def test_a_scenario_overrides_its_base_key_by_key(tmp_path):
    path = scenario(
        tmp_path,
        """
        [camera]
        fps = 60.0
        [backend.twin.effects]
        noise_std = 3.0
        """,
    )
    config = load_config(path)
    assert config.camera.fps == 60.0 and config.camera.width_px == 1280
    assert (
        twin_settings(config).effects.noise_std == 3.0 and twin_settings(config).effects.blur_sigma_px == 0.0
    )


def test_a_scenario_can_build_on_another_scenario(tmp_path):
    path = write(
        tmp_path,
        "noisy_maze.toml",
        f"""
        include = "{(SCENARIO_DIR / "maze.toml").as_posix()}"
        [backend.twin.effects]
        noise_std = 6.0
        [scenario]
        name = "noisy_maze"
        """,
    )
    config = load_config(path)
    assert config.scenario.name == "noisy_maze"
    assert len(config.scenario.obstacles) == len(load_config("maze").scenario.obstacles)
    assert twin_settings(config).effects.noise_std == 6.0


@pytest.mark.parametrize(
    "body, message",
    [
        ("[camera]\nfsp = 30.0\n", r"s\.toml: camera\.fsp: unknown key"),
        ('[camera]\nfps = "fast"\n', r"s\.toml: camera\.fps: Input should be a valid number, got 'fast'"),
        (
            "[robot]\nwheel_radius_m = -0.016\n",
            r"s\.toml: robot\.wheel_radius_m: Input should be greater than 0",
        ),
        ("[table]\nwidth_m = 0\n", r"s\.toml: table\.width_m: Input should be greater than 0"),
        (
            "[robot.battery]\nfull_v = 3.5\n",
            r"s\.toml: robot\.battery\.full_v: expected more than empty_v = 3\.6 V, got 3\.5 V",
        ),
        (
            """
            [[scenario.robots]]
            id = 1
            start_xy_m = [0.2, 0.2]
            [[scenario.robots]]
            id = 1
            start_xy_m = [0.6, 0.6]
            """,
            r"s\.toml: scenario\.robots\[1\]\.id: robot id 1 is used twice \(also robots\[0\]\)",
        ),
        (
            """
            [[scenario.obstacles]]
            kind = "circle"
            center_m = [1.15, 0.4]
            radius_m = 0.1
            """,
            r"s\.toml: scenario\.obstacles\[0\]: obstacle reaches off the table: spans x 1\.050\.\.1\.250 m",
        ),
        (
            """
            [[scenario.obstacles]]
            kind = "rect"
            center_m = [0.5, 0.4]
            """,
            r"s\.toml: scenario\.obstacles\[0\]\.size_m: required key is missing",
        ),
        (
            """
            [[scenario.obstacles]]
            kind = "blob"
            """,
            r"s\.toml: scenario\.obstacles\[0\]: Input tag 'blob' found using 'kind' does not match",
        ),
        (
            """
            [[scenario.obstacles]]
            kind = "polygon"
            points_m = [[0.2, 0.2], [0.4, 0.4], [0.4, 0.2], [0.2, 0.4]]
            """,
            r"s\.toml: scenario\.obstacles\[0\]\.points_m: expected a polygon whose edges do not cross",
        ),
        (
            """
            [[scenario.robots]]
            id = 2
            start_xy_m = [0.5, 0.4]
            [[scenario.obstacles]]
            kind = "circle"
            center_m = [0.5, 0.4]
            radius_m = 0.05
            """,
            r"s\.toml: scenario\.robots\[0\]\.start_xy_m: the robot's body overlaps obstacles\[0\]",
        ),
        (
            """
            [[scenario.robots]]
            id = 2
            start_xy_m = [1.5, 0.4]
            """,
            r"scenario\.robots\[0\]\.start_xy_m: expected a point on the 1\.2 x 0\.8 m table, "
            r"got \(1\.5, 0\.4\)",
        ),
        (
            "[[scenario.robots]]\nid = 100\nstart_xy_m = [0.5, 0.4]\n",
            r"robot id 100 is a reference marker id",
        ),
        (
            """
            [[scenario.robots]]
            id = 2
            start_xy_m = [0.5, 0.4]
            [scenario.antipodal]
            robots = 4
            radius_m = 0.2
            centre_xy_m = [0.6, 0.4]
            """,
            r"s\.toml: scenario: give scenario\.robots or scenario\.antipodal, not both",
        ),
        (
            "[scenario.antipodal]\nrobots = 4\ncentre_xy_m = [0.6, 0.4]\n",
            r"s\.toml: scenario\.antipodal\.radius_m: required key is missing",
        ),
    ],
    ids=[
        "unknown-key",
        "wrong-type",
        "negative-size",
        "zero-size",
        "battery-range",
        "duplicate-id",
        "obstacle-off-table",
        "missing-key",
        "unknown-obstacle-kind",
        "self-crossing-polygon",
        "start-in-obstacle",
        "start-off-table",
        "reference-id",
        "robots-and-antipodal",
        "antipodal-without-radius",
    ],
)
def test_each_mistake_gives_one_line_naming_file_key_and_expectation(tmp_path, body, message):
    path = scenario(tmp_path, body)
    with pytest.raises(ConfigError, match=message) as caught:
        load_config(path)
    assert "\n" not in str(caught.value)
    assert str(caught.value).startswith(str(path.resolve()))


def test_the_error_names_the_included_file_that_holds_the_mistake(tmp_path):
    base = write(tmp_path, "base.toml", f'include = "{BASE}"\n[camera]\nbogus = 1\n')
    child = write(tmp_path, "child.toml", 'include = "base.toml"\n[backend.twin.effects]\nnoise_std = 1.0\n')
    with pytest.raises(ConfigError, match="base.toml: camera.bogus: unknown key"):
        load_config(child)
    assert base.exists()


def test_missing_files_bad_toml_and_include_loops_are_reported(tmp_path):
    with pytest.raises(ConfigError, match="unknown scenario 'nowhere'; known: .*maze"):
        load_config("nowhere")
    with pytest.raises(ConfigError, match="missing.toml: no such scenario"):
        load_config(tmp_path / "missing.toml")
    bad = write(tmp_path, "bad.toml", "[camera\nfps = 3\n")
    with pytest.raises(ConfigError, match="bad.toml: not valid TOML"):
        load_config(bad)
    write(tmp_path, "a.toml", 'include = "b.toml"\n')
    write(tmp_path, "b.toml", 'include = "a.toml"\n')
    with pytest.raises(ConfigError, match="includes itself"):
        load_config(tmp_path / "a.toml")
    gone = write(tmp_path, "gone.toml", 'include = "nothing_here.toml"\n')
    with pytest.raises(ConfigError, match=r"nothing_here.toml: no such config file \(included from"):
        load_config(gone)


def test_a_file_anywhere_includes_the_shipped_configs_by_name(tmp_path):
    mine = write(tmp_path, "mine.toml", 'include = "shipped:scenarios/maze.toml"\n[camera]\nfps = 15.0\n')
    config = load_config(mine)
    assert config.scenario == load_config("maze").scenario and config.camera.fps == 15.0
    assert load_config("shipped:scenarios/maze.toml") == load_config("maze")
    wrong = write(tmp_path, "wrong.toml", 'include = "shipped:scenarios/nowhere.toml"\n')
    with pytest.raises(ConfigError, match=r"scenarios/nowhere.toml: no such config file \(included from"):
        load_config(wrong)


def test_unreadable_configs_are_one_line(tmp_path):
    folder = tmp_path / "folder"
    folder.mkdir()
    includes_a_folder = tmp_path / "a.toml"
    includes_a_folder.write_text('include = "folder"\n')
    with pytest.raises(
        ConfigError, match=r"folder: cannot read it \(included from .*a.toml\): Is a directory"
    ):
        load_config(includes_a_folder)
    latin = tmp_path / "latin.toml"
    latin.write_bytes(b'[scenario]\nname = "caf\xe9"\n')
    with pytest.raises(ConfigError, match=r"latin.toml: not UTF-8 text \(byte 22\)"):
        load_config(latin)
    with pytest.raises(ConfigError, match="a scenario name of 300 characters: no file has a name that long"):
        load_config("x" * 300)


@pytest.mark.parametrize(
    "body, message",
    [
        (
            "[perception]\ngrid_resolution_m = 1e-6\n",
            r"perception\.grid_resolution_m: .*greater than or equal to 0\.0005",
        ),
        ("[camera]\nwidth_px = 100000\n", r"camera\.width_px: .*less than or equal to 8192"),
        (
            "[backend.twin.physics]\nstep_s = 1e-9\n",
            r"backend\.twin\.physics\.step_s: .*greater than or equal to 0\.00001",
        ),
        (
            "[backend.hardware.xbee]\nbaud = 10\n",
            r"backend\.hardware\.xbee\.baud: .*greater than or equal to 1200",
        ),
        ("[safety]\npose_timeout_s = 1e9\n", r"safety\.pose_timeout_s: .*less than or equal to 60"),
        (
            "[control.pid]\nlinear_speed_m_s = 50.0\n",
            r"control\.pid\.linear_speed_m_s: .*less than or equal to 1",
        ),
        ("[planner]\nmax_iterations = 10000000000\n", r"planner\.max_iterations: .*less than or equal to"),
    ],
    ids=["grid-cells", "image-size", "physics-step", "baud", "timeout", "speed", "iterations"],
)
def test_values_that_would_exhaust_memory_or_never_end_are_refused(tmp_path, body, message):
    with pytest.raises(ConfigError, match=message) as caught:
        load_config(scenario(tmp_path, body))
    assert "\n" not in str(caught.value)
