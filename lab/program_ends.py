"""How a lab program's process ended, in the user's terms: one :class:`ProgramFailed` with a
kind to count it by (``timeout``, ``malformed``, ``crashed``, ``memory``, ...), from what its
process sent (a reply that is no JSON, an exception it raised) or how it exited (a signal of
its limits, a crash)."""

from __future__ import annotations

import json
import signal
from typing import Any

from lab.confinement import Limits


class ProgramFailed(Exception):
    """The program's job ends: ``kind`` says how (one word, for counting), the message
    what happened, in the user's terms."""

    def __init__(self, kind: str, message: str, traceback: str = "") -> None:
        super().__init__(message)
        self.kind = kind
        self.traceback = traceback


def decode_reply(line: bytes, what: str) -> Any:
    """A reply line as JSON, or the ``malformed`` verdict saying why it is none: not UTF-8,
    nested too deeply for the decoder, or not JSON (an integer of more digits than Python
    reads, too)."""
    try:
        text = line.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ProgramFailed(
            "malformed", f"{what}: the program's process sent a reply that is not UTF-8 (byte {exc.start})"
        ) from None
    try:
        return json.loads(text)
    except RecursionError:
        raise ProgramFailed(
            "malformed", f"{what}: the program's process sent a reply nested too deeply"
        ) from None
    except ValueError:
        raise ProgramFailed(
            "malformed", f"{what}: the program's process sent something that is not JSON"
        ) from None


def exit_verdict(
    code: int, what: str, limits: Limits, *, sandboxed: bool, killed_by_us: bool, last_words: str
) -> ProgramFailed:
    """Why the program's process, exited with ``code`` (its return code) during ``what``,
    ended: a limit's signal, memory (a SIGKILL the lab did not send), or a crash, with the
    ``last_words`` it printed."""
    if sandboxed and code > 128:
        code = 128 - code  # bubblewrap exits 128 + the signal its program died of
    if code == -signal.SIGXCPU:
        return ProgramFailed("cpu", f"{what}: the program used up its {limits.cpu_s} s of CPU time")
    if code == -signal.SIGXFSZ:
        mib = limits.output_bytes / (1 << 20)
        return ProgramFailed("output", f"{what}: the program wrote more than {mib:g} MiB of output")
    if code == -signal.SIGKILL and not killed_by_us:
        return ProgramFailed("memory", f"{what}: the program's process was killed (out of memory?)")
    if code < 0:
        name = signal.Signals(-code).name
        return ProgramFailed("crashed", f"{what}: the program's process died of {name}", last_words)
    return ProgramFailed("crashed", f"{what}: the program's process exited (code {code})", last_words)


def kind_of(exception_line: str) -> str:
    """How a program's exception counts: memory exhausted, output past its room (Python
    ignores SIGXFSZ, so the write fails instead), something it may not do (the
    confinement's refusals), or any other exception."""
    if exception_line.startswith("MemoryError"):
        return "memory"
    if "[Errno 27]" in exception_line:  # EFBIG: File too large
        return "output"
    if exception_line.startswith("PermissionError"):
        return "forbidden"
    return "exception"
