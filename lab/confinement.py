"""What a lab program's process does to itself before it imports the program, and never
undoes: it becomes an unprivileged user (where the sandbox started it as root), takes its
resource limits, shuts itself in with Landlock and makes only the system calls of
:mod:`lab.sandbox.syscalls`. Around it, the sandbox (:mod:`lab.sandbox`) has already
taken away the host's files, processes and network.

- **Resources** (``setrlimit``): address space (a program that exhausts memory gets a
  ``MemoryError`` in its own process), CPU seconds (``SIGXCPU`` ends it), the largest
  file it may write (its output goes to a file: a flood ends it with ``SIGXFSZ``), its
  processes and threads (in the sandbox: its user is its own there), no core files.
- **Files** (Landlock): it may read the Python it runs on, the system's libraries and the
  program's own folder, and write only its scratch; no TCP.
- **Calls** (seccomp): the allowlist of :mod:`lab.sandbox.syscalls`.

Where the kernel lacks Landlock or seccomp, :func:`confine` says which parts it could not
apply, and the lab reports them with the verdict.
"""

from __future__ import annotations

import ctypes
import os
import resource
from dataclasses import dataclass
from pathlib import Path

from lab.sandbox.landlock import readable_roots, restrict_files
from lab.sandbox.syscalls import restrict_calls


@dataclass(frozen=True)
class Limits:
    """A program's resources, the lab's for every program: a job cannot raise its own (the
    operator of ``arena lab check`` may set the step's, ``--step-budget``); the program reads
    them in ``setup(info)``."""

    memory_bytes: int = 2 << 30
    """Address space (numpy alone maps a few hundred MiB) [bytes]."""
    cpu_s: int = 600
    """CPU time over the whole job [s]."""
    output_bytes: int = 8 << 20
    """The largest file it may write, its printed output included [bytes]."""
    open_files: int = 256
    processes: int = 64
    """Processes and threads together (a program may start threads, not processes)."""
    scratch_bytes: int = 64 << 20
    """The scratch folder's room, its files together (a tmpfs in the sandbox) [bytes]."""
    cpus: float = 1.0
    """Its share of the machine's CPU time, where a cgroup holds it [cores]."""
    setup_s: float = 20.0
    """Wall time for starting, importing the program and ``setup(info)`` [s]."""
    step_s: float = 0.1
    """Time for one ``step(obs)`` [s]: an endless loop is stopped after it. The wall's time
    where robots wait for the answer (a table, a twin paced to the wall); the program's own
    CPU time on a twin ticking as fast as it can (a check), where nothing waits but the run
    itself, so that a busy machine does not fail a program for the machine's load."""


_PR_SET_NO_NEW_PRIVS = 38


def set_limits(limits: Limits, *, processes: bool) -> None:
    """The resource limits, soft and hard alike (a program cannot raise them again); CPU's
    hard limit a second past the soft one, so ``SIGXCPU`` comes first and says why. The
    processes' limit counts every process of the user: only in the sandbox is that the
    program's alone (``processes``)."""
    resource.setrlimit(resource.RLIMIT_AS, (limits.memory_bytes, limits.memory_bytes))
    resource.setrlimit(resource.RLIMIT_CPU, (limits.cpu_s, limits.cpu_s + 1))
    resource.setrlimit(resource.RLIMIT_FSIZE, (limits.output_bytes, limits.output_bytes))
    resource.setrlimit(resource.RLIMIT_NOFILE, (limits.open_files, limits.open_files))
    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
    if processes:
        resource.setrlimit(resource.RLIMIT_NPROC, (limits.processes, limits.processes))


def become(uid: int) -> None:
    """From root to ``uid`` (and its group, no other groups): its capabilities go with it."""
    os.setgroups([])
    os.setresgid(uid, uid, uid)
    os.setresuid(uid, uid, uid)


def no_new_privileges() -> None:
    if ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_NO_NEW_PRIVS, 1, 0, 0, 0) != 0:
        raise OSError(ctypes.get_errno(), "prctl(PR_SET_NO_NEW_PRIVS)")


def confine(
    limits: Limits, program_dir: Path, scratch: Path, *, sandboxed: bool, uid: int | None
) -> list[str]:
    """Everything above, to this process (``uid``: the user to become, if it is root);
    returns what could not be applied (empty: all)."""
    missing = []
    if uid is not None and os.getuid() == 0:
        become(uid)
    no_new_privileges()
    set_limits(limits, processes=sandboxed)
    if restrict_files(readable_roots(program_dir), [scratch]) == 0 and not sandboxed:
        missing.append("files and network (this kernel has no Landlock)")
    if not restrict_calls():
        missing.append("system calls (no seccomp here)")
    return missing
