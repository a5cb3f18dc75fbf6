"""The sweep's rows on disk: one Parquet table and a CSV beside it, rewritten whole (to a
temporary file, then renamed) so that a reader never sees half a table.

The table is written as the first row comes, then at most once a second while
cells finish, and at the end however the sweep ends; a sweep killed outright
loses at most the last second's rows. Rows of cells that are no longer in the sweep (another spec or
another code version) are moved to ``superseded.parquet``, never dropped.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from arena.sweep.spec import SweepSpec
from arena.sweep.worker import META
from run.folders import write_atomically

if TYPE_CHECKING:
    import pyarrow as pa

RESULTS = "results.parquet"
CSV = "results.csv"
SUPERSEDED = "superseded.parquet"


def schema(spec: SweepSpec) -> pa.Schema:
    """Columns: the parameters (scenario, feedback, grid keys, seed), the cell kind's figures,
    then the bookkeeping (key, code version, worker, wall time, error)."""
    import pyarrow as pa

    from arena.sweep.cells.registry import CELL_KINDS

    arrow = {bool: pa.bool_(), int: pa.int64(), float: pa.float64(), str: pa.string()}
    fields = [pa.field("scenario", pa.string()), pa.field("feedback", pa.string())]
    for key, values in spec.grid.items():
        if key in ("scenario", "feedback"):
            continue
        kinds = {type(v) for v in values}
        kind = float if kinds == {int, float} else kinds.pop()
        fields.append(pa.field(key, arrow[kind]))
    fields.append(pa.field("seed", pa.int64()))
    for figure in CELL_KINDS.load(spec.sweep.cell).figures:
        fields.append(pa.field(figure.name, arrow[figure.kind]))
    meta_types = {"wall_s": pa.float64()}
    fields += [pa.field(name, meta_types.get(name, pa.string())) for name in META]
    return pa.schema(fields)


class ResultTable:
    def __init__(
        self, folder: Path, spec: SweepSpec, order: dict[str, int] | None = None, flush_every_s: float = 1.0
    ) -> None:
        """``order``: cell key -> its place in the sweep; the table lists rows in that order."""
        self.folder = folder
        self.order = order or {}
        self.schema = schema(spec)
        self.rows: dict[str, dict[str, Any]] = {}
        self.flush_every_s = flush_every_s
        self._flushed_at = -math.inf  # the first row is on disk as it comes, then one write a period
        self._dirty = False

    def load(self, keep: set[str]) -> int:
        """Read the table a previous run left; rows whose key is not in ``keep`` move to
        ``superseded.parquet``. Returns how many moved."""
        import pyarrow.parquet as pq

        path = self.folder / RESULTS
        if not path.exists():
            return 0
        old = pq.read_table(path).to_pylist()
        stale = [row for row in old if row["cell_key"] not in keep]
        self.rows = {row["cell_key"]: row for row in old if row["cell_key"] in keep}
        if stale:
            self._append_superseded(stale)
            self._dirty = True
            self.flush()
        return len(stale)

    def finished(self) -> set[str]:
        """Keys of the cells that ran without an error (a resumed sweep runs the others again)."""
        return {key for key, row in self.rows.items() if row.get("error") is None}

    def add(self, row: dict[str, Any]) -> None:
        self.rows[row["cell_key"]] = row
        self._dirty = True
        if time.monotonic() - self._flushed_at >= self.flush_every_s:
            self.flush()

    def flush(self) -> None:
        """Write the Parquet table and the CSV (each atomically), if anything changed."""
        if not self._dirty:
            return
        import pyarrow.csv as pcsv
        import pyarrow.parquet as pq

        table = self.arrow()
        write_atomically(self.folder / RESULTS, lambda tmp: pq.write_table(table, tmp))
        write_atomically(self.folder / CSV, lambda tmp: pcsv.write_csv(table, tmp))
        self._dirty = False
        self._flushed_at = time.monotonic()

    def arrow(self) -> pa.Table:
        import pyarrow as pa

        names = self.schema.names
        rows = sorted(self.rows.values(), key=lambda row: self.order.get(row["cell_key"], len(self.order)))
        return pa.Table.from_pylist([{n: row.get(n) for n in names} for row in rows], self.schema)

    def _append_superseded(self, rows: list[dict[str, Any]]) -> None:
        import pyarrow as pa
        import pyarrow.parquet as pq

        path = self.folder / SUPERSEDED
        every = (pq.read_table(path).to_pylist() if path.exists() else []) + rows
        names = list(dict.fromkeys(name for row in every for name in row))
        table = pa.Table.from_pylist([{n: row.get(n) for n in names} for row in every])
        write_atomically(path, lambda tmp: pq.write_table(table, tmp))
