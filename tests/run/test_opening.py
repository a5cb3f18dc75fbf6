"""One way to open a run: a spec in, a run with its backend, mission and folder out, driven by
the start script every way in shares, and a typed result back however the run ends."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from run.opening import open_run
from run.script import RunResult, StackFault, plan_and_start
from run.spec import OutputSpec, RunSpec
from stack.config import load_config
from stack.registry import UnknownEntry


@pytest.fixture
def config(small):
    return load_config(small)


def test_a_run_opened_from_its_spec_drives_every_robot_home_and_writes_its_results(config, tmp_path):
    spec = RunSpec(
        config=config,
        feedback="truth",
        seed=3,
        planner_workers=1,
        output=OutputSpec(folder=tmp_path / "run", rerun="off"),
    )
    with open_run(spec) as run:
        assert run.folder == tmp_path / "run" and run.backend.name == "twin"
        result = run.drive(120.0)
    assert isinstance(result, RunResult)
    assert (result.asked, result.reached) == ((1, 2), (1, 2))
    assert result.succeeded and result.complete and result.contacts == []
    assert result.started == (1, 2) and result.error is None and result.ending is None
    assert 0.0 < result.sim_s <= 120.0
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary == json.loads(json.dumps(summary)) and summary["seed"] == 3
    assert (summary["ended_by"], summary["complete"], summary["fleet"]["all_reached"]) == (
        "finished",
        True,
        True,
    )
    assert result.summary is not None and result.summary["scenario"] == "small"
    for name in ("robot_1.csv", "robot_2.csv", "robot_1.png", "table.png"):
        assert (tmp_path / "run" / name).is_file(), name
    assert result.headline().startswith("small: 2/2 robots reached their goals in ")
    assert "0 contacts, closest robots" in result.headline()


def test_a_run_that_writes_nothing_leaves_its_twin_open_to_read_until_closed(config):
    from twin.runs import twin_of

    with open_run(RunSpec(config=config, feedback="truth", planner_workers=1)) as run:
        result = run.drive(120.0)
        twin = twin_of(run.backend)
        t_s = twin.world.time_s
        twin.advance_to(t_s + 0.5)  # a soak settles the twin after the loop, before the close
        assert twin.world.time_s >= t_s + 0.5
    assert result.folder is None and result.summary is None and result.succeeded


def test_the_caller_s_exception_ends_the_run_as_its_own_way_of_ending(config):
    class ProgramGaveUp(Exception):
        pass

    def start(mission):
        plan_and_start(mission)
        raise ProgramGaveUp("the program gave up")

    with open_run(RunSpec(config=config, feedback="truth", planner_workers=1)) as run:
        result = run.drive(60.0, start=start, ends=(ProgramGaveUp,))
        assert run.mission.snapshot().stops, "every robot got a stop"
    assert result.ended_by == "the program gave up" and isinstance(result.ending, ProgramGaveUp)
    assert not result.complete and result.sim_s == 0.0
    assert result.headline().endswith("; ended by the program gave up")


def test_a_fault_of_the_stack_is_kept_with_its_traceback_and_raised_for_a_cell(config, tmp_path):
    def start(mission):
        raise ZeroDivisionError("a bug in the start")

    spec = RunSpec(
        config=config, feedback="truth", output=OutputSpec(folder=tmp_path, rerun="off", plots=False)
    )
    with open_run(spec) as run:
        result = run.drive(60.0, start=start)
    assert result.ended_by == "error" and "ZeroDivisionError: a bug in the start" in (result.error or "")
    assert "Traceback" in (tmp_path / "error.txt").read_text()
    assert (
        json.loads((tmp_path / "summary.json").read_text())["error"]
        == "ZeroDivisionError: a bug in the start"
    )
    with pytest.raises(StackFault, match="ZeroDivisionError: a bug in the start"):
        result.raise_fault()


@pytest.mark.parametrize(("interrupts", "raised"), [("end", False), ("raise", True)])
def test_an_interrupt_ends_the_run_or_the_batch_it_is_in_with_every_robot_stopped(config, interrupts, raised):
    started_loop = {}

    def start(mission):
        ids = plan_and_start(mission)

        def interrupt(event):
            if mission.clock.since_start(event.t_s) > 1.0:
                raise KeyboardInterrupt

        from stack.runtime.events import Ticked

        mission.bus.subscribe(interrupt, Ticked)
        started_loop["ids"] = ids
        return ids

    with open_run(RunSpec(config=config, feedback="truth", planner_workers=1)) as run:
        if raised:
            with pytest.raises(KeyboardInterrupt):
                run.drive(60.0, start=start, interrupts=interrupts)
        else:
            result = run.drive(60.0, start=start, interrupts=interrupts)
            assert result.ended_by == "interrupt" and not result.complete
        assert set(run.mission.snapshot().stops) == {1, 2}, "every robot got a stop"
    assert started_loop["ids"] == [1, 2]


def test_a_spec_s_bad_values_are_refused_naming_them(config):
    with pytest.raises(ValueError, match="output rerun 'tape': expected one of save, serve, off"):
        OutputSpec(folder=Path("out"), rerun="tape")
    with pytest.raises(ValueError, match="record_every 0"):
        OutputSpec(folder=Path("out"), record_every=0)
    with pytest.raises(UnknownEntry, match="backend 'moon'"):
        open_run(RunSpec(config=config, backend="moon"))
    with pytest.raises(ValueError, match="interrupts 'ignore'"):
        with open_run(RunSpec(config=config, feedback="truth", planner_workers=1)) as run:
            run.drive(1.0, interrupts="ignore")


def test_a_mission_that_cannot_be_built_closes_the_backend_it_opened(config, monkeypatch):
    from twin.backend import TwinBackend

    closed = []
    real = TwinBackend.stop_robots
    monkeypatch.setattr(TwinBackend, "stop_robots", lambda self: (closed.append(True), real(self)))
    with pytest.raises(UnknownEntry, match="controller 'nonesuch'"):
        open_run(RunSpec(config=config, controller="nonesuch"))
    assert closed == [True]
