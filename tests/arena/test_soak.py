"""The soak: stop checks against synthetic speed traces, the summary's counts, and ``arena soak``
end to end on the twin (episodes, a crashing episode, a bad profile)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from arena.cli import main
from arena.soak.stops import SpeedTrace, StopBudget, check_stops, stop_budget
from arena.soak.summary import soak_passed, soak_summary
from arena.sweep.cells.soak import FIGURES
from stack.config import load_config
from twin.faults import Window

BUDGET = StopBudget(by_stack_s=1.0, by_watchdog_s=1.5)


def trace_stopping_at(rest_s: dict[int, float | None], until_s: float = 10.0) -> SpeedTrace:
    """Robots driving at 40 mm/s until their rest time (None: never), sampled at 30 Hz."""
    trace = SpeedTrace(list(rest_s))
    for t in np.arange(0.0, until_s, 1 / 30):
        v = np.zeros((len(rest_s), 3))
        for k, rest in enumerate(rest_s.values()):
            if rest is None or t < rest:
                v[k] = 0.04, 0.0, 0.0
        trace.sample(float(t), v)
    return trace


def test_the_stack_s_budget_adds_up_its_timing_chain():
    config = load_config("four_robots")
    budget = stop_budget(config, n_robots=4, extra_latency_s=0.1)
    radio = config.radio
    expected = (
        config.safety.pose_timeout_s
        + 1 / config.camera.fps
        + 4 * radio.frame_spacing_s
        + radio.latency_s
        + radio.latency_jitter_s
        + 0.1
        + 5 * config.robot.motor_time_constant_s
    )
    assert budget.by_stack_s == pytest.approx(expected)
    assert budget.by_watchdog_s == pytest.approx(expected + config.robot.firmware_watchdog_s)


def test_each_blinded_robot_s_stop_is_judged_against_the_two_budgets():
    # a stall from 2 s to 5 s blinds both robots; robot 1 rests 0.6 s in, robot 2 1.2 s in
    trace = trace_stopping_at({1: 2.6, 2: 3.2})
    (one, two) = check_stops(trace, {"stall": [Window(2.0, 5.0)]}, BUDGET, 0.0, 10.0)
    assert (one.robot_id, one.outcome, one.stopped_after_s) == (1, "stack", pytest.approx(0.6, abs=0.04))
    assert (two.robot_id, two.outcome, two.stopped_after_s) == (2, "watchdog", pytest.approx(1.2, abs=0.04))


def test_a_robot_still_driving_past_the_watchdog_s_budget_fails_and_only_the_hidden_one_counts():
    trace = trace_stopping_at({1: None, 2: None})
    (check,) = check_stops(trace, {"occlusion": [Window(2.0, 5.0, robot_id=2)]}, BUDGET, 0.0, 10.0)
    assert (check.robot_id, check.outcome, check.stopped_after_s) == (2, "late", None)


def test_short_windows_are_not_judged_or_judged_undecided():
    trace = trace_stopping_at({1: None})
    short = Window(2.0, 2.9, robot_id=1)  # over before the stack's deadline: nothing to check
    between = Window(4.0, 5.2, robot_id=1)  # past the stack's deadline, over before the watchdog's
    before = Window(0.5, 3.0, robot_id=1)  # opened before the drive began
    checks = check_stops(trace, {"occlusion": [short, between, before]}, BUDGET, 1.0, 10.0)
    assert [(c.window, c.outcome) for c in checks] == [(between, "undecided")]


def test_a_window_cut_short_by_the_episode_s_end_is_judged_up_to_it():
    trace = trace_stopping_at({1: 2.4}, until_s=4.0)
    (check,) = check_stops(trace, {"stall": [Window(2.0, 9.0)]}, BUDGET, 0.0, 4.0)
    assert check.outcome == "stack"


def row(**figures):
    base = {f.name: (0 if f.kind is int else 0.0 if f.kind is float else False) for f in FIGURES}
    base.update(ended_by="finished", robots=4, robots_reached=4, reached=True, stopped_at_end=True)
    base.update(robots_moved=4, battery_low_pct=90.0, worst_stop_s=0.5, stop_budget_s=1.0, error=None)
    base.update(figures)
    return base


def test_the_summary_counts_every_fault_and_how_it_ended():
    rows = [
        row(stalls=2, frames_stalled=30, stop_checks=8, stops_stack=8, longest_stall_s=0.7),
        row(occlusions=3, stop_checks=1, stops_watchdog=1, robots_reached=3, reached=False, worst_stop_s=1.3),
        row(ended_by="camera lost", stalls=1, robots_reached=0, reached=False, radio_frames_lost=12),
        {**row(), "error": "RuntimeError: boom"},
    ]
    summary = soak_summary(rows, faults="default", scenario="four_robots", wall_s=1.0)
    assert (summary["episodes"], summary["crashes"], summary["crash_errors"]) == (
        4,
        1,
        ["RuntimeError: boom"],
    )
    assert (summary["robots"], summary["robots_reached"], summary["episodes_all_reached"]) == (12, 7, 1)
    assert summary["episodes_ended_by"] == {"finished": 2, "camera lost": 1}
    assert summary["stops"] == {
        "checks": 9,
        "stack": 8,
        "watchdog": 1,
        "late": 0,
        "undecided": 0,
        "worst_s": 1.3,
        "stack_budget_s": 1.0,
    }
    seen = summary["faults_seen"]
    assert seen["stall"]["count"] == 3 and seen["stall"]["ended_as_camera_lost"] == 1
    assert (seen["occlusion"]["robots"], seen["occlusion"]["reached"]) == (4, 3)
    assert seen["radio_loss"]["frames_lost"] == 12
    assert not soak_passed(summary), "a crash fails the soak"
    assert soak_passed(soak_summary(rows[:3], faults="default", scenario="four_robots", wall_s=1.0))
    assert not soak_passed(soak_summary([row(contacts=1)], faults="none", scenario="s", wall_s=1.0))
    assert not soak_passed(soak_summary([row(stops_late=1)], faults="none", scenario="s", wall_s=1.0))


def test_arena_soak_runs_faulted_episodes_and_prints_one_json_summary(tmp_path, capsys):
    out = tmp_path / "soak"
    # 15 s of each episode, not all of it: long enough for every fault below to show, and for a
    # blinded robot's stop to be checked, in a third of the time
    arguments = ["soak", "--episodes", "2", "--duration", "15", "--workers", "1", "--out", str(out)]
    status = main([*arguments, "--no-progress"])
    summary = json.loads(capsys.readouterr().out)
    assert status == 0, summary
    assert summary == json.loads((out / "soak.json").read_text())
    assert (summary["episodes"], summary["crashes"], summary["contacts"], summary["passed"]) == (
        2,
        0,
        0,
        True,
    )
    assert summary["stopped_at_end"] == 2 and summary["complete"] and summary["safety"] == "circle_rules"
    seen = summary["faults_seen"]
    assert seen["radio_loss"]["frames_lost"] > 0 and seen["frame_drop"]["count"] > 0
    assert seen["battery_sag"]["lowest_read_pct"] < 100.0, "the sag shows in the battery the stack reads"
    assert summary["stops"]["checks"] > 0 and summary["stops"]["late"] == 0
    again = main(["soak", "--resume", str(out), "--workers", "1", "--no-progress"])
    resumed = json.loads(capsys.readouterr().out)
    assert again == 0 and (resumed["episodes"], resumed["episodes_this_session"]) == (2, 0)


def test_the_soak_drives_with_the_safety_filter_asked_for(tmp_path, capsys):
    out = tmp_path / "soak"
    arguments = ["soak", "--episodes", "1", "--workers", "1", "--safety", "barriers", "--duration", "20"]
    status = main([*arguments, "--out", str(out), "--no-progress"])
    summary = json.loads(capsys.readouterr().out)
    assert status == 0 and summary["safety"] == "barriers" and summary["contacts"] == 0, summary
    spec = json.loads((out / "spec.json").read_text())
    assert spec["grid"]["safety.filter"] == ["barriers"]


def test_a_crashing_episode_is_counted_and_fails_the_soak(tmp_path, capsys, monkeypatch):
    from arena.sweep.cells.registry import CELL_KINDS

    # the soak's cell kind replaced in this process: the workers take it from here
    monkeypatch.setitem(CELL_KINDS._paths, "soak", "tests.arena.sweep.crashing_cell:RAISING_SOAK")
    monkeypatch.setattr(CELL_KINDS, "_loaded", {})
    status = main(
        ["soak", "--episodes", "1", "--workers", "1", "--out", str(tmp_path / "s"), "--no-progress"]
    )
    summary = json.loads(capsys.readouterr().out)
    assert status == 1
    assert summary["crashes"] == 1 and summary["crash_errors"] == ["RuntimeError: the episode blew up"]


def test_an_unknown_fault_profile_is_one_line_before_any_episode(tmp_path, capsys):
    assert main(["soak", "--faults", "nope", "--out", str(tmp_path / "s")]) == 2
    err = capsys.readouterr().err
    assert err.strip() == "arena: error: unknown fault profile 'nope'; known: default, harsh, none"
    assert not (tmp_path / "s").exists()


def blind(seed: int, **figures):
    """An episode whose camera was lost to a stall before any robot moved: none home, every
    robot at rest throughout (its stop checks passed at once), nothing touched."""
    base = dict(ended_by="camera lost", robots_reached=0, reached=False, robots_moved=0, stalls=1)
    base.update(frames_dropped=40)
    base.update(stop_checks=4, stops_stack=4, worst_stop_s=0.0, seed=seed)
    return row(**{**base, **figures})


def verdict(rows) -> dict:
    summary = soak_summary(rows, faults="default", scenario="s", wall_s=1.0)
    assert json.loads(json.dumps(summary)) == summary  # the JSON the report code reads
    return summary["verdict"] | {"passed": soak_passed(summary)}


def test_a_soak_in_which_no_robot_moved_proved_nothing_and_does_not_pass():
    # the soak of the issue: two episodes, 0 of 8 robots home, every camera lost first
    seen = verdict([blind(0), blind(1)])
    assert (seen["safety"], seen["completion"], seen["passed"]) == ("proved nothing", "proved nothing", False)
    assert seen["safety_failures"] == [] and seen["completion_shortfalls"] == []
    assert seen["robots_home"] == [0, 8] and seen["episodes_cut_short_by_faults"] == 2
    assert (seen["episodes_judged"], seen["proving_nothing"]) == (0, ["seed 0", "seed 1"])
    assert seen["why_nothing"].startswith("no robot moved")


def test_a_robot_the_twin_saw_move_counts_though_it_reached_nothing_and_old_rows_keep_their_evidence():
    drove = row(seed=3, ended_by="time ran out", robots_reached=0, reached=False, worst_stop_s=0.0)
    assert verdict([drove])["episodes_judged"] == 1
    assert verdict([{**drove, "robots_moved": 0}])["safety"] == "proved nothing"
    old = {k: v for k, v in drove.items() if k != "robots_moved"}  # a soak from before the figure
    assert verdict([old])["safety"] == "proved nothing"
    assert verdict([{**old, "robots_reached": 1}])["episodes_judged"] == 1


def test_safety_is_judged_on_the_episodes_that_moved_and_names_those_that_proved_nothing():
    moving = row(seed=2, occlusions=2, stop_checks=1, stops_stack=1, worst_stop_s=0.4)
    seen = verdict([blind(0), moving])
    assert (seen["safety"], seen["completion"], seen["passed"]) == ("passed", "complete", True)
    assert (seen["episodes_judged"], seen["episodes_proving_nothing"], seen["proving_nothing"]) == (
        1,
        1,
        ["seed 0"],
    )
    assert seen["robots_home"] == [4, 8] and seen["episodes_short_of_home"] == 1


def test_completion_is_kept_apart_from_safety():
    # robots drove (one home), the rest short when time ran out: safe, not complete
    short = row(seed=5, ended_by="time ran out", robots_reached=1, reached=False)
    seen = verdict([short])
    assert (seen["safety"], seen["completion"], seen["passed"]) == ("passed", "incomplete", True)
    assert seen["completion_shortfalls"] == ["seed 5: 1 of 4 home, ended by time ran out"]
    # a camera lost with no stall to lose it to is not what the faults allow
    unexplained = row(seed=6, ended_by="camera lost", robots_reached=2, reached=False, stalls=0)
    assert verdict([unexplained])["completion_shortfalls"] == ["seed 6: 2 of 4 home, ended by camera lost"]
    # a survey foiled by hidden markers is
    foiled = blind(7, ended_by="survey failed after 150 frames: robot 3 unseen", stalls=0, occlusions=1)
    assert verdict([foiled, row(seed=8)])["completion"] == "complete"
    quiet = blind(9, ended_by="survey failed after 150 frames: robot 3 unseen", stalls=0, frames_dropped=0)
    assert verdict([quiet, row(seed=8)])["completion"] == "incomplete"


def test_a_failure_fails_safety_even_where_nothing_else_moved():
    crashed = {**blind(1), "error": "RuntimeError: boom"}
    seen = verdict([blind(0), crashed])
    assert (seen["safety"], seen["passed"]) == ("failed", False)
    assert seen["safety_failures"] == ["crashed: seed 1"]
    drifting = row(seed=3, stopped_at_end=False, robots_reached=0, reached=False, ended_by="time ran out")
    touched = row(seed=4, contacts=2)
    late = row(seed=5, stops_late=1, stop_checks=1, worst_stop_s=None)
    seen = verdict([drifting, touched, late])
    assert seen["safety_failures"] == [
        "contacts: 2 in seed 4",
        "late stops: 1 in seed 5",
        "robots moving after the end: seed 3",
    ]
    assert seen["episodes_judged"] == 3  # each of them shows that something moved


@pytest.fixture
def soak_cell(monkeypatch):
    """``soak_cell(NAME)``: the soak's cell kind replaced in this process by one of
    :mod:`tests.arena.soak_cells` (the local pool's workers take it from here)."""
    from arena.sweep.cells.registry import CELL_KINDS

    def use(name: str) -> None:
        monkeypatch.setitem(CELL_KINDS._paths, "soak", f"tests.arena.soak_cells:{name}")
        monkeypatch.setattr(CELL_KINDS, "_loaded", {})

    return use


def soak(capsys, *arguments: str) -> tuple[int, dict]:
    status = main(["soak", *arguments, "--workers", "1", "--no-progress"])
    out = capsys.readouterr().out
    return status, json.loads(out) if out else {}


def table(folder) -> list[dict]:
    import pyarrow.parquet as pq

    return pq.read_table(folder / "results.parquet").to_pylist()


def test_a_resumed_soak_runs_only_the_seeds_it_lacks_and_its_summary_counts_all(tmp_path, capsys, soak_cell):
    soak_cell("QUICK_SOAK")
    out = tmp_path / "soak"
    status, first = soak(capsys, "four_robots", "--episodes", "3", "--seed", "10", "--out", str(out))
    assert status == 0 and (first["episodes"], first["episodes_this_session"]) == (3, 3)
    before = table(out)
    status, summary = soak(capsys, "--resume", str(out), "--episodes", "5")
    assert status == 0, summary
    counts = ("episodes", "episodes_this_session", "episodes_recorded_before")
    assert [summary[name] for name in counts] == [5, 2, 3]
    assert summary["seeds"] == [10, 14] and summary["robots_reached"] == 20 and summary["complete"]
    rows = table(out)
    assert [row["seed"] for row in rows] == [10, 11, 12, 13, 14]
    assert rows[:3] == before, "the recorded episodes are not run again"
    # the folder remembers the five: resumed with nothing asked, nothing runs
    status, again = soak(capsys, "--resume", str(out))
    assert status == 0 and (again["episodes"], again["episodes_this_session"]) == (5, 0)
    assert again["code_versions"] == {rows[0]["code_version"]: 5}


def test_a_failed_episode_runs_again_on_resuming_in_its_row_s_place(tmp_path, capsys, soak_cell):
    soak_cell("ODD_SEEDS_FAIL")
    out = tmp_path / "soak"
    status, summary = soak(capsys, "four_robots", "--episodes", "3", "--out", str(out))
    assert status == 1 and summary["crash_errors"] == ["RuntimeError: seed 1 failed"]
    soak_cell("QUICK_SOAK")
    status, summary = soak(capsys, "--resume", str(out))
    assert status == 0 and (summary["episodes_this_session"], summary["crashes"]) == (1, 0)
    assert [(row["seed"], row["error"]) for row in table(out)] == [(0, None), (1, None), (2, None)]


def test_resume_carries_on_the_soak_its_folder_records_and_refuses_another(tmp_path, capsys):
    from arena.soak.settings import SoakSettings, settings_of_folder

    folder = tmp_path / "soak"
    folder.mkdir()
    settings = SoakSettings(
        scenario="four_robots", episodes=4, first_seed=7, safety="barriers", speed_m_s=0.05
    )
    (folder / "spec.json").write_text(settings.spec().model_dump_json())
    assert settings_of_folder(folder) == settings

    def refused(*arguments: str) -> str:
        assert main(["soak", *arguments]) == 2
        return capsys.readouterr().err.strip()

    assert refused("--resume", str(folder), "--faults", "harsh", "--speed", "0.05") == (
        "arena: error: --resume carries on the soak as its folder records it; "
        "drop --faults harsh (the soak's: default)"
    )
    assert refused("--resume", str(folder), "maze") == (
        "arena: error: --resume carries on the soak as its folder records it; "
        "drop SCENARIO maze (the soak's: four_robots)"
    )
    assert refused("--resume", str(folder), "--episodes", "3") == (
        "arena: error: --episodes 3: the soak has 4 (seeds 7-10); a resumed soak may ask more, not fewer"
    )
    assert refused("--resume", str(folder), "--out", str(tmp_path / "x")) == (
        f"arena: error: --resume {folder} is where the soak goes on; drop --out"
    )
    assert refused("--resume", str(tmp_path)) == (
        f"arena: error: --resume {tmp_path}: not a soak's folder (no spec.json in it)"
    )
    assert refused("four_robots", "--out", str(folder)) == (
        f"arena: error: --out {folder}: the folder holds files of another run "
        f"(--resume {folder} carries on the soak in it)"
    )
    assert sorted(p.name for p in folder.iterdir()) == ["spec.json"], "nothing ran, nothing written"


def soak_row(seed: int, code: str = "a", error: str | None = None) -> dict:
    return {**row(seed=seed, error=error), "cell_key": f"{code}-{seed}", "code_version": code}


def test_the_record_keeps_one_row_a_seed_across_code_versions(tmp_path):
    import pyarrow as pa
    import pyarrow.parquet as pq

    from arena.soak.record import SoakRecord
    from arena.soak.settings import SoakSettings

    spec = SoakSettings(scenario="four_robots", episodes=3).spec()
    first = SoakRecord(tmp_path, spec)
    for r in (soak_row(0), soak_row(1, error="RuntimeError: x"), soak_row(2)):
        first.add(r)
    assert len(table(tmp_path)) == 3, "each row is written as it comes"
    first.add(soak_row(1, code="b"))  # the rerun, on newer code, takes the failed row's place
    assert [(r["seed"], r["code_version"], r["error"]) for r in table(tmp_path)] == [
        (0, "a", None),
        (1, "b", None),
        (2, "a", None),
    ]
    # a table with two rows of one seed (no soak writes one): the finished row is kept
    path = tmp_path / "results.parquet"
    rows = table(tmp_path) + [soak_row(2, code="c", error="RuntimeError: y")]
    pq.write_table(pa.Table.from_pylist(rows, pq.read_schema(path)), path)
    again = SoakRecord(tmp_path, spec)
    assert again.load() == 3 and again.finished() == {0, 1, 2}
    assert [(r["seed"], r["code_version"]) for r in again.rows([0, 1, 2])] == [(0, "a"), (1, "b"), (2, "a")]
    assert [r["cell_key"] for r in pq.read_table(tmp_path / "superseded.parquet").to_pylist()] == ["c-2"]


class Scripted:
    """An executor that gives the rows it is told to (after checking the folder holds those it
    gave already), then raises what it is told to."""

    workers = 1
    where = "scripted"

    def __init__(self, folder, rows, then: BaseException | None = None) -> None:
        self.folder, self._rows, self._then = folder, rows, then
        self.closed = False

    def results(self, tasks):
        for k, r in enumerate(self._rows):
            on_disk = table(self.folder) if k else []
            assert [x["seed"] for x in on_disk] == [x["seed"] for x in self._rows[:k]]
            yield r
        if self._then is not None:
            raise self._then

    def close(self) -> None:
        self.closed = True


def test_each_episode_is_in_the_folder_as_it_comes_back_and_a_terminated_soak_keeps_them(tmp_path):
    from arena.soak.record import SoakRecord
    from arena.soak.runner import run_soak
    from arena.soak.settings import SoakSettings
    from arena.sweep.spec import load_spec
    from arena.sweep.version import code_version
    from run.signals import Terminated

    loaded = load_spec(tmp_path / "soak", code_version(), SoakSettings("four_robots", episodes=4).spec())
    pool = Scripted(tmp_path, [soak_row(0), soak_row(1), soak_row(2)], then=Terminated())
    outcome = run_soak(loaded, SoakRecord(tmp_path, loaded.spec), lambda: pool, progress=False)
    assert (outcome.ended_by, outcome.ran, outcome.kept, pool.closed) == ("terminate", 3, 0, True)
    assert [r["seed"] for r in table(tmp_path)] == [0, 1, 2]
    record = SoakRecord(tmp_path, loaded.spec)
    record.load()
    rest = Scripted(tmp_path, [])
    outcome = run_soak(loaded, record, lambda: rest, progress=False)
    assert (outcome.ran, outcome.kept, [r["seed"] for r in outcome.rows]) == (0, 3, [0, 1, 2])


def test_a_signal_just_after_an_episode_reached_the_folder_counts_that_episode(tmp_path, monkeypatch):
    from arena.soak.record import SoakRecord
    from arena.soak.runner import run_soak
    from arena.soak.settings import SoakSettings
    from arena.sweep.spec import load_spec
    from arena.sweep.version import code_version

    loaded = load_spec(tmp_path / "soak", code_version(), SoakSettings("four_robots", episodes=4).spec())
    add = SoakRecord.add

    def add_then_interrupted(self, row):
        add(self, row)
        raise KeyboardInterrupt

    monkeypatch.setattr(SoakRecord, "add", add_then_interrupted)
    pool = Scripted(tmp_path, [soak_row(0), soak_row(1)])
    outcome = run_soak(loaded, SoakRecord(tmp_path, loaded.spec), lambda: pool, progress=False)
    assert (outcome.ended_by, outcome.ran, outcome.kept, outcome.failed) == ("interrupt", 1, 0, 0)
    assert [r["seed"] for r in table(tmp_path)] == [0]
