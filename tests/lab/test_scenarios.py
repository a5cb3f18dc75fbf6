"""A lab job's scenario: a shipped one's name or its own TOML text, never a path on the server;
an uploaded one sets its [scenario] table alone, under the server's own settings."""

from __future__ import annotations

import pytest

from lab.scenarios import (
    MAX_SCENARIO_BYTES,
    JobScenario,
    ScenarioRefused,
    ScenarioTooBig,
    from_submission,
)
from stack.config import CONFIG_DIR, load_config

OWN = """
[scenario]
name = "crossing"

[[scenario.robots]]
id = 1
start_xy_m = [0.30, 0.40]
goal_xy_m = [0.90, 0.40]
"""


def test_a_shipped_name_is_its_scenario():
    scenario = from_submission("maze", None)
    assert scenario == JobScenario("maze")
    assert scenario.config() == load_config("maze")
    assert scenario.config(faults="harsh") == load_config("maze", faults="harsh")


@pytest.mark.parametrize(
    "given", ["/etc/shadow", "../../etc/passwd.toml", "scenarios/maze.toml", "x/../maze"]
)
def test_a_path_is_refused_unread(given):
    with pytest.raises(ScenarioRefused) as refused:
        from_submission(given, None)
    message = str(refused.value)
    assert "a shipped scenario's name (antipodal_100, " in message and "not a path" in message
    assert "scenario_toml" in message and "TOML" in message and "line" not in message


def test_an_unknown_name_lists_the_shipped_ones_and_no_folder():
    with pytest.raises(
        ScenarioRefused, match="unknown scenario 'mazee'; the shipped ones: antipodal_100,"
    ) as e:
        from_submission("mazee", None)
    assert str(CONFIG_DIR) not in str(e.value)


def test_a_fault_profile_is_a_shipped_name_too():
    with pytest.raises(ScenarioRefused, match="fault profile '/etc/shadow': a shipped fault profile's name"):
        JobScenario("maze").config(faults="/etc/shadow")


def test_an_uploaded_scenario_is_laid_over_the_server_s_settings():
    scenario = from_submission(None, OWN)
    assert scenario.name == "crossing" and scenario.toml == OWN
    config = scenario.config()
    base = load_config(CONFIG_DIR / "arena.toml")
    assert config.robot == base.robot and config.safety == base.safety and config.table == base.table
    assert [r.id for r in config.scenario.robots] == [1] and config.scenario.obstacles == []
    # the server's profile over it, as over a shipped scenario
    timed = scenario.config(profile="reference_table")
    assert timed.timing == load_config("maze", profile="reference_table").timing


def test_an_include_is_not_followed():
    scenario = from_submission(None, 'include = "/etc/shadow"\n' + OWN)
    assert scenario.config().robot == load_config(CONFIG_DIR / "arena.toml").robot


@pytest.mark.parametrize(
    "table",
    ["[robot]\nmax_wheel_rpm = 1000.0\n", "[safety]\nmargin_m = 0.0\n", "[camera]\nwidth_px = 64\n"],
    ids=["robot", "safety", "camera"],
)
def test_an_upload_may_not_set_the_server_s_robot_or_hardware(table):
    with pytest.raises(ScenarioRefused) as refused:
        from_submission(None, OWN + table)
    name = table.split("]")[0] + "]"
    assert (
        f"the uploaded scenario sets {name}: a scenario sent to the lab sets its [scenario] table only"
        in str(refused.value)
    )


@pytest.mark.parametrize(
    ("text", "says"),
    [
        ("[scenario\n", "the uploaded scenario: not valid TOML: "),
        ("name = 1\n", "the uploaded scenario sets [name]"),
        ("", "the uploaded scenario has no [scenario] table"),
        (OWN.replace("0.90, 0.40", "9.0, 0.40"), "the uploaded scenario: scenario.robots[0].goal_xy_m"),
        (OWN + "speed = 3\n", "the uploaded scenario: scenario.robots[0].speed: unknown key"),
    ],
    ids=["not toml", "a key of its own", "empty", "off the table", "unknown key"],
)
def test_a_bad_upload_names_what_is_wrong_and_no_server_path(text, says):
    with pytest.raises(ScenarioRefused) as refused:
        from_submission(None, text).config()
    assert says in str(refused.value), str(refused.value)
    assert str(CONFIG_DIR) not in str(refused.value) and "/" not in str(refused.value).split(":")[0]


def test_an_upload_past_its_size_is_refused_with_its_size():
    big = OWN + "#" * MAX_SCENARIO_BYTES
    with pytest.raises(
        ScenarioTooBig, match=f"is {len(big.encode()):,} bytes: a lab server takes at most 65,536"
    ):
        from_submission(None, big)


def test_a_name_and_a_text_together_are_refused():
    with pytest.raises(ScenarioRefused, match="not both"):
        from_submission("maze", OWN)
    with pytest.raises(ScenarioRefused, match="scenario: a shipped scenario's name"):
        from_submission(None, None)
