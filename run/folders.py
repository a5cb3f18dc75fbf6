"""Where a run writes: a new folder per run, and files replaced whole so that a reader never
sees half of one."""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from pathlib import Path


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


def write_atomically(path: Path, write: Callable[[Path], object]) -> None:
    """``write`` a temporary file beside ``path``, then rename it over ``path``: a reader sees
    the old file or the new one, never half of one."""
    tmp = path.with_name(f".{path.name}.tmp")
    write(tmp)
    os.replace(tmp, path)


def write_text_atomically(path: Path, text: str) -> None:
    write_atomically(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))
