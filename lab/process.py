"""The lab's side of a program's process: start it confined, ask it for ``setup`` and each
``step`` within a time budget, and say in one :class:`ProgramFailed` why it ended if it did.

The program never runs in the loop's process: a crash, a hang, a flood of output or
memory exhausted ends the program's process alone, and the lab stops the robots.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

from lab.confinement import Limits

MAX_REPLY_BYTES = 1 << 20
"""A reply longer than this is refused unread (four robots' commands take ~100 bytes)."""


class ProgramFailed(Exception):
    """The program's job ends: ``kind`` says how (one word, for counting), the message
    what happened, in the user's terms."""

    def __init__(self, kind: str, message: str, traceback: str = "") -> None:
        super().__init__(message)
        self.kind = kind
        self.traceback = traceback


class ProgramProcess:
    """One program, in a process of its own, from :meth:`start` to :meth:`close`."""

    def __init__(self, program: Path, scratch: Path, output: Path, limits: Limits | None = None) -> None:
        self.program = program.resolve()
        self.scratch = scratch.resolve()  # the process starts in it: relative paths would not hold
        self.output = output.resolve()
        self.limits = limits or Limits()
        self.unconfined: list[str] = []
        """What could not be confined on this machine (empty: everything)."""
        self.steps = 0
        self.step_s_total = 0.0
        self.step_s_max = 0.0
        self._process: subprocess.Popen[bytes] | None = None
        self._socket: socket.socket | None = None
        self._buffer = bytearray()
        self._killed_by_us = False

    # ------------------------------------------------------------- lifetime
    def start(self) -> None:
        """Start the process and wait until the program is imported (``setup_s``)."""
        if not self.program.is_file():
            raise ProgramFailed("missing", f"no program at {self.program}")
        if self.program.suffix == ".onnx":
            from lab.policy import PolicyError, PolicyManifest

            try:
                PolicyManifest.beside(self.program)
            except PolicyError as exc:
                raise ProgramFailed("malformed", str(exc)) from None
        self.scratch.mkdir(parents=True, exist_ok=True)
        ours, theirs = socket.socketpair()
        self._socket = ours
        package_root = str(Path(__file__).resolve().parent.parent)
        env = {
            "PATH": os.defpath,
            "PYTHONPATH": os.pathsep.join([package_root, *sys.path[1:]]),
            "PYTHONDONTWRITEBYTECODE": "1",
            "PYTHONUNBUFFERED": "1",
            "OPENBLAS_NUM_THREADS": "1",
            "OMP_NUM_THREADS": "1",
            "HOME": str(self.scratch),
            "TMPDIR": str(self.scratch),
            "LANG": "C.UTF-8",
        }
        limits = json.dumps(asdict(self.limits))
        fd = str(theirs.fileno())
        with open(self.output, "wb") as out:
            self._process = subprocess.Popen(
                [sys.executable, "-m", "lab.child", fd, str(self.program), str(self.scratch), limits],
                stdin=subprocess.DEVNULL,
                stdout=out,
                stderr=subprocess.STDOUT,
                cwd=self.scratch,
                env=env,
                pass_fds=(theirs.fileno(),),
                start_new_session=True,
            )
        theirs.close()
        ready = self._reply(self.limits.setup_s, "starting and importing the program")
        self.unconfined = list(ready.get("ready", {}).get("unconfined", []))

    def setup(self, info: dict[str, Any]) -> None:
        self._ask({"setup": info}, self.limits.setup_s, "setup(info)")

    def step(self, obs: dict[str, Any]) -> Any:
        """What ``step(obs)`` returned, as the (id, command) pairs it sent, unchecked."""
        started = time.perf_counter()
        reply = self._ask({"step": obs}, self.limits.step_s, "step(obs)")
        took = time.perf_counter() - started
        self.steps += 1
        self.step_s_total += took
        self.step_s_max = max(self.step_s_max, took)
        return reply["ok"]

    def close(self) -> None:
        """End the process: its socket closed, it has a moment to leave, then it is killed."""
        if self._socket is not None:
            self._socket.close()
            self._socket = None
        if self._process is not None and self._process.poll() is None:
            try:
                self._process.wait(timeout=1.0)
            except subprocess.TimeoutExpired:
                self._kill()
        if self._process is not None:
            self._process.wait()

    def __enter__(self) -> ProgramProcess:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------ messages
    def _ask(self, request: dict[str, Any], budget_s: float, what: str) -> dict[str, Any]:
        assert self._socket is not None, "start() first"
        try:
            self._socket.sendall(json.dumps(request).encode() + b"\n")
        except OSError:
            raise self._ended(what) from None
        return self._reply(budget_s, what)

    def _reply(self, budget_s: float, what: str) -> dict[str, Any]:
        line = self._read_line(time.monotonic() + budget_s, budget_s, what)
        try:
            reply = json.loads(line)
        except ValueError:
            raise ProgramFailed(
                "malformed", f"{what}: the program's process sent something unreadable"
            ) from None
        if not isinstance(reply, dict):
            raise ProgramFailed("malformed", f"{what}: the program's process sent something unreadable")
        if "error" in reply:
            text = str(reply["error"])
            last = text.strip().splitlines()[-1] if text.strip() else "an exception"
            raise ProgramFailed(_kind_of(last), f"{what} raised {last}", text)
        if "malformed" in reply:
            raise ProgramFailed("malformed", f"{what}: {reply['malformed']}")
        return reply

    def _read_line(self, deadline: float, budget_s: float, what: str) -> bytes:
        assert self._socket is not None
        while True:
            end = self._buffer.find(b"\n")
            if end >= 0:
                line = bytes(self._buffer[:end])
                del self._buffer[: end + 1]
                return line
            if len(self._buffer) > MAX_REPLY_BYTES:
                self._kill()
                raise ProgramFailed("malformed", f"{what}: a reply longer than {MAX_REPLY_BYTES} bytes")
            left = deadline - time.monotonic()
            if left <= 0:
                self._kill()
                raise ProgramFailed("timeout", f"{what} took longer than its {_seconds(budget_s)}: stopped")
            self._socket.settimeout(left)
            try:
                chunk = self._socket.recv(65536)
            except TimeoutError:
                continue
            except OSError:
                chunk = b""
            if not chunk:
                raise self._ended(what)
            self._buffer += chunk

    # --------------------------------------------------------------- ends
    def _kill(self) -> None:
        if self._process is not None and self._process.poll() is None:
            self._killed_by_us = True
            try:
                os.killpg(self._process.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            self._process.wait()

    def _ended(self, what: str) -> ProgramFailed:
        """Why the process went away during ``what``."""
        assert self._process is not None
        try:
            code = self._process.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            self._kill()
            return ProgramFailed("crashed", f"{what}: the program's process stopped answering")
        limits = self.limits
        if code == -signal.SIGXCPU:
            return ProgramFailed("cpu", f"{what}: the program used up its {limits.cpu_s} s of CPU time")
        if code == -signal.SIGXFSZ:
            mib = limits.output_bytes / (1 << 20)
            return ProgramFailed("output", f"{what}: the program wrote more than {mib:g} MiB of output")
        if code == -signal.SIGKILL and not self._killed_by_us:
            return ProgramFailed("memory", f"{what}: the program's process was killed (out of memory?)")
        last_words = self._output_tail()
        if code < 0:
            name = signal.Signals(-code).name
            return ProgramFailed("crashed", f"{what}: the program's process died of {name}", last_words)
        return ProgramFailed("crashed", f"{what}: the program's process exited (code {code})", last_words)

    def _output_tail(self, lines: int = 20) -> str:
        """The end of what the process printed (where it died before it could say why)."""
        try:
            with open(self.output, "rb") as out:
                out.seek(max(out.seek(0, os.SEEK_END) - 8192, 0))
                return "\n".join(out.read().decode(errors="replace").splitlines()[-lines:])
        except OSError:
            return ""


def _seconds(budget_s: float) -> str:
    return f"{budget_s * 1000:g} ms" if budget_s < 1 else f"{budget_s:g} s"


def _kind_of(exception_line: str) -> str:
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
