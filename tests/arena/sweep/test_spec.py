"""Sweep specs: the grid's expansion, the cell keys, and one line naming the key for every
mistake."""

from __future__ import annotations

import pytest

from arena.sweep.spec import SpecError, load_spec
from stack.config.paths import SWEEP_DIR
from tests.arena.sweep.conftest import PLAN_SPEC


def test_the_grid_is_a_product_with_seeds_innermost(write_spec):
    loaded = load_spec(write_spec(), "v1")
    params = [cell.params for cell in loaded.cells]
    assert len(params) == 2 * 2 * 3
    assert [p["seed"] for p in params[:3]] == [0, 1, 2]
    assert [(p["planner.planner"], p["planner.nodes"]) for p in params[::3]] == [
        ("rrtstar", 300),
        ("rrtstar", 600),
        ("informed", 300),
        ("informed", 600),
    ]
    assert all(p["feedback"] == "truth" for p in params)
    assert len({cell.key for cell in loaded.cells}) == len(params)


def test_zipped_keys_pair_up_instead_of_combining(write_spec):
    text = PLAN_SPEC.replace('cell = "plan"', 'cell = "plan"\nzip = [["planner.planner", "planner.nodes"]]')
    params = [c.params for c in load_spec(write_spec(text), "v1").cells]
    assert [(p["planner.planner"], p["planner.nodes"]) for p in params[::3]] == [
        ("rrtstar", 300),
        ("informed", 600),
    ]


def test_a_cell_key_changes_with_the_code_version_and_not_otherwise(write_spec):
    path = write_spec()
    first, again, other = (load_spec(path, v).cells for v in ("v1", "v1", "v2"))
    assert [c.key for c in first] == [c.key for c in again]
    assert not {c.key for c in first} & {c.key for c in other}


@pytest.mark.parametrize(
    ("change", "expected"),
    [
        (
            ('"planner.nodes" = [300, 600]', '"planner.nodes" = [300, 600]\n"planner.node" = [300]'),
            "grid.planner.node = 300: 'planner.node' is not a config key",
        ),
        (('"planner.nodes" = [300, 600]', '"planner.nodes" = [300, 600, 1]'), "grid.planner.nodes = 1: "),
        (
            ('"planner.nodes" = [300, 600]', '"planner.nodes" = [300, 600]\n"plannr.nodes" = [300]'),
            "'plannr' is not a table of the config",
        ),
        (
            ('"planner.nodes" = [300, 600]', '"planner.nodes" = []'),
            "grid.planner.nodes: List should have at least 1 item",
        ),
        (("seeds = 3", "seeds = 0"), "sweep.seeds"),
        (("seeds = 3", "seed = 3"), "sweep.seed: unknown key"),
        (('cell = "plan"', 'cell = "planning"'), "unknown cell kind 'planning'"),
        (
            ('scenario = ["{scenario}"]', 'scenario = ["no_such_scenario"]'),
            "unknown scenario 'no_such_scenario'",
        ),
        (('scenario = ["{scenario}"]', ""), 'grid: needs "scenario"'),
        (
            ('figures = ["time_s", "cost_m"]', 'figures = ["time"]'),
            "report.figures[0]: 'time' is not a figure of a plan cell",
        ),
        (
            ('where = {{ "planner.nodes" = 300 }}', 'where = {{ "planner.nodes" = 400 }}'),
            "planner.nodes = 400 is not among the grid's values",
        ),
        (
            ('x = "planner.nodes"', 'x = "planner.epsilon_m"'),
            "plot[0].x: 'planner.epsilon_m' is not a grid key",
        ),
        (('decreases_with = "planner.nodes"', ""), "finding[0]: a finding needs exactly one of"),
        (
            ('cell = "plan"', 'cell = "plan"\nzip = [["planner.planner", "scenario"]]'),
            "zipped lists must have one length",
        ),
    ],
)
def test_a_mistake_is_one_line_naming_the_file_and_the_key(write_spec, change, expected):
    old, new = change
    assert old in PLAN_SPEC
    path = write_spec(PLAN_SPEC.replace(old, new))
    with pytest.raises(SpecError) as caught:
        load_spec(path, "v1")
    message = str(caught.value)
    assert "\n" not in message
    assert message.startswith(str(path))
    assert expected in message


def test_unreadable_specs_are_named(tmp_path):
    garbled = tmp_path / "garbled.toml"
    garbled.write_bytes(b'[sweep]\nname = "\xff\xfe"\n')
    with pytest.raises(SpecError, match="garbled.toml: cannot read the sweep spec"):
        load_spec(garbled, "v1")
    broken = tmp_path / "broken.toml"
    broken.write_text("[sweep\n")
    with pytest.raises(SpecError, match="broken.toml: not valid TOML"):
        load_spec(broken, "v1")


@pytest.mark.parametrize("path", sorted(SWEEP_DIR.glob("*.toml")), ids=lambda p: p.stem)
def test_every_shipped_spec_expands_into_valid_cells(path):
    loaded = load_spec(path, "v1")
    assert len(loaded.cells) >= 10
    assert loaded.spec.finding, "each shipped spec says which of the reference's trends it checks"


def test_a_spec_may_include_another_and_lay_a_profile_over_its_scenarios(write_spec, tmp_path):
    write_spec(name="base.toml")
    child = tmp_path / "child.toml"
    child.write_text(
        'include = "base.toml"\n[sweep]\nname = "child"\n[grid]\nprofile = ["reference_table"]\n'
    )
    loaded = load_spec(child, "v1")
    assert loaded.spec.sweep.name == "child" and loaded.spec.sweep.cell == "plan"
    assert len(loaded.cells) == 12 and {c.params["profile"] for c in loaded.cells} == {"reference_table"}
    from arena.sweep.spec import cell_config

    assert cell_config(loaded.cells[0].params).timing.control_period_s == 0.0122
    child.write_text('include = "base.toml"\n[grid]\nprofile = ["none", "tabel"]\n')
    with pytest.raises(
        SpecError,
        match=(
            r"grid.profile = 'tabel': unknown profile 'tabel'; "
            r"known: hidden_table, reference_lab, reference_table"
        ),
    ):
        load_spec(child, "v1")
