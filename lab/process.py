"""The lab's side of a program's process: start it confined, ask it for ``setup`` and each
``step`` within a time budget, and say in one :class:`~lab.program_ends.ProgramFailed` why it
ended if it did (:mod:`lab.program_ends` reads its replies and its exit).

The program never runs in the loop's process: a crash, a hang, a flood of output or
memory exhausted ends the program's process alone, and the lab stops the robots. The
process runs in the lab's sandbox (:mod:`lab.sandbox`: bubblewrap, a cgroup where the
machine delegates one) where this machine has one; its scratch, a tmpfs there, is copied
out as plain files when it ends (:mod:`lab.sandbox.scratch`).
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

from lab.confinement import Limits
from lab.program_ends import ProgramFailed, decode_reply, exit_verdict, kind_of
from lab.sandbox.bwrap import PROGRAM_DIR, SANDBOX_UID, SCRATCH, SandboxSpec, bwrap_command, through_fd
from lab.sandbox.cgroup import CgroupLimits, CgroupPlace
from lab.sandbox.probe import Machine, probe
from lab.sandbox.scratch import MAX_FILES, open_scratch, take_out

MAX_REPLY_BYTES = 1 << 20
"""A reply longer than this is refused unread (four robots' commands take ~100 bytes)."""
STEP_WAIT_FACTOR = 50
"""On a budget of CPU time (:attr:`ProgramProcess.steps_on_cpu`), how many budgets of wall a
step may take while it waits for a core: a program that sleeps spends no CPU time, and is
stopped after this."""
CLOCK_TICKS = os.sysconf("SC_CLK_TCK")
"""The unit of a process's CPU time in ``/proc/PID/stat`` [1/s]."""


class ProgramProcess:
    """One program, in a process of its own, from :meth:`start` to :meth:`close`."""

    def __init__(
        self,
        program: Path,
        scratch: Path,
        output: Path,
        limits: Limits | None = None,
        machine: Machine | None = None,
    ) -> None:
        self.program = program.resolve()
        self.scratch = scratch.resolve()  # the process starts in it: relative paths would not hold
        self.output = output.resolve()
        self.limits = limits or Limits()
        self.machine = machine or probe()
        self.unconfined: list[str] = []
        """What could not be confined on this machine (empty: everything)."""
        self.steps = 0
        self.step_s_total = 0.0
        self.step_s_max = 0.0
        self._process: subprocess.Popen[bytes] | None = None
        self._socket: socket.socket | None = None
        self._buffer = bytearray()
        self._killed_by_us = False
        self._info: int | None = None
        self._scratch_fd: int | None = None
        self._cgroup: Path | None = None
        self._program_pid: int | None = None
        self.steps_on_cpu = False
        """Each step's budget is the program's CPU time, not the wall's (:meth:`start`)."""

    # ------------------------------------------------------------- lifetime
    def start(self, *, steps_on_cpu: bool = False) -> None:
        """Start the process and wait until the program is imported (``setup_s``). With
        ``steps_on_cpu``, each step's budget (``step_s``) is the program's CPU time: on a
        twin ticking as fast as it can nothing waits for a step but the run, and the wall
        would count the machine's load against the program."""
        self.steps_on_cpu = steps_on_cpu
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
        fd = str(theirs.fileno())
        keep = [theirs.fileno()]
        sandboxed = self.machine.bwrap is not None
        settings = {"limits": asdict(self.limits), "sandboxed": sandboxed, "uid": None}
        if sandboxed:
            info, info_theirs = os.pipe()
            self._info = info
            keep.append(info_theirs)
            settings["uid"] = SANDBOX_UID if self.machine.as_root else None
            inner = [sys.executable, "-m", "lab.child", fd, str(PROGRAM_DIR / self.program.name)]
            command, given = self._sandbox([*inner, str(SCRATCH), json.dumps(settings)], info_theirs)
            keep += given
            home = str(SCRATCH)
        else:
            command = [sys.executable, "-m", "lab.child", fd, str(self.program), str(self.scratch)]
            command.append(json.dumps(settings))
            home = str(self.scratch)
        package_root = str(Path(__file__).resolve().parent.parent)
        env = {
            "PATH": os.defpath,
            "PYTHONPATH": os.pathsep.join([package_root, *sys.path[1:]]),
            "PYTHONDONTWRITEBYTECODE": "1",
            "PYTHONUNBUFFERED": "1",
            "OPENBLAS_NUM_THREADS": "1",
            "OMP_NUM_THREADS": "1",
            "HOME": home,
            "TMPDIR": home,
            "LANG": "C.UTF-8",
        }
        try:
            with open(self.output, "wb") as out:
                self._process = subprocess.Popen(
                    command,
                    stdin=subprocess.DEVNULL,
                    stdout=out,
                    stderr=subprocess.STDOUT,
                    cwd=self.scratch,
                    env=env,
                    pass_fds=keep,
                    start_new_session=True,
                )
        finally:
            theirs.close()
            for kept in keep[1:]:
                os.close(kept)
        what = "starting and importing the program"
        ready = self._reply(self.limits.setup_s, what).get("ready")
        unconfined = ready.get("unconfined") if isinstance(ready, dict) else None
        if not (isinstance(unconfined, list) and all(isinstance(part, str) for part in unconfined)):
            raise self._forged(f"{what}: the program's process sent something else than ready")
        self.unconfined = [*self.machine.missing, *unconfined]
        if sandboxed:
            first = self._sandbox_pid()
            self._scratch_fd = open_scratch(first, SCRATCH)
            self._program_pid = _child_of(first)
        else:
            self._program_pid = self._process.pid

    def _sandbox(self, inner: list[str], info_fd: int) -> tuple[list[str], list[int]]:
        """bubblewrap's command for ``inner``, in a cgroup of its own where there is one, and
        the descriptors it is given: the program's files, and its options (``--args``)."""
        assert self.machine.bwrap is not None
        files = [self.program]
        if self.program.suffix == ".onnx":
            from lab.policy import manifest_path

            files.append(manifest_path(self.program))
        given = [(path.name, os.open(path, os.O_RDONLY | os.O_CLOEXEC)) for path in files]
        spec = SandboxSpec(tuple(given), self.limits.scratch_bytes, info_fd, self.machine.as_root)
        with tempfile.TemporaryFile() as listing:
            options_fd = os.dup(listing.fileno())
            command, options = through_fd(bwrap_command(self.machine.bwrap, spec, inner), options_fd)
            listing.write(options)
            listing.flush()
            os.lseek(options_fd, 0, os.SEEK_SET)
        descriptors = [options_fd, *(fd for _, fd in given)]
        place: CgroupPlace | None = self.machine.cgroup
        if place is None:
            return command, descriptors
        limits = self.limits
        self._cgroup = place.make(
            CgroupLimits(limits.memory_bytes + limits.scratch_bytes, limits.cpus, limits.processes)
        )
        # the shell joins the cgroup, then becomes bubblewrap: all it starts is in it
        procs = str(self._cgroup / "cgroup.procs")
        return ["/bin/sh", "-c", 'echo $$ > "$0" && exec "$@"', procs, *command], descriptors

    def _sandbox_pid(self) -> int:
        """The sandbox's first process (bubblewrap's ``--info-fd``), as this side numbers it."""
        assert self._info is not None
        text = b""
        while True:
            chunk = os.read(self._info, 4096)
            text += chunk
            try:
                return int(json.loads(text)["child-pid"])
            except ValueError:
                if not chunk:
                    raise ProgramFailed("crashed", "the sandbox did not say which process it is") from None

    @property
    def alive(self) -> bool:
        """The program's process is still there (started and not ended)."""
        return self._process is not None and self._process.poll() is None

    def setup(self, info: dict[str, Any]) -> None:
        self._ask({"setup": info}, self.limits.setup_s, "setup(info)")

    def step(self, obs: dict[str, Any]) -> Any:
        """What ``step(obs)`` returned, as the (id, command) pairs it sent, unchecked."""
        started = time.perf_counter()
        reply = self._ask({"step": obs}, self.limits.step_s, "step(obs)", on_cpu=self.steps_on_cpu)
        if "ok" not in reply:
            raise self._forged("step(obs): the program's process sent no commands")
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
        self._take_scratch()

    def _take_scratch(self) -> None:
        """The sandbox's scratch into the scratch folder, as plain files (what is left out is
        said at the end of the program's output), and the sandbox's last traces."""
        if self._scratch_fd is not None:
            try:
                taken = take_out(self._scratch_fd, self.scratch)
            finally:
                os.close(self._scratch_fd)
                self._scratch_fd = None
            if taken.left_out:
                with open(self.output, "a") as out:
                    out.write(
                        f"[lab] {taken.left_out} entries of the scratch left out: links, devices, "
                        f"pipes and sockets, and any file past the first {MAX_FILES}\n"
                    )
        if self._info is not None:
            os.close(self._info)
            self._info = None
        if self._cgroup is not None:
            CgroupPlace.remove(self._cgroup)
            self._cgroup = None

    def __enter__(self) -> ProgramProcess:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------ messages
    def _ask(
        self, request: dict[str, Any], budget_s: float, what: str, on_cpu: bool = False
    ) -> dict[str, Any]:
        assert self._socket is not None, "start() first"
        cpu_from = self._program_cpu_s() if on_cpu else None
        try:
            self._socket.sendall(json.dumps(request).encode() + b"\n")
        except OSError:
            raise self._ended(what) from None
        return self._reply(budget_s, what, cpu_from)

    def _reply(self, budget_s: float, what: str, cpu_from: float | None = None) -> dict[str, Any]:
        line = self._read_line(budget_s, what, cpu_from)
        try:
            reply = decode_reply(line, what)
        except ProgramFailed as failed:
            raise self._forged(str(failed)) from None
        if not isinstance(reply, dict):
            raise self._forged(f"{what}: the program's process sent something unreadable")
        if "error" in reply:
            text = str(reply["error"])
            last = text.strip().splitlines()[-1] if text.strip() else "an exception"
            raise ProgramFailed(kind_of(last), f"{what} raised {last}", text)
        if "malformed" in reply:
            raise ProgramFailed("malformed", f"{what}: {reply['malformed']}")
        return reply

    def _read_line(self, budget_s: float, what: str, cpu_from: float | None) -> bytes:
        """The next line the process sends, within ``budget_s`` of the wall, or, given the
        program's CPU time at the request (``cpu_from``), of its CPU time."""
        assert self._socket is not None
        asked = time.monotonic()
        deadline = asked + budget_s
        while True:
            end = self._buffer.find(b"\n", 0, MAX_REPLY_BYTES + 1)
            if end >= 0:
                line = bytes(self._buffer[:end])
                del self._buffer[: end + 1]
                return line
            if len(self._buffer) > MAX_REPLY_BYTES:
                self._kill()
                raise ProgramFailed("malformed", f"{what}: a reply longer than {MAX_REPLY_BYTES} bytes")
            left = deadline - time.monotonic()
            if left <= 0 and cpu_from is not None:
                left = self._cpu_left(budget_s, cpu_from, asked, what)
                deadline = time.monotonic() + left
            if left <= 0:
                self._kill()
                budget = _seconds(budget_s) + (" of CPU time" if cpu_from is not None else "")
                raise ProgramFailed("timeout", f"{what} took longer than its {budget}: stopped")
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

    def _cpu_left(self, budget_s: float, cpu_from: float, asked: float, what: str) -> float:
        """How much longer a step on a budget of CPU time may be waited for: the budget's
        unspent CPU time (at least a tick of the CPU clock), or nothing once it is spent;
        a step that has waited :data:`STEP_WAIT_FACTOR` budgets of wall is stopped."""
        waited = time.monotonic() - asked
        if waited >= STEP_WAIT_FACTOR * budget_s:
            used = self._program_cpu_s() - cpu_from
            self._kill()
            raise ProgramFailed(
                "timeout",
                f"{what} waited {_seconds(waited)} of wall time, using {_seconds(used)} "
                f"of its {_seconds(budget_s)} of CPU time: stopped",
            )
        unspent = budget_s - (self._program_cpu_s() - cpu_from)
        if unspent <= 0:
            return 0.0
        return min(max(unspent, 1.0 / CLOCK_TICKS), STEP_WAIT_FACTOR * budget_s - waited)

    def _program_cpu_s(self) -> float:
        """The program's process's CPU time, its threads' together [s]; 0 once it is gone (its
        socket then says how it ended)."""
        assert self._program_pid is not None, "start() first"
        try:
            with open(f"/proc/{self._program_pid}/stat", "rb") as stat:
                fields = stat.read().rsplit(b")", 1)[1].split()
        except OSError:
            return 0.0
        return (int(fields[11]) + int(fields[12])) / CLOCK_TICKS  # utime, stime

    # --------------------------------------------------------------- ends
    def _forged(self, message: str) -> ProgramFailed:
        """The ``malformed`` verdict on a line the lab's child never sends (the program wrote
        on the channel itself), its process killed now: it gets no grace to leave, which
        :meth:`close` would otherwise wait out while it sleeps or spins."""
        self._kill()
        return ProgramFailed("malformed", message)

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
        return exit_verdict(
            code,
            what,
            self.limits,
            sandboxed=self.machine.bwrap is not None,
            killed_by_us=self._killed_by_us,
            last_words=self._output_tail(),
        )

    def _output_tail(self, lines: int = 20) -> str:
        """The end of what the process printed (where it died before it could say why)."""
        try:
            with open(self.output, "rb") as out:
                out.seek(max(out.seek(0, os.SEEK_END) - 8192, 0))
                return "\n".join(out.read().decode(errors="replace").splitlines()[-lines:])
        except OSError:
            return ""


def _child_of(pid: int) -> int:
    """The one process ``pid`` started (the sandbox's first process starts the program's)."""
    with open(f"/proc/{pid}/task/{pid}/children") as children:
        return int(children.read().split()[0])


def _seconds(budget_s: float) -> str:
    return f"{budget_s * 1000:g} ms" if budget_s < 1 else f"{budget_s:g} s"
