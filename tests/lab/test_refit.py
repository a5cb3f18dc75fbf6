"""``arena lab refit``: the twin fitted to the table jobs of a lab server's last days, found in
its state folder (the twin's jobs and older ones left out), through ``arena twin fit``."""

from __future__ import annotations

import json
import os
import time

import pytest

from arena.cli import main
from tests.twin.test_fit import RIMS, ROOT, SCENARIO, run_folder, table_run


def job(state, job_id: str, backend: str, age_days: float = 0.0):
    """A job's folder in ``state`` with a table run's results, as a server keeps them (the run's
    seed the id's last digit: seeds 2 and 3 drive a robot into the table's edge, which a fit
    survives to within a percent, not to the 0.2 % asked of these)."""
    results = state / "jobs" / job_id / "results"
    results.parent.mkdir(parents=True)
    run_folder(results, table_run(seed=int(job_id[-1])))
    summary = results / "summary.json"
    summary.write_text(json.dumps({**json.loads(summary.read_text()), "backend": backend}))
    stamp = time.time() - age_days * 86_400
    os.utime(summary, (stamp, stamp))
    return results


def test_refit_fits_the_table_jobs_of_the_last_days_alone(tmp_path, capsys):
    scenario = tmp_path / "fit_test.toml"
    scenario.write_text(SCENARIO.format(base=ROOT / "configs" / "arena.toml"))
    state = tmp_path / "lab-state"
    recent = [job(state, "job1", "hardware", 2.0), job(state, "job5", "hardware", 0.5)]
    job(state, "job3", "twin")
    job(state, "job4", "hardware", 9.0)
    profile = tmp_path / "lab-table.toml"
    argv = ["lab", "refit", "--state", str(state), "--out", str(profile), "--config", str(scenario)]
    assert main([*argv, "--json"]) == 0
    fit = json.loads(capsys.readouterr().out)
    assert fit["runs"] == [str(folder) for folder in recent]  # the oldest first
    assert fit["wheel_rim"]["2"][1]["value"] == pytest.approx(RIMS[2][1], rel=0.002)
    assert profile.read_text().startswith("# Fitted by arena twin fit to 2 run(s)")
    assert main([*argv, "--days", "0.1"]) == 2
    assert "no job ran on the table in the last 0.1 days (1 on the twin, 3 on the table before that)" in (
        capsys.readouterr().err
    )


def test_refit_of_a_folder_that_is_no_server_s_state_says_so(tmp_path, capsys):
    assert main(["lab", "refit", "--state", str(tmp_path), "--out", str(tmp_path / "p.toml")]) == 2
    assert "not a lab server's state (no jobs folder)" in capsys.readouterr().err
