"""The config reference in the docs is the one the models give (it cannot drift)."""

from __future__ import annotations

from pathlib import Path

from arena.config_reference import reference, sections
from stack.config.schema import ArenaConfig

DOC = Path(__file__).resolve().parents[2] / "docs" / "reference" / "config.md"


def test_the_docs_reference_matches_the_models():
    assert DOC.read_text(encoding="utf-8") == reference(), (
        "the config models changed: python -m arena.config_reference > docs/reference/config.md"
    )


def test_every_table_and_key_is_in_it():
    text = reference()
    for path, model, how in sections(ArenaConfig):
        title = f"[[{path}]]" if how == "array" else f"[{path}]"
        assert f"## `{title}`" in text
        for name in model.model_fields:
            assert f"| `{name}` |" in text or f"`[{path}.{name}]`" in text or f"`[[{path}.{name}]]`" in text


def test_ranges_and_registries_are_read_from_the_constraints():
    text = reference()
    assert "| `baud` | integer | `115200` | ≥ 1200, ≤ 4_000_000 |" in text
    assert "a planner: `informed`, `rrtstar`" in text
    assert "| `time_limit_s` | number | not set | > 0, ≤ 3600 |" in text


def test_every_part_s_table_follows_its_plug_in_point_s():
    """The parts' tables, from the models they declare beside their code, nested ones too."""
    text = reference()
    for table in (
        "[planner.informed]",
        "[planner.rrtstar]",
        "[control.pid]",
        "[safety.circle_rules]",
        "[backend.twin]",
        "[backend.twin.physics]",
        "[backend.twin.faults]",
        "[backend.hardware.xbee]",
        "[backend.hardware.firmware]",
    ):
        assert f"## `{table}`" in text, table
    assert text.index("## `[planner]`") < text.index("## `[planner.rrtstar]`") < text.index("## `[control]`")
    assert "| `radius_m` | number | `0.2` | > 0, ≤ 2 |" in text
