"""Shared fixtures: configs built in code, so tests state their setup, and missions on the twin."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from stack.config import CONFIG_DIR, ArenaConfig, config_from_dict, load_config

SHARED_SCOPES = ("module", "session")


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Keep the tests that share a fixture built once a module or a session (a Chromium and
    the console it shows, a lab server, the firmware, a Ray head) on one worker of the
    parallel run (``--dist loadgroup``): split across both, each worker builds it again. A
    test's own ``xdist_group`` mark comes first."""
    for item in items:
        if item.get_closest_marker("xdist_group") is not None:
            continue
        defs = getattr(item, "_fixtureinfo", None)
        for name in getattr(item, "fixturenames", ()):
            chain = defs.name2fixturedefs.get(name) if defs is not None else None
            if chain and chain[-1].scope in SHARED_SCOPES and chain[-1].baseid:  # not pytest's own
                item.add_marker(pytest.mark.xdist_group(f"{chain[-1].baseid}::{name}"))
                break


def pytest_sessionstart(session: pytest.Session) -> None:
    """Start the process's forkserver, before any test, with what every pool of the suite's
    runs preloads (the planners, the plots, the sweep's cells). A process has one, started
    with the preload of the first pool that asks for it: started by a planner, every plot
    worker of the process after it imported matplotlib again (0.8 s of a core each). (Not in
    the controller of a parallel run, which runs no test.)"""
    if session.config.getoption("numprocesses", None) and not hasattr(session.config, "workerinput"):
        return
    import multiprocessing.forkserver

    from arena.sweep.cells.registry import CELL_KINDS
    from arena.sweep.local_pool import PRELOAD as SWEEP
    from run.plot_worker import PRELOAD as PLOTS
    from stack.runtime.planning_jobs import PRELOAD as PLANNING
    from stack.worker_processes import clean_context

    cells = [CELL_KINDS.path(name).partition(":")[0] for name in CELL_KINDS.names()]
    clean_context([*PLANNING, *PLOTS, *SWEEP, *cells])
    multiprocessing.forkserver.ensure_running()


SMALL = f"""
include = "{(CONFIG_DIR / "arena.toml").as_posix()}"

[control.pid]
linear_speed_m_s = 0.05

[scenario]
name = "small"

[[scenario.robots]]
id = 1
start_xy_m = [0.20, 0.25]
start_heading_deg = 0.0
goal_xy_m = [0.55, 0.30]

[[scenario.robots]]
id = 2
start_xy_m = [0.95, 0.55]
start_heading_deg = 180.0
goal_xy_m = [0.70, 0.45]

[[scenario.obstacles]]
kind = "circle"
center_m = [0.40, 0.30]
radius_m = 0.04
"""
"""Two robots, one obstacle, short routes: a whole mission in a few seconds of wall time."""


def build_config(
    scenario: str | None = None,
    robots: list[dict[str, Any]] | None = None,
    obstacles: list[dict[str, Any]] | None = None,
    **sections: dict[str, Any],
) -> ArenaConfig:
    """A config with selected sections updated key by key.

    ``scenario=None``: the project's base config with no robots and no obstacles
    unless given; a scenario name keeps that scenario's robots and obstacles unless
    given. ``build_config("maze", control={"pid": {"linear_speed_m_s": 0.04}})``."""
    base = load_config(scenario or "four_robots").model_dump(mode="json")
    if scenario is None or robots is not None:
        base["scenario"]["robots"] = robots or []
    if scenario is None or obstacles is not None:
        base["scenario"]["obstacles"] = obstacles or []
    for name, values in sections.items():
        _merge(base[name], values)
    return config_from_dict(base, source="<test config>")


def _merge(tree: dict[str, Any], values: dict[str, Any]) -> None:
    """``values`` over ``tree``, table by table (``control={"pid": {...}}`` keeps the other
    keys of ``[control.pid]``)."""
    for key, value in values.items():
        if isinstance(value, dict) and isinstance(tree.get(key), dict):
            _merge(tree[key], value)
        else:
            tree[key] = value


@pytest.fixture
def make_config() -> Callable[..., ArenaConfig]:
    """:func:`build_config` as a fixture."""
    return build_config


@pytest.fixture
def twin_mission() -> Iterator[Callable[..., Any]]:
    """``twin_mission(config, feedback="truth", seed=0, controller=None)`` -> (twin, mission),
    the mission closed at the end of the test."""
    from twin.runs import twin_mission as build

    missions = []

    def make(config: ArenaConfig, feedback: str = "truth", seed: int = 0, controller: str | None = None):
        twin, mission = build(config, feedback=feedback, seed=seed, controller=controller, planner_workers=1)
        missions.append(mission)
        return twin, mission

    yield make
    for mission in missions:
        mission.close()


@pytest.fixture
def small(tmp_path) -> Path:
    """:data:`SMALL` as a scenario file."""
    path = tmp_path / "small.toml"
    path.write_text(SMALL)
    return path


def sigint_at_its_default() -> None:
    """A child process's ``preexec_fn``: SIGINT as a terminal's Ctrl-C finds it. A suite started
    in the background by a script (``make test &``) hands its children SIGINT ignored, as
    shells do for background jobs, and Python then never raises KeyboardInterrupt."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def run_until_robots_start(args: list[str]) -> subprocess.Popen:
    """``arena ARGS`` in a process of its own, returned once it says it started the robots
    (the moment to send a signal or unplug a device)."""
    process = subprocess.Popen(
        [sys.executable, "-m", "arena.cli", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
        preexec_fn=sigint_at_its_default,
    )
    assert process.stdout is not None
    for line in process.stdout:
        if line.startswith("started robots"):
            break
    return process
