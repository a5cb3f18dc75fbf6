"""An old config file (from before the parts took their settings) fails with one line saying
where its key went, naming the file that set it; the shipped files use the new places."""

from __future__ import annotations

import pytest

from stack.config import ConfigError, load_config
from stack.config.moved import MOVED
from stack.config.paths import CONFIG_DIR
from twin.settings import twin_settings


@pytest.mark.parametrize(
    ("old", "line"),
    [
        ("[planner]\nradius_m = 0.3\n", "planner.radius_m: moved to [planner.informed] as radius_m"),
        (
            '[planner]\nplanner = "rrtstar"\nshrinking_radius = true\n',
            "planner.shrinking_radius: moved to [planner.rrtstar] as shrinking_radius",
        ),
        ("[physics]\nstep_s = 0.002\n", "physics: moved to [backend.twin.physics]"),
        ("[effects]\nnoise_std = 2.0\n", "effects: moved to [backend.twin.effects]"),
        ("[look]\ntable = 200\n", "look: moved to [backend.twin.look]"),
        ("[faults]\nstalls_per_min = 1.0\n", "faults: moved to [backend.twin.faults]"),
        ("[robot.firmware]\npid_rate_hz = 100\n", "robot.firmware: moved to [backend.hardware.firmware]"),
        (
            '[radio.addresses]\n"1" = "0013A20040000011"\n',
            "radio.addresses: moved to [backend.hardware.xbee.addresses]",
        ),
        ("[safety]\nmin_gap_m = 0.03\n", "safety.min_gap_m: moved to [safety.circle_rules] as min_gap_m"),
        (
            "[safety]\nreplan_after_s = 2.0\n",
            "safety.replan_after_s: moved to [safety.circle_rules] as replan_after_s",
        ),
        (
            "[timing]\npredict_poses = true\n",
            'timing.predict_poses: moved to timing.pose_prediction ("now" where it was true',
        ),
        ("[radio]\nbaud = 57600\n", "radio.baud: moved to [backend.hardware.xbee] as baud"),
        ('[radio]\napi_mode = "escaped"\n', "radio.api_mode: moved to [backend.hardware.xbee] as api_mode"),
        ("[robot]\nmass_kg = 0.2\n", "robot.mass_kg: moved to [backend.twin.robot] as mass_kg"),
        ("[robot]\ntraction_force_n = 2.0\n", "robot.traction_force_n: moved to [backend.twin.robot]"),
        ("[robot]\nmotor_gain_spread = 0.02\n", "robot.motor_gain_spread: moved to [backend.twin.robot]"),
        ("[robot]\nwheel_radius_spread = 0.01\n", "robot.wheel_radius_spread: moved to [backend.twin.robot]"),
    ],
)
def test_an_old_key_says_where_it_moved_and_names_its_file(tmp_path, old, line):
    path = tmp_path / "old.toml"
    path.write_text('include = "shipped:arena.toml"\n' + old)
    with pytest.raises(ConfigError) as raised:
        load_config(path)
    assert str(raised.value) == f"{path}: {line}" or str(raised.value).startswith(f"{path}: {line}")


def test_an_old_key_in_an_included_file_names_that_file(tmp_path):
    base = tmp_path / "base.toml"
    base.write_text('include = "shipped:arena.toml"\n[effects]\nnoise_std = 2.0\n')
    child = tmp_path / "child.toml"
    child.write_text('include = "base.toml"\n[camera]\nfps = 60.0\n')
    with pytest.raises(ConfigError, match=f"^{base}: effects: moved to"):
        load_config(child)


def test_an_old_fault_profile_says_where_its_table_moved(tmp_path):
    old = tmp_path / "old_faults.toml"
    old.write_text("[faults]\nstalls_per_min = 1.0\n")
    with pytest.raises(ConfigError, match=f"^{old}: faults: moved to \\[backend.twin.faults\\]"):
        load_config("four_robots", faults=old)


def test_the_new_places_hold_what_the_old_ones_did(tmp_path):
    path = tmp_path / "new.toml"
    path.write_text(
        'include = "shipped:arena.toml"\n'
        '[planner]\nplanner = "rrtstar"\n[planner.rrtstar]\nradius_m = 0.3\n'
        "[backend.twin.physics]\nstep_s = 0.002\n[backend.twin.faults]\nstalls_per_min = 1.0\n"
    )
    config = load_config(path)
    from stack.planning.rewiring import RewiringSettings

    assert config.planner.settings(RewiringSettings, "rrtstar").radius_m == 0.3
    assert config.planner.settings(RewiringSettings, "informed").radius_m == 0.2  # its own table
    assert twin_settings(config).physics.step_s == 0.002
    assert twin_settings(config).faults.stalls_per_min == 1.0


def test_no_shipped_file_uses_a_key_that_moved():
    for path in sorted(CONFIG_DIR.rglob("*.toml")):
        text = path.read_text(encoding="utf-8")
        for old in MOVED:
            *tables, leaf = old.split(".")
            header = f"[{old}]"
            assert header not in text.splitlines(), f"{path}: {header}"
            if tables:
                assert f'"{old}"' not in text, f"{path}: {old}"
