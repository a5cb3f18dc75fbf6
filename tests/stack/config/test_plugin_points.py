"""The config assembles its parts' tables from the registries the package's metadata declares:
it needs no import of a part, loading a config pulls in no backend's drivers, and a package
run without its metadata says what to do."""

from __future__ import annotations

import subprocess
import sys
from importlib import metadata

import pytest

from stack.config import plugin_points as points
from stack.config.plugin_tables import selector_keys
from stack.config.schema import ArenaConfig


def test_the_registries_are_found_by_their_table_and_name_their_entries_models():
    found = points.plugin_points()
    assert {table: point.kind for table, point in found.items()} == {
        "planner": "planner",
        "control": "controller",
        "safety": "safety filter",
        "backend": "backend",
    }
    twin = found["backend"].settings_model("twin")
    assert twin is not None and twin.__module__ == "twin.settings"
    assert found["planner"].settings_model("rrtstar").__name__ == "RewiringSettings"


def test_the_keys_that_choose_a_part_are_read_from_the_schema():
    assert selector_keys(ArenaConfig) == {
        "planner.planner": "planner",
        "control.controller": "control",
        "safety.filter": "safety",
    }


def test_loading_a_config_imports_no_backend_driver():
    """[backend.twin] and [backend.hardware] are checked against models in modules of their own:
    no physics engine, serial port or XBee library is loaded to check a config."""
    drivers = ("pymunk", "serial", "digi.xbee", "twin.backend", "hardware.backend")
    code = (
        "import sys; from stack.config import load_config; load_config('hardware_smoke'); "
        f"print(sorted(m for m in {drivers!r} if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_without_the_package_s_metadata_the_config_says_to_install_it(monkeypatch):
    def missing(name: str) -> metadata.Distribution:
        raise metadata.PackageNotFoundError(name)

    monkeypatch.setattr(points.metadata, "distribution", missing)
    points.plugin_points.cache_clear()
    try:
        with pytest.raises(
            points.PluginPointsMissing, match=r"microbot-arena is not installed.*pip install -e \."
        ):
            points.plugin_points()
    finally:
        monkeypatch.undo()
        points.plugin_points.cache_clear()
    assert "planner" in points.plugin_points()
