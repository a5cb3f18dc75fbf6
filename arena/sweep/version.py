"""The code's version, as a cell's key and row record it: the package version and a digest of
the source and config files, so that a resumed sweep never mixes rows of other code."""

from __future__ import annotations

import functools
import hashlib
from importlib import metadata
from pathlib import Path

from stack.config.paths import CONFIG_DIR

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("stack", "twin", "hardware", "envs", "arena")


@functools.cache
def code_version() -> str:
    digest = hashlib.sha256()
    files = [p for package in PACKAGES for p in sorted((ROOT / package).rglob("*.py"))]
    files += sorted(CONFIG_DIR.rglob("*.toml"))
    for path in files:
        digest.update(str(path.relative_to(ROOT)).encode())
        digest.update(path.read_bytes())
    try:
        release = metadata.version("microbot-arena")
    except metadata.PackageNotFoundError:
        release = "unknown"
    return f"{release}+{digest.hexdigest()[:12]}"
