"""The report from a table of known rows: means over seeds, the reference beside them with
the ratio, and verdicts that follow the numbers."""

from __future__ import annotations

import pytest

from arena.sweep.report import evaluate, write_report
from arena.sweep.spec import SPEC_COPY, FindingSpec, load_spec
from arena.sweep.table import ResultTable


def row(nodes: int, seed: int, time_s: float, cost_m: float, error: str | None = None, **params):
    return {
        "scenario": "small",
        "feedback": "truth",
        "planner.planner": params.get("planner", "rrtstar"),
        "planner.nodes": nodes,
        "seed": seed,
        "time_s": time_s,
        "cost_m": cost_m,
        "cell_key": f"{params.get('planner', 'rrtstar')}-{nodes}-{seed}",
        "code_version": "v1",
        "error": error,
    }


def test_trends_follow_the_group_means():
    rows = [row(300, s, 1.0 + s, 0.9) for s in range(3)] + [row(600, s, 3.0, 0.8) for s in range(3)]
    rows += [row(900, 0, 2.5, 0.7)]
    longer = FindingSpec(text="t", y="time_s", increases_with="planner.nodes")
    shorter = FindingSpec(text="c", y="cost_m", decreases_with="planner.nodes")
    result = evaluate(longer, rows)  # means 2.0, 3.0, 2.5
    assert (result.reproduced, result.verdict) == (False, "holds end to end, not at every step")
    assert "time_s 2 at 300, 3 at 600, 2.5 at 900" in result.evidence
    assert evaluate(shorter, rows).verdict == "holds"
    flat = FindingSpec(text="f", y="cost_m", increases_with="seed", where={"planner.nodes": 600})
    assert evaluate(flat, rows).verdict == "does not hold: no change"


def test_comparisons_and_failed_rows():
    rows = [row(300, s, 1.0, 0.9) for s in range(2)] + [
        row(600, 0, 5.0, 0.8),
        row(600, 1, 0.0, 0.0, error="boom"),
    ]
    lower = FindingSpec(text="l", y="time_s", lower={"planner.nodes": 300}, than={"planner.nodes": 600})
    result = evaluate(lower, rows)
    assert result.reproduced is True
    assert "time_s 1 (n 2, planner.nodes 300) against 5 (n 1, planner.nodes 600)" in result.evidence
    nothing = FindingSpec(
        text="n", y="time_s", higher={"planner.planner": "informed"}, than={"planner.nodes": 300}
    )
    assert evaluate(nothing, rows).reproduced is None


def test_the_report_puts_the_reference_beside_the_means(tmp_path, write_spec):
    loaded = load_spec(write_spec(), "v1")
    folder = tmp_path / "sweep"
    folder.mkdir()
    (folder / SPEC_COPY).write_text(loaded.spec.model_dump_json())
    table = ResultTable(folder, loaded.spec)
    for planner in ("rrtstar", "informed"):
        for s in range(3):
            table.add(row(300, s, 0.01, 0.4 + 0.1 * s, planner=planner))
            table.add(row(600, s, 0.02, 0.35 + 0.1 * s, planner=planner))  # 5 cm shorter on every seed
    table.add(row(600, 9, 0.0, 0.0, error="PlanningError: start inside an obstacle", planner="informed"))
    table.flush()
    report = write_report(folder)
    text = report.path.read_text()
    lines = text.splitlines()
    header = next(line for line in lines if line.startswith("| planner.planner"))
    assert header.split(" | ")[2:6] == ["cells", "time_s", "cost_m", "reference"]
    rrt300 = next(line for line in lines if line.startswith("| rrtstar | 300 |"))
    # cost 0.4, 0.5, 0.6: mean 0.5, sd 0.1, reference 0.5, ratio 1
    assert rrt300.endswith("| 0.5 ± 0.1 | 0.5 | 1 |")
    assert "difference -0.05 ± 0 (2 s.e.), paired over 3 seeds" in text
    assert (
        next(line for line in lines if line.startswith("| informed | 600 |")).split(" | ")[2]
        == "3 (1 failed)"
    )
    assert "- **holds**: more nodes, shorter routes" in text
    assert "PlanningError: start inside an obstacle" in text
    assert (folder / "plot_0_cost_m_vs_planner_nodes.png").stat().st_size > 5000
    assert [f.verdict for f in report.findings] == ["holds"]


def test_a_change_inside_the_spread_of_the_seeds_does_not_hold():
    noisy = [row(300, s, 1.0, c) for s, c in enumerate([0.9, 0.5, 0.7])]
    noisy += [row(600, s, 1.0, c) for s, c in enumerate([0.6, 0.7, 0.6])]  # mean 0.03 lower
    finding = FindingSpec(text="c", y="cost_m", decreases_with="planner.nodes")
    result = evaluate(finding, noisy)
    assert (result.reproduced, result.verdict) == (False, "does not hold: within the seeds' spread")
    # the same means, but every seed's route 0.03 shorter: paired, the change is clear
    steady = [row(300, s, 1.0, 0.63 + 0.1 * s) for s in range(3)] + [
        row(600, s, 1.0, 0.6 + 0.1 * s) for s in range(3)
    ]
    assert evaluate(finding, steady).verdict == "holds"


@pytest.mark.parametrize("broken", ["", "{not json"])
def test_a_folder_without_a_readable_spec_is_named(tmp_path, broken):
    from arena.sweep.spec import SpecError

    if broken:
        (tmp_path / SPEC_COPY).write_text(broken)
    with pytest.raises(SpecError, match=str(tmp_path)):
        write_report(tmp_path)
