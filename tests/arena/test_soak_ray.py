"""``arena soak --ray ADDRESS``: the rows a Ray cluster gives are the pool's; on a cluster of
two one-core Ray nodes on this machine, one of them killed while its episode runs, every asked
seed is recorded once, the killed node's episode run again on the other, the summary counting
each once."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
EPISODES = 6


@pytest.mark.xdist_group("ray")  # one Ray test at a time: the machine has two cores
def test_a_soak_runs_its_episodes_on_ray_with_the_rows_the_pool_gives(tmp_path, capsys, ray_head):
    # the swarms' soaks are more than a machine's day: `--ray ADDRESS` takes them to a cluster;
    # here the tests' Ray head, the command in a process of its own (a process that has run
    # Ray is no parent to fork pool workers from)
    import pyarrow.parquet as pq

    from arena.cli import main

    # 10 s: long enough that a robot is blinded while it drives (3 s proves nothing: no check)
    arguments = ["soak", "--episodes", "1", "--duration", "10", "--no-progress"]
    assert main([*arguments, "--workers", "1", "--out", str(tmp_path / "pool")]) == 0
    capsys.readouterr()
    command = [sys.executable, "-m", "arena.cli", *arguments, "--ray", ray_head]
    done = subprocess.run(
        [*command, "--out", str(tmp_path / "ray")], capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)
    assert summary["episodes"] == 1 and summary["complete"] and summary["crashes"] == 0, summary
    assert (summary["executor"], summary["address"], summary["nodes"]) == ("ray", ray_head, 1)
    timing = {"wall_s", "worker"}
    pool, ray = (
        [
            {k: v for k, v in r.items() if k not in timing}
            for r in pq.read_table(tmp_path / f / "results.parquet").to_pylist()
        ]
        for f in ("pool", "ray")
    )
    assert pool == ray


@pytest.mark.xdist_group("ray")
def test_a_node_killed_mid_soak_loses_no_episode_and_counts_none_twice(tmp_path):
    pytest.importorskip("ray")
    import pyarrow.parquet as pq

    folder = tmp_path / "soak"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}  # the nodes' workers import the test's cells
    done = subprocess.run(
        [sys.executable, "-m", "tests.arena.soak_cluster", str(folder), str(EPISODES)],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=ROOT,
        env=env,
    )
    assert done.returncode == 0, done.stderr[-4000:]
    cluster = json.loads((tmp_path / "cluster.json").read_text())
    starts, (killed,) = cluster["starts"], cluster["killed"]
    assert {node for _, node in starts} == set(cluster["nodes"]), "an episode ran on every node"
    lost = [seed for seed, node in starts if node == killed]
    assert lost, "the node died with an episode on it"
    for seed in lost:
        assert any(s == seed and node != killed for s, node in starts), f"seed {seed} not run again"

    rows = pq.read_table(folder / "results.parquet").to_pylist()
    assert sorted(row["seed"] for row in rows) == list(range(EPISODES)), "each seed once, none lost"
    assert all(row["error"] is None for row in rows)
    assert not any(row["worker"].startswith(f"node {killed[:12]}") for row in rows)
    summary = json.loads((folder / "soak.json").read_text())
    assert (summary["episodes"], summary["crashes"], summary["robots"], summary["robots_reached"]) == (
        EPISODES,
        0,
        4 * EPISODES,
        4 * EPISODES,
    )
    assert (summary["executor"], summary["nodes"], summary["workers"]) == ("ray", 2, 2)
    assert summary["passed"] and summary["complete"] and summary["ended_by"] == "finished"
