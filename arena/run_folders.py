"""Where a job writes: a new folder per run, and the check that ``--out`` holds nothing else."""

from __future__ import annotations

import time
from pathlib import Path

from arena.errors import UsageError


def new_run_folder(root: Path, stem: str) -> Path:
    """A new, empty folder ``root/stem-<timestamp>`` (with ``-1``, ``-2``... when runs start in
    the same second): two runs never write into one folder."""
    stamp = time.strftime("%Y%m%d-%H%M%S")
    for k in range(1000):
        path = root / (f"{stem}-{stamp}" if k == 0 else f"{stem}-{stamp}-{k}")
        try:
            path.mkdir(parents=True)
            return path
        except FileExistsError:
            continue
    raise RuntimeError(f"no free run folder under {root}")


def check_empty_out(out: Path, hint: str) -> None:
    """Refuse an ``--out`` that is a file, or a folder that holds files already; ``hint`` says
    what the user can do instead."""
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out {out}: not a folder")
    if out.is_dir() and any(out.iterdir()):
        raise UsageError(f"--out {out}: the folder holds files of another run ({hint})")
