"""What a lab server takes in one submission, in bytes (docs/lab.md lists them); the client
checks its own files against them before it sends anything, so an oversized program is
refused with its size and the limit rather than a connection the server cut."""

from __future__ import annotations

from lab.scenarios import MAX_SCENARIO_BYTES

MAX_PROGRAM_BYTES = 1 << 20
"""A Python program's source (UTF-8), or a policy's ONNX model (before its base64)."""
MAX_MANIFEST_BYTES = 64 * 1024
"""A policy's manifest (its TOML)."""
MAX_BODY_BYTES = (MAX_PROGRAM_BYTES * 4) // 3 + 4 + MAX_MANIFEST_BYTES + MAX_SCENARIO_BYTES + 64 * 1024
"""A whole submission: the program in base64 (a policy's), its manifest, its scenario and
room for the JSON around them."""
MAX_RESULTS_BYTES = 1 << 30
"""A job's results as its worker uploads them (its .tar.gz)."""

__all__ = [
    "MAX_BODY_BYTES",
    "MAX_MANIFEST_BYTES",
    "MAX_PROGRAM_BYTES",
    "MAX_RESULTS_BYTES",
    "MAX_SCENARIO_BYTES",
]


def too_big(what: str, size: int, limit: int) -> str:
    """The one sentence for anything over its limit."""
    unit, scale = ("MiB", 1 << 20) if limit >= 1 << 20 else ("KiB", 1 << 10)
    return f"{what} is {size:,} bytes: a lab server takes at most {limit:,} ({limit / scale:g} {unit})"
