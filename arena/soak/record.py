"""A soak's folder as its episodes' record, keyed by seed: each episode's row is written to the
folder's table as it comes back (the table rewritten whole, atomically, for every row), so
that a soak stopped any way loses no episode that finished; a soak carried on in another
session (``--resume``) skips the seeds recorded and its summary counts every seed once.

A seed's row is its latest: a rerun (an episode that failed, run again on resuming) takes the
place of the failed row. Rows of older code are kept (a soak carried over sessions spans code
versions; each row names its own, and the summary counts them); two rows of one seed, which
no soak writes, are resolved on reading to one (a finished one first) and the other moved to
``superseded.parquet``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from arena.sweep.spec import SweepSpec
from arena.sweep.table import RESULTS, ResultTable


class SoakRecord:
    def __init__(self, folder: Path, spec: SweepSpec) -> None:
        self.folder = folder
        self._table = ResultTable(folder, spec, flush_every_s=0.0)
        self._key_of: dict[int, str] = {}
        """Seed -> the cell key of its row in the table."""

    def load(self) -> int:
        """Read the rows a previous session recorded; returns how many seeds they cover."""
        import pyarrow.parquet as pq

        path = self.folder / RESULTS
        if not path.exists():
            return 0
        best: dict[int, dict[str, Any]] = {}
        for row in pq.read_table(path).to_pylist():
            seed = int(row["seed"])
            if seed not in best or (best[seed].get("error") is not None and row.get("error") is None):
                best[seed] = row
        self._table.load({row["cell_key"] for row in best.values()})
        self._key_of = {seed: row["cell_key"] for seed, row in best.items()}
        self._table.order = {key: seed for seed, key in self._key_of.items()}
        return len(best)

    def finished(self) -> set[int]:
        """The seeds whose episodes ran to a row without an error."""
        rows = self._table.rows
        return {seed for seed, key in self._key_of.items() if rows[key].get("error") is None}

    def add(self, row: dict[str, Any]) -> None:
        """Record an episode's row (in place of any earlier row of its seed) and write the
        table at once."""
        seed = int(row["seed"])
        earlier = self._key_of.get(seed)
        if earlier is not None and earlier != row["cell_key"]:
            del self._table.rows[earlier]
        self._key_of[seed] = row["cell_key"]
        self._table.order[row["cell_key"]] = seed
        self._table.add(row)

    def flush(self) -> None:
        self._table.flush()

    def rows(self, seeds: list[int]) -> list[dict[str, Any]]:
        """The rows of these seeds that are recorded, in seed order."""
        rows = self._table.rows
        return [rows[self._key_of[seed]] for seed in seeds if seed in self._key_of]
