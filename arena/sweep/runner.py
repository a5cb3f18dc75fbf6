"""``arena sweep``: a spec's cells through an executor into the table, then the report.

However the sweep ends (every cell done, Ctrl-C, SIGTERM), the workers are
stopped and every finished row is written; ``--resume`` then runs only the
cells the table lacks (and those that failed).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from arena.errors import UsageError
from arena.run_folders import check_empty_out
from arena.sweep.drain import added_rows, drain
from arena.sweep.executors import EXECUTORS
from arena.sweep.spec import SPEC_COPY, LoadedSpec
from arena.sweep.table import ResultTable
from arena.sweep.worker import CellTask
from run.folders import new_run_folder, write_text_atomically


@dataclass(frozen=True)
class SweepOutcome:
    folder: Path
    cells: int
    ran: int
    """Cells run by this sweep."""
    kept: int
    """Cells a previous run of the sweep had finished (--resume)."""
    failed: int
    """Cells of this sweep that ended with an error."""
    superseded: int
    """Rows of a previous run moved aside: another spec or code version."""
    ended_by: str
    """"finished", "interrupt" or "terminate"."""
    rows: list[dict]
    """Every row the table holds: this sweep's and those a previous run finished."""
    where: str | None = None
    """Where the cells ran (None: none was left to run)."""


def sweep_folder(out: Path | None, resume: bool, stem: str, what: str = "sweep") -> Path:
    """Where a sweep writes: ``out`` to continue it (``resume``), a new or empty ``out``, or a
    new ``runs/<stem>-<timestamp>``."""
    if resume:
        if out is None or not (out / SPEC_COPY).is_file():
            raise UsageError(f"--resume needs --out: the folder of the {what} to continue")
        return out
    if out is None:
        return new_run_folder(Path("runs"), stem)
    check_empty_out(out, f"--resume continues the {what} in it")
    return out


def run_sweep(
    loaded: LoadedSpec,
    folder: Path,
    *,
    executor: str = "local",
    workers: int | None = None,
    address: str | None = None,
    resume: bool = False,
    progress: bool = True,
) -> SweepOutcome:
    spec, cells = loaded.spec, loaded.cells
    folder.mkdir(parents=True, exist_ok=True)
    write_text_atomically(folder / SPEC_COPY, spec.model_dump_json(indent=2))
    table = ResultTable(folder, spec, order={cell.key: k for k, cell in enumerate(cells)})
    superseded = table.load({cell.key for cell in cells}) if resume else 0
    done = table.finished()
    tasks = [
        CellTask(cell.key, spec.sweep.cell, cell.params, spec.sweep.duration_s, loaded.code_version)
        for cell in cells
        if cell.key not in done
    ]
    before = list(table.rows.values())
    drained = drain(
        tasks,
        lambda: EXECUTORS.load(executor)(spec.sweep.cell, workers, address),
        table.add,
        table.flush,
        total=len(cells),
        unit="cell",
        progress=progress,
    )
    rows = list(table.rows.values())
    new = added_rows(before, rows)
    return SweepOutcome(
        folder,
        len(cells),
        len(new),
        len(cells) - len(tasks),
        sum(row.get("error") is not None for row in new),
        superseded,
        drained.ended_by,
        rows,
        drained.where,
    )
