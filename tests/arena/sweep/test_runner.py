"""Sweeps end to end in a local pool: every cell a row, failures as rows, resume, a worker that
dies, and the same rows from Ray as from the pool."""

from __future__ import annotations

import threading
import weakref

import pyarrow.csv as pcsv
import pyarrow.parquet as pq
import pytest

from arena.sweep.cells.registry import CELL_KINDS
from arena.sweep.runner import run_sweep
from arena.sweep.spec import load_spec
from arena.sweep.table import RESULTS, SUPERSEDED
from arena.sweep.version import code_version
from arena.sweep.worker import CellTask, run_cell
from tests.arena.sweep.conftest import PLAN_SPEC

VERSION = code_version()
TIMING = {"wall_s", "worker", "time_s", "first_solution_s"}
"""Columns that depend on the machine; everything else must be the same wherever cells run."""


def rows(folder):
    return pq.read_table(folder / RESULTS).to_pylist()


def test_every_cell_is_a_row_and_resume_runs_only_what_is_missing(tmp_path, write_spec):
    loaded = load_spec(write_spec(), VERSION)
    out = tmp_path / "out"
    first = run_sweep(loaded, out, workers=2, progress=False)
    assert (first.ran, first.kept, first.failed, first.ended_by) == (12, 0, 0, "finished")
    table = rows(out)
    assert [r["cell_key"] for r in table] == [c.key for c in loaded.cells], "rows in the sweep's order"
    assert all(r["solved"] and 0.99 < r["cost_ratio"] < 1.5 and r["error"] is None for r in table)
    assert pcsv.read_csv(out / "results.csv").num_rows == 12
    again = run_sweep(loaded, out, workers=2, resume=True, progress=False)
    assert (again.ran, again.kept) == (0, 12)
    assert rows(out) == table


def test_a_failed_cell_is_a_row_with_its_error_and_is_run_again_on_resume(tmp_path, write_spec):
    text = PLAN_SPEC.replace(
        '"planner.nodes" = [300, 600]', '"planner.nodes" = [300]\n"perception.guard_margin_m" = [0.0, 0.3]'
    )
    loaded = load_spec(write_spec(text), VERSION)
    out = tmp_path / "out"
    outcome = run_sweep(loaded, out, workers=2, progress=False)
    assert (outcome.ran, outcome.failed) == (12, 6)
    failed = [r for r in rows(out) if r["error"]]
    assert {r["perception.guard_margin_m"] for r in failed} == {0.3}
    assert all("PlanningError: start" in r["error"] and "guard band" in r["error"] for r in failed)
    assert all("Traceback" in r["traceback"] for r in failed)
    resumed = run_sweep(loaded, out, workers=2, resume=True, progress=False)
    assert (resumed.ran, resumed.kept, resumed.failed) == (6, 6, 6)


def test_rows_of_cells_no_longer_in_the_sweep_move_aside_on_resume(tmp_path, write_spec):
    out = tmp_path / "out"
    run_sweep(load_spec(write_spec(), VERSION), out, workers=1, progress=False)
    changed = write_spec(PLAN_SPEC.replace("[300, 600]", "[300, 900]"), name="changed.toml")
    outcome = run_sweep(load_spec(changed, VERSION), out, workers=1, resume=True, progress=False)
    assert (outcome.superseded, outcome.ran, outcome.kept) == (6, 6, 6)
    assert {r["planner.nodes"] for r in pq.read_table(out / SUPERSEDED).to_pylist()} == {600}
    assert {r["planner.nodes"] for r in rows(out)} == {300, 900}


def test_a_worker_on_other_code_refuses_its_cell():
    task = CellTask("k", "plan", {"scenario": "maze", "feedback": "truth", "seed": 0}, 1.0, "0.0.1+other")
    row = run_cell(task)
    assert row["error"].startswith(f"RuntimeError: this worker runs code {VERSION}, the sweep 0.0.1+other")
    assert row["cost_m"] is None


def test_a_worker_keeps_nothing_of_a_mission_once_its_cell_is_done(monkeypatch):
    # a mission is a cycle of objects (its bus's subscribers refer back to it): without a
    # collection it outlives its cell, and a worker running hundreds of them grows by gigabytes
    from stack.runtime.mission import Mission

    made: list[weakref.ref] = []  # the cell's own: another test's console may build one meanwhile
    build = Mission.__init__
    cell_thread = threading.get_ident()

    def recorded(mission, *args, **kwargs):
        build(mission, *args, **kwargs)
        if threading.get_ident() == cell_thread:
            made.append(weakref.ref(mission))

    monkeypatch.setattr(Mission, "__init__", recorded)
    params = {"scenario": "four_robots", "feedback": "truth", "seed": 0}
    row = run_cell(CellTask("k", "mission", params, 2.0, VERSION))
    assert row["error"] is None
    assert len(made) == 1 and made[0]() is None


class Interrupted:
    """An executor that gives the rows it is told to, then meets Ctrl-C."""

    workers = 1
    where = "here"

    def __init__(self, given: list[dict]) -> None:
        self.given, self.closed = given, False

    def results(self, tasks):
        yield from self.given
        raise KeyboardInterrupt

    def close(self) -> None:
        self.closed = True


def test_an_interrupted_sweep_writes_every_row_that_came_back(tmp_path, write_spec):
    # the table writes the first row as it comes and then at most once a period (here an
    # hour): what came back since is written as the sweep ends
    from arena.sweep.drain import drain
    from arena.sweep.table import ResultTable

    loaded = load_spec(write_spec(), VERSION)
    table = ResultTable(tmp_path, loaded.spec, flush_every_s=3600.0)
    given = [
        {**cell.params, "cell_key": cell.key, "cell": "plan", "code_version": VERSION, "error": None}
        for cell in loaded.cells[:3]
    ]
    pool = Interrupted(given)
    tasks = [CellTask(c.key, "plan", c.params, 1.0, VERSION) for c in loaded.cells]
    drained = drain(tasks, lambda: pool, table.add, table.flush, total=12, unit="cell", progress=False)
    assert (drained.ended_by, drained.where, pool.closed) == ("interrupt", "here", True)
    assert [r["cell_key"] for r in rows(tmp_path)] == [c.key for c in loaded.cells[:3]]


def test_a_signal_just_after_a_row_reached_the_table_counts_that_row(tmp_path, write_spec, monkeypatch):
    """The first row is on disk as it comes: a signal landing at once after it was counted
    nothing run, and the sweep said all 12 cells were left though the table held one."""
    from arena.sweep.table import ResultTable

    add = ResultTable.add

    def add_then_interrupted(self, row):
        add(self, row)
        raise KeyboardInterrupt

    monkeypatch.setattr(ResultTable, "add", add_then_interrupted)
    outcome = run_sweep(load_spec(write_spec(), VERSION), tmp_path / "out", workers=1, progress=False)
    assert (outcome.ended_by, outcome.ran, outcome.kept, outcome.failed) == ("interrupt", 1, 0, 0)
    assert len(rows(tmp_path / "out")) == 1


@pytest.fixture
def crash_kind():
    if "crash" not in CELL_KINDS:
        CELL_KINDS.add("crash", "tests.arena.sweep.crashing_cell:CRASH")


def test_a_worker_that_dies_costs_its_own_cell_only(tmp_path, write_spec, crash_kind):
    text = '[sweep]\nname = "crash"\ncell = "crash"\nseeds = 6\n[grid]\nscenario = ["{scenario}"]\n'
    loaded = load_spec(write_spec(text), VERSION)
    outcome = run_sweep(loaded, tmp_path / "out", workers=2, progress=False)
    table = {r["seed"]: r for r in rows(tmp_path / "out")}
    assert outcome.ran == 6
    assert table[1]["error"] == "the worker process died while running this cell"
    assert all(table[s]["value"] == s and table[s]["error"] is None for s in (0, 2, 3, 4, 5))


MISSION_SPEC = """
[sweep]
name = "small_mission"
cell = "mission"
seeds = 1
duration_s = 120.0

[grid]
scenario = ["{scenario}"]
"control.controller" = ["pid", "ik"]
"""


@pytest.mark.xdist_group("ray")  # one Ray test at a time: the machine has two cores
def test_ray_gives_the_rows_the_pool_gives(tmp_path, write_spec, ray_head):
    """The pool in this process; then ``arena sweep --ray``, each in a process of its own (a
    process that has run Ray is no parent to fork pool workers from): with no address, on a
    Ray of its own of two CPUs, though a Ray runs on the machine (the tests' head) and
    ``RAY_ADDRESS`` names it; and with the head's address, on the head, as a cluster's would
    be started (``ray start --head``)."""
    import os
    import subprocess
    import sys

    plan = PLAN_SPEC.replace("seeds = 3", "seeds = 1")
    for name, text, ray in (("plan", plan, []), ("mission", MISSION_SPEC, [ray_head])):
        spec = write_spec(text, name=f"{name}.toml")
        run_sweep(load_spec(spec, VERSION), tmp_path / f"{name}-pool", workers=2, progress=False)
        command = [
            sys.executable,
            "-m",
            "arena.cli",
            "sweep",
            str(spec),
            "--out",
            str(tmp_path / f"{name}-ray"),
        ]
        done = subprocess.run(
            [*command, "--ray", *ray, "--workers", "2", "--no-progress"],
            capture_output=True,
            text=True,
            timeout=300,
            env={**os.environ, "RAY_ADDRESS": ray_head},
        )
        assert done.returncode == 0, done.stderr
        (ran_on,) = [line for line in done.stdout.splitlines() if line.startswith("cells ran on Ray at ")]
        if ray:
            assert f"Ray at {ray_head}" in done.stdout.splitlines()[0]
            assert ran_on == f"cells ran on Ray at {ray_head} (joined): 2 workers on 1 node(s)"
        else:
            assert ran_on.endswith("(started here): 2 workers on 1 node(s)"), ran_on
            assert ray_head not in ran_on, "a Ray of its own, not the one running here"
        pool, on_ray = rows(tmp_path / f"{name}-pool"), rows(tmp_path / f"{name}-ray")
        assert len(on_ray) == len(load_spec(spec, VERSION).cells) == len(pool)
        assert all(r["error"] is None for r in pool + on_ray)
        strip = [{k: v for k, v in r.items() if k not in TIMING} for r in pool]
        assert strip == [{k: v for k, v in r.items() if k not in TIMING} for r in on_ray]
        if name == "mission":
            assert all(r["reached"] and r["contacts"] == 0 for r in pool)


def test_plan_cells_on_the_surveyed_map_and_the_twin_s_fault_settings(tmp_path, write_spec):
    text = PLAN_SPEC.replace(
        '"planner.planner" = ["rrtstar", "informed"]', '"planner.planner" = ["informed"]'
    )
    text = text.replace(
        '"planner.nodes" = [300, 600]',
        '"planner.nodes" = [300]\n"backend.twin.effects.noise_std" = [0.0, 6.0]',
    )
    text = text.replace("seeds = 3", 'seeds = 1\nfeedback = "camera"')
    loaded = load_spec(write_spec(text), VERSION)
    run_sweep(loaded, tmp_path / "out", workers=2, progress=False)
    table = rows(tmp_path / "out")
    assert [(r["feedback"], r["backend.twin.effects.noise_std"]) for r in table] == [
        ("camera", 0.0),
        ("camera", 6.0),
    ]
    assert all(r["error"] is None and r["solved"] and r["cost_ratio"] < 1.2 for r in table)
    faults = text.replace('"backend.twin.effects.noise_std" = [0.0, 6.0]', FAULTS)
    assert len(load_spec(write_spec(faults, name="faults.toml"), VERSION).cells) == 2**6


FAULTS = """"backend.twin.effects.noise_std" = [0.0, 6.0]
"backend.twin.effects.drop_prob" = [0.0, 0.2]
"radio.loss_prob" = [0.0, 0.1]
"radio.latency_s" = [0.004, 0.05]
"planner.time_limit_s" = [0.05, 0.2]
"planner.informed.shrinking_radius" = [false, true]"""


def test_a_ray_address_nothing_answers_at_is_refused_at_once_saying_why():
    """Ray's own connect to a head that is not there retries for minutes."""
    pytest.importorskip("ray")
    from arena.errors import UsageError
    from arena.sweep.ray_connection import connect_ray
    from tests.emulated_table import free_port

    port = free_port()  # closed again: nothing listens there
    refused = rf"--ray 127.0.0.1:{port}: no Ray cluster there \(nothing answers at 127.0.0.1:{port}: "
    with pytest.raises(UsageError, match=refused):
        connect_ray(f"127.0.0.1:{port}", 1)
    with pytest.raises(UsageError, match=r"--ray headnode: no Ray cluster there \(an address is HOST:PORT"):
        connect_ray("headnode", 1)
