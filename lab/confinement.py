"""What a lab program's process may do: resource limits, the files it may reach, the calls
it may make. Applied by the program's own process (:mod:`lab.child`) to itself, before it
imports the program, and never lifted.

- **Resources** (``setrlimit``): address space (a program that exhausts memory gets a
  ``MemoryError`` in its own process), CPU seconds (``SIGXCPU`` ends it), the largest
  file it may write (its output goes to a file: a flood ends it with ``SIGXFSZ``), and
  no core files.
- **Files** (Landlock, unprivileged, Linux 5.13 and later): it may read the Python it
  runs on, the system's libraries and the program's own folder, and read and write only
  its scratch folder; every other path (the serial port, the camera, other jobs' folders)
  is refused, and so is TCP. Landlock has no maintained Python binding, so its three
  calls are made here through ``ctypes``.
- **Calls** (seccomp, through ``pyseccomp``): no new processes (fork, vfork, a clone
  that is not a thread, exec), no sockets, no signals to other processes, no tracing.

Where the kernel lacks Landlock or seccomp, :func:`confine` says which parts it could not
apply, and the lab reports them with the verdict.
"""

from __future__ import annotations

import ctypes
import errno
import os
import resource
import sys
from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class Limits:
    """A program's resources: the lab's defaults, each overridable per job."""

    memory_bytes: int = 2 << 30
    """Address space (numpy alone maps a few hundred MiB) [bytes]."""
    cpu_s: int = 600
    """CPU time over the whole job [s]."""
    output_bytes: int = 8 << 20
    """The largest file it may write, its printed output included [bytes]."""
    open_files: int = 256
    setup_s: float = 20.0
    """Wall time for starting, importing the program and ``setup(info)`` [s]."""
    step_s: float = 0.1
    """Wall time for one ``step(obs)`` [s]: an endless loop is stopped after it."""


# Landlock (include/uapi/linux/landlock.h)
_CREATE_RULESET, _ADD_RULE, _RESTRICT_SELF = 444, 445, 446  # the same on every architecture
_VERSION = 1 << 0
_RULE_PATH_BENEATH = 1
_FS_EXECUTE, _FS_WRITE_FILE, _FS_READ_FILE, _FS_READ_DIR = 1 << 0, 1 << 1, 1 << 2, 1 << 3
_FS_CHANGES = sum(1 << bit for bit in range(4, 13))  # remove dir/file, make char/dir/reg/sock/fifo/block/sym
_FS_REFER, _FS_TRUNCATE, _FS_IOCTL_DEV = 1 << 13, 1 << 14, 1 << 15
_NET_BIND_TCP, _NET_CONNECT_TCP = 1 << 0, 1 << 1
_SCOPE_ABSTRACT_UNIX_SOCKET, _SCOPE_SIGNAL = 1 << 0, 1 << 1
_PR_SET_NO_NEW_PRIVS = 38

_READ = _FS_EXECUTE | _FS_READ_FILE | _FS_READ_DIR
_FILE_RIGHTS = _FS_EXECUTE | _FS_WRITE_FILE | _FS_READ_FILE | _FS_TRUNCATE | _FS_IOCTL_DEV


class _RulesetAttr(ctypes.Structure):
    _fields_ = [("fs", ctypes.c_uint64), ("net", ctypes.c_uint64), ("scoped", ctypes.c_uint64)]


class _PathBeneath(ctypes.Structure):
    _pack_ = 1
    _fields_ = [("allowed", ctypes.c_uint64), ("parent_fd", ctypes.c_int32)]


def set_limits(limits: Limits) -> None:
    """The resource limits, soft and hard alike (a program cannot raise them again); CPU's
    hard limit a second past the soft one, so ``SIGXCPU`` comes first and says why."""
    resource.setrlimit(resource.RLIMIT_AS, (limits.memory_bytes, limits.memory_bytes))
    resource.setrlimit(resource.RLIMIT_CPU, (limits.cpu_s, limits.cpu_s + 1))
    resource.setrlimit(resource.RLIMIT_FSIZE, (limits.output_bytes, limits.output_bytes))
    resource.setrlimit(resource.RLIMIT_NOFILE, (limits.open_files, limits.open_files))
    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))


def readable_roots(program_dir: Path) -> list[Path]:
    """What a program may read: this Python and its packages, the system's libraries and
    settings, /proc and /sys (numpy's threads read the CPU count), and its own folder."""
    roots = {Path(p) for p in (sys.prefix, sys.base_prefix, sys.exec_prefix)}
    roots |= {Path(p) for p in sys.path if p and Path(p).is_dir()}
    roots |= {Path(p) for p in ("/usr", "/lib", "/lib64", "/etc", "/proc", "/sys", "/opt")}
    roots.add(program_dir)
    return sorted(p for p in roots if p.exists())


def _libc() -> ctypes.CDLL:
    libc = ctypes.CDLL(None, use_errno=True)
    libc.syscall.restype = ctypes.c_long
    return libc


def landlock_abi() -> int:
    """The kernel's Landlock ABI version; 0 where it has none (or it is turned off)."""
    result = _libc().syscall(_CREATE_RULESET, None, ctypes.c_size_t(0), ctypes.c_uint32(_VERSION))
    return max(int(result), 0)


def restrict_files(read: list[Path], write: list[Path]) -> int:
    """Landlock: from now on this process (and any it starts) reads only beneath ``read``,
    reads and writes only beneath ``write`` (and /dev/null), and makes no TCP connection;
    from ABI 6 on it may signal no process outside itself. Returns the ABI used, 0 if
    the kernel has none (nothing restricted)."""
    abi = landlock_abi()
    if abi == 0:
        return 0
    libc = _libc()
    handled = _READ | _FS_WRITE_FILE | _FS_CHANGES
    handled |= (_FS_REFER if abi >= 2 else 0) | (_FS_TRUNCATE if abi >= 3 else 0)
    handled |= _FS_IOCTL_DEV if abi >= 5 else 0
    attr = _RulesetAttr(handled, 0, 0)
    size = 8
    if abi >= 4:
        attr.net, size = _NET_BIND_TCP | _NET_CONNECT_TCP, 16
    if abi >= 6:
        attr.scoped, size = _SCOPE_ABSTRACT_UNIX_SOCKET | _SCOPE_SIGNAL, 24
    ruleset = libc.syscall(_CREATE_RULESET, ctypes.byref(attr), ctypes.c_size_t(size), ctypes.c_uint32(0))
    if ruleset < 0:
        raise OSError(ctypes.get_errno(), f"landlock_create_ruleset: {os.strerror(ctypes.get_errno())}")
    try:
        everything = handled & ~(_FS_IOCTL_DEV if abi >= 5 else 0)
        for path, rights in [(p, _READ) for p in read] + [(p, everything) for p in write]:
            _allow(libc, ruleset, path, rights & handled)
        _allow(libc, ruleset, Path("/dev/null"), (_FS_READ_FILE | _FS_WRITE_FILE) & handled)
        if libc.prctl(_PR_SET_NO_NEW_PRIVS, 1, 0, 0, 0) != 0:
            raise OSError(ctypes.get_errno(), "prctl(PR_SET_NO_NEW_PRIVS)")
        if libc.syscall(_RESTRICT_SELF, ruleset, ctypes.c_uint32(0)) != 0:
            raise OSError(ctypes.get_errno(), f"landlock_restrict_self: {os.strerror(ctypes.get_errno())}")
    finally:
        os.close(ruleset)
    return abi


def _allow(libc: ctypes.CDLL, ruleset: int, path: Path, rights: int) -> None:
    try:
        fd = os.open(path, os.O_PATH | os.O_CLOEXEC)
    except OSError:
        return  # gone, or not ours to see: nothing to allow
    try:
        if not path.is_dir():
            rights &= _FILE_RIGHTS
        rule = _PathBeneath(rights, fd)
        if libc.syscall(_ADD_RULE, ruleset, _RULE_PATH_BENEATH, ctypes.byref(rule), ctypes.c_uint32(0)) != 0:
            raise OSError(ctypes.get_errno(), f"landlock_add_rule {path}: {os.strerror(ctypes.get_errno())}")
    finally:
        os.close(fd)


_CLONE_THREAD = 0x00010000
_NO_CALLS = (
    "fork",
    "vfork",
    "execve",
    "execveat",
    "socket",
    "socketpair",
    "kill",
    "tkill",
    "ptrace",
    "process_vm_readv",
    "process_vm_writev",
    "unshare",
    "setns",
    "mount",
    "bpf",
)


def restrict_calls() -> bool:
    """Seccomp: the calls of :data:`_NO_CALLS` and a clone that is not a thread fail with
    EPERM (Python raises ``PermissionError``); ``clone3`` says it does not exist, so the C
    library starts threads with ``clone``, which is let through. False where seccomp or
    its library is missing."""
    try:
        import pyseccomp as seccomp
    except (ImportError, OSError):
        return False
    refuse = seccomp.ERRNO(errno.EPERM)
    rules = seccomp.SyscallFilter(defaction=seccomp.ALLOW)
    for name in _NO_CALLS:
        try:
            rules.add_rule(refuse, name)
        except (RuntimeError, OSError, ValueError):
            continue  # a call this architecture does not have (fork on arm64)
    rules.add_rule(refuse, "clone", seccomp.Arg(0, seccomp.MASKED_EQ, _CLONE_THREAD, 0))
    rules.add_rule(seccomp.ERRNO(errno.ENOSYS), "clone3")
    rules.load()
    return True


def confine(limits: Limits, program_dir: Path, scratch: Path) -> list[str]:
    """Everything above, to this process; returns what could not be applied (empty: all)."""
    missing = []
    set_limits(limits)
    if restrict_files(readable_roots(program_dir), [scratch]) == 0:
        missing.append("files and network (this kernel has no Landlock)")
    if not restrict_calls():
        missing.append("system calls (no seccomp here)")
    return missing
