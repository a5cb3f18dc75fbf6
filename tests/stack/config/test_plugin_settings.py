"""A plug-in's own settings are its table in the config, checked against the model it declares."""

from __future__ import annotations

import subprocess
import sys

import pytest

from stack.config import ConfigError, load_config
from stack.config.plugin_points import plugin_points
from stack.config.schema import PluginSettings
from stack.control.registry import build_controller
from stack.safety.registry import build_safety_filter
from tests.conftest import build_config


@pytest.mark.parametrize(
    ("table", "error"),
    [
        (
            "[control.pidd]\nx = 1\n",
            "control.pidd: unknown key: not a setting of [control], nor a controller's table",
        ),
        ("[control]\npid = 3\n", "control.pid: unknown key"),
        ("[safety.watchdogs]\nx = 1\n", "safety.watchdogs: the safety filter 'watchdogs' takes no settings"),
        (
            "[safety.circle_rules]\ncircle_radius = 1\n",
            "safety.circle_rules.circle_radius: Extra inputs are not permitted",
        ),
        ("[control.ik]\ngain = -1.0\n", "control.ik.gain: Input should be greater than 0"),
        ("[planner.informed]\nnodes = 3\n", "planner.informed.nodes: Extra inputs are not permitted"),
        ("[planner.rrtstar]\nradius_m = 0.0\n", "planner.rrtstar.radius_m: Input should be greater than 0"),
        (
            '[planner]\nplanner = "rrt"\n',
            "planner.planner: unknown planner 'rrt': expected one of 'informed', 'rrtstar'",
        ),
        (
            "[backend.twin.physics]\nstep = 0.01\n",
            "backend.twin.physics.step: Extra inputs are not permitted",
        ),
        (
            "[backend.sim]\nx = 1\n",
            "backend.sim: unknown key: not a setting of [backend], nor a backend's table",
        ),
        ("[backend]\ntwin = 1\n", "backend.twin: unknown key"),
        (
            "[backend.hardware.firmware]\npid_rate_hz = 5\n",
            "backend.hardware.firmware.pid_rate_hz: Input should be greater than or equal to 20",
        ),
    ],
)
def test_a_plug_in_table_is_checked_against_its_model_with_the_dotted_key(tmp_path, table, error):
    path = tmp_path / "bad.toml"
    path.write_text('include = "shipped:arena.toml"\n' + table)
    with pytest.raises(ConfigError) as raised:
        load_config(path)
    assert error in str(raised.value) and str(path) in str(raised.value)


def test_a_plug_in_s_table_reaches_the_plug_in():
    config = build_config(
        "four_robots",
        control={"controller": "ik", "pid": {"linear_speed_m_s": 0.02}, "ik": {"gain": 5.0}},
        safety={"circle_rules": {"circle_radius_m": 0.05}},
    )
    assert build_controller(config, 4, "pid").speed_m_s == 0.02
    assert build_controller(config, 4).gain == 5.0
    monitor = build_safety_filter(config, [1, 2, 3, 4])
    assert monitor.circles.circle_radius_m == 0.05 and monitor.drawn_circles == (0.05, 0.025, 0.025)
    assert build_safety_filter(config, [1, 2], "watchdogs").drawn_circles is None


def test_every_plug_in_with_settings_declares_a_strict_model_whose_defaults_hold():
    assert set(plugin_points()) == {"planner", "control", "safety", "backend"}
    for table, registry in plugin_points().items():
        for name in registry.names():
            model = registry.settings_model(name)
            if model is None:
                continue
            assert issubclass(model, PluginSettings), f"{table}.{name}"
            assert model.model_config["extra"] == "forbid"
            model()  # every setting has a default


def test_loading_a_config_imports_no_compiled_code():
    """The circle rules' table is checked against the monitor's model; its compiled geometry
    is imported only when a monitor is built."""
    code = "import sys; from stack.config import load_config; load_config(); print('numba' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"
