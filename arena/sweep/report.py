"""``arena report``: a sweep folder's table, grouped over seeds, beside the reference's figures,
with the spec's plots and a verdict on each of its findings.

A group is every cell with the same parameters but the seed; its figure is
the mean over the cells that ran (``±`` the standard deviation over seeds).
A bool figure's mean is the fraction of cells where it held. The ratio is
ours over the reference's.
"""

from __future__ import annotations

import math
import re
import statistics
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from arena.sweep.spec import (
    FindingSpec,
    PlotSpec,
    ReferenceRow,
    Scalar,
    SweepSpec,
    same_value,
    spec_of_folder,
)
from arena.sweep.table import RESULTS
from run.folders import write_text_atomically

REPORT = "report.md"
BOOKKEEPING = {"seed", "cell_key", "cell", "code_version", "worker", "wall_s", "error", "traceback"}


@dataclass
class Group:
    params: dict[str, Any]
    """The group's parameters (a column a row lacks is None)."""
    rows: list[dict[str, Any]] = field(default_factory=list)
    failed: int = 0

    def values(self, figure: str) -> list[float]:
        return [float(r[figure]) for r in self.rows if r.get(figure) is not None]


@dataclass(frozen=True)
class FindingResult:
    finding: str
    reproduced: bool | None
    """None: there were no rows to judge it on."""
    verdict: str
    evidence: str


@dataclass(frozen=True)
class SweepReport:
    path: Path
    groups: list[Group]
    findings: list[FindingResult]


def read_rows(folder: Path) -> list[dict[str, Any]]:
    import pyarrow.parquet as pq

    path = folder / RESULTS
    if not path.exists():
        raise FileNotFoundError(f"{path}: no results table (is {folder} a sweep folder?)")
    return pq.read_table(path).to_pylist()


def param_names(spec: SweepSpec) -> list[str]:
    return ["scenario", "feedback", *(k for k in spec.grid if k not in ("scenario", "feedback"))]


def group_rows(rows: list[dict[str, Any]], spec: SweepSpec) -> list[Group]:
    """Rows grouped by their parameters but the seed, in the table's order."""
    names = param_names(spec)
    groups: dict[tuple, Group] = {}
    for row in rows:
        params = {n: row.get(n) for n in names}
        group = groups.setdefault(tuple(params.values()), Group(params))
        if row.get("error") is None:
            group.rows.append(row)
        else:
            group.failed += 1
    return list(groups.values())


def matches(params: dict[str, Any], where: dict[str, Scalar]) -> bool:
    return all(k in params and params[k] is not None and same_value(params[k], v) for k, v in where.items())


def reference_for(group: Group, references: list[ReferenceRow]) -> ReferenceRow | None:
    return next((ref for ref in references if matches(group.params, ref.where)), None)


def mean_sd(values: list[float]) -> tuple[float, float] | None:
    if not values:
        return None
    return statistics.fmean(values), statistics.stdev(values) if len(values) > 1 else 0.0


def fmt(value: float | None) -> str:
    if value is None or not math.isfinite(value):
        return "-"
    size = abs(value)
    if size >= 1000:
        return f"{value:,.0f}"
    if size >= 10:
        return f"{value:.1f}"
    return f"{value:.3g}"


def evaluate(finding: FindingSpec, rows: list[dict[str, Any]]) -> FindingResult:
    """Judge one finding on the rows that ran. A trend holds when the means move the right way
    at every step and the change from the first value to the last is more than twice its
    standard error; a comparison, when the difference is. Rows are paired by seed where both
    sides ran the same seeds (a seed is the same route and noise): the spread between routes
    then does not hide a change every route shows."""
    chosen = [r for r in rows if r.get("error") is None and matches(r, finding.where)]
    chosen = [r for r in chosen if r.get(finding.y) is not None]
    trend = finding.increases_with or finding.decreases_with
    if trend is not None:
        by_x: dict[Any, list[dict[str, Any]]] = {}
        for row in chosen:
            by_x.setdefault(row[trend], []).append(row)
        if len(by_x) < 2:
            return FindingResult(finding.text, None, "not judged", f"fewer than two values of {trend} ran")
        xs = sorted(by_x)
        means = [statistics.fmean(float(r[finding.y]) for r in by_x[x]) for x in xs]
        sign = 1.0 if finding.increases_with else -1.0
        steps = [sign * (b - a) > 0 for a, b in zip(means, means[1:], strict=False)]
        change = _difference(by_x[xs[-1]], by_x[xs[0]], finding.y)
        evidence = (
            f"{finding.y} "
            + ", ".join(f"{fmt(m)} at {x}" for x, m in zip(xs, means, strict=True))
            + f"; {change.describe()}"
        )
        if max(means) - min(means) <= 1e-12 * max(1.0, max(abs(m) for m in means)):
            return FindingResult(finding.text, False, "does not hold: no change", evidence)
        if sign * change.mean <= 0:
            return FindingResult(finding.text, False, "does not hold", evidence)
        if not change.clear():
            return FindingResult(finding.text, False, "does not hold: within the seeds' spread", evidence)
        if all(steps):
            return FindingResult(finding.text, True, "holds", evidence)
        return FindingResult(finding.text, False, "holds end to end, not at every step", evidence)
    side = finding.lower if finding.lower is not None else finding.higher
    assert side is not None and finding.than is not None
    ours = [r for r in chosen if matches(r, side)]
    theirs = [r for r in chosen if matches(r, finding.than)]
    if not ours or not theirs:
        return FindingResult(finding.text, None, "not judged", "no rows ran on one side of the comparison")
    a = statistics.fmean(float(r[finding.y]) for r in ours)
    b = statistics.fmean(float(r[finding.y]) for r in theirs)
    difference = _difference(ours, theirs, finding.y)
    evidence = (
        f"{finding.y} {fmt(a)} (n {len(ours)}, {_where(side)}) against {fmt(b)} (n {len(theirs)}, "
        f"{_where(finding.than)}); {difference.describe()}"
    )
    right_way = a < b if finding.lower is not None else a > b
    if not right_way:
        return FindingResult(finding.text, False, "does not hold", evidence)
    if not difference.clear():
        return FindingResult(finding.text, False, "does not hold: within the seeds' spread", evidence)
    return FindingResult(finding.text, True, "holds", evidence)


@dataclass(frozen=True)
class Difference:
    mean: float
    """Mean of one side less the other's."""
    se: float | None
    """Its standard error (None: one cell a side, nothing to tell the spread by)."""
    pairs: int
    """Seeds both sides ran (0: the sides were compared unpaired)."""

    def clear(self) -> bool:
        """More than twice its standard error (or, with no spread to judge, any change)."""
        return self.se is None or abs(self.mean) > 2 * self.se

    def describe(self) -> str:
        how = f"paired over {self.pairs} seeds" if self.pairs else "unpaired"
        spread = "one cell a side" if self.se is None else f"± {fmt(2 * self.se)} (2 s.e.)"
        return f"difference {fmt(self.mean)} {spread}, {how}"


def _difference(a_rows: list[dict[str, Any]], b_rows: list[dict[str, Any]], y: str) -> Difference:
    def by_seed(rows: list[dict[str, Any]]) -> dict[Any, float]:
        seeds: dict[Any, list[float]] = {}
        for row in rows:
            seeds.setdefault(row.get("seed"), []).append(float(row[y]))
        return {seed: statistics.fmean(values) for seed, values in seeds.items()}

    a, b = by_seed(a_rows), by_seed(b_rows)
    common = sorted(set(a) & set(b), key=str)
    if len(common) >= 2:
        diffs = [a[s] - b[s] for s in common]
        return Difference(
            statistics.fmean(diffs), statistics.stdev(diffs) / math.sqrt(len(diffs)), len(common)
        )
    va, vb = [float(r[y]) for r in a_rows], [float(r[y]) for r in b_rows]
    mean = statistics.fmean(va) - statistics.fmean(vb)
    if len(va) < 2 or len(vb) < 2:
        return Difference(mean, None, 0)
    se = math.sqrt(statistics.variance(va) / len(va) + statistics.variance(vb) / len(vb))
    return Difference(mean, se, 0)


def _where(where: dict[str, Any]) -> str:
    return ", ".join(f"{k} {v}" for k, v in where.items())


def write_report(folder: Path) -> SweepReport:
    """``folder/report.md`` and its plots, from the spec the folder ran and its results table."""
    spec = spec_of_folder(folder)
    rows = read_rows(folder)
    groups = group_rows(rows, spec)
    findings = [evaluate(f, rows) for f in spec.finding]
    plots = [_plot(folder, k, plot, groups, spec) for k, plot in enumerate(spec.plot)]
    path = folder / REPORT
    text = _markdown(spec, rows, groups, findings, plots)
    write_text_atomically(path, text)
    return SweepReport(path, groups, findings)


def _markdown(
    spec: SweepSpec,
    rows: list[dict[str, Any]],
    groups: list[Group],
    findings: list[FindingResult],
    plots: list[str],
) -> str:
    failed = sum(g.failed for g in groups)
    versions = sorted({str(r["code_version"]) for r in rows})
    lines = [f"# Sweep `{spec.sweep.name}`", ""]
    if spec.sweep.description:
        lines += [spec.sweep.description, ""]
    lines += [
        f"{len(rows)} cells ({spec.sweep.cell}, {len(groups)} settings over seeds), {failed} failed; "
        f"code {', '.join(versions)}.",
        "",
    ]
    varied = [n for n in param_names(spec) if len({_key(g.params[n]) for g in groups}) > 1]
    figures = spec.report.figures
    referenced = {name for ref in spec.reference for name in ref.figures}
    header = [*varied, "cells"]
    for figure in figures:
        header += [figure, "reference", "ratio"] if figure in referenced else [figure]
    lines += ["| " + " | ".join(header) + " |", "|" + " --- |" * len(header)]
    for group in groups:
        reference = reference_for(group, spec.reference)
        cells = [str(group.params[n]) for n in varied]
        cells.append(f"{len(group.rows)}" + (f" ({group.failed} failed)" if group.failed else ""))
        for figure in figures:
            stats = mean_sd(group.values(figure))
            cells.append("-" if stats is None else f"{fmt(stats[0])} ± {fmt(stats[1])}")
            if figure in referenced:
                ref = None if reference is None else reference.figures.get(figure)
                cells.append(fmt(ref))
                ratio = stats[0] / ref if stats is not None and ref else None
                cells.append(fmt(ratio))
        lines.append("| " + " | ".join(cells) + " |")
    lines.append("")
    if referenced:
        lines += [f"Reference: {spec.sweep.reference or 'the spec'}; ratio = ours / reference.", ""]
        notes = [(ref.where, ref.note) for ref in spec.reference if ref.note]
        lines += [f"- {_where(where)}: {note}" for where, note in notes]
        if notes:
            lines.append("")
    if findings:
        lines += ["## Findings", ""]
        for result in findings:
            lines.append(f"- **{result.verdict}**: {result.finding} ({result.evidence})")
        lines.append("")
    if plots:
        lines += ["## Plots", ""] + [f"![{name}]({name})" for name in plots] + [""]
    failures = [r for r in rows if r.get("error") is not None]
    if failures:
        lines += ["## Failed cells", ""]
        for row in failures[:20]:
            where = _where({n: row.get(n) for n in (*varied, "seed")})
            lines.append(f"- {where}: {row['error']}")
        if len(failures) > 20:
            lines.append(f"- and {len(failures) - 20} more (the table's `error` column)")
        lines.append("")
    return "\n".join(lines)


def _key(value: Any) -> Any:
    return round(value, 12) if isinstance(value, float) else value


def _plot(folder: Path, index: int, plot: PlotSpec, groups: list[Group], spec: SweepSpec) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    lines: dict[Any, list[tuple[Any, float, float]]] = {}
    for group in groups:
        stats = mean_sd(group.values(plot.y))
        if stats is None:
            continue
        label = group.params.get(plot.group) if plot.group else None
        lines.setdefault(label, []).append((group.params[plot.x], *stats))
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for label, points in lines.items():
        points.sort(key=lambda p: p[0])
        xs, means, sds = zip(*points, strict=True)
        name = f"{plot.group} {label}" if plot.group else "ours"
        ax.errorbar(_axis(xs), means, yerr=sds, marker="o", capsize=3, label=name)
    refs = [
        (ref.where[plot.x], ref.figures[plot.y])
        for ref in spec.reference
        if plot.x in ref.where and plot.y in ref.figures
    ]
    if refs:
        ax.plot(_axis([x for x, _ in refs]), [y for _, y in refs], "kx", markersize=9, label="reference")
    if plot.log_y:
        ax.set_yscale("log")
    ax.set_xlabel(plot.x)
    ax.set_ylabel(plot.y)
    ax.set_title(f"{spec.sweep.name}: {plot.y} against {plot.x} (mean ± sd over seeds)", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    name = f"plot_{index}_" + re.sub(r"[^A-Za-z0-9_]+", "_", f"{plot.y}_vs_{plot.x}") + ".png"
    fig.tight_layout()
    fig.savefig(folder / name, dpi=100)
    plt.close(fig)
    return name


def _axis(values: Any) -> list[Any]:
    """Numbers stay numbers (a numeric axis); anything else becomes a category."""
    values = list(values)
    if all(isinstance(v, int | float) and not isinstance(v, bool) for v in values):
        return values
    return [str(v) for v in values]
