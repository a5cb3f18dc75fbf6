"""The system calls a program's process may make: an allowlist (seccomp, through
``pyseccomp``), everything else refused with EPERM (Python raises ``PermissionError``).

The list is what CPython, numpy, onnxruntime and the lab's child were seen to call
(``strace -f`` over the lab's example programs and its ONNX policy tests), less what no
program needs: no new process (``fork``, ``vfork``, a ``clone`` that is not a thread,
``execve``), no socket of its own (the lab's channel is inherited), no ``io_uring``,
``bpf``, ``perf_event_open``, keyrings, ``ptrace`` or ``process_vm_*``, no ``mknod``, no
namespaces or mounts, no change of user. A few are allowed on the process itself only:
a signal (``kill``, ``tgkill``) to its own pid, ``setpriority``, ``sched_setattr``,
``sched_setscheduler``, ``sched_setparam`` and ``prlimit64`` with pid 0; ``ioctl``
but ``TIOCSTI`` (typing into a terminal; bubblewrap's ``--new-session`` leaves it no
terminal to type into either).
"""

from __future__ import annotations

import errno
import os
from typing import Any

ALLOWED = (
    # memory
    "brk",
    "mmap",
    "munmap",
    "mprotect",
    "mremap",
    "madvise",
    "mincore",
    "mbind",
    "get_mempolicy",
    "set_mempolicy",
    "membarrier",
    "mlock",
    "munlock",
    # files (the mount namespace decides which; the scratch alone is writable)
    "read",
    "write",
    "readv",
    "writev",
    "pread64",
    "pwrite64",
    "preadv",
    "pwritev",
    "preadv2",
    "pwritev2",
    "open",
    "openat",
    "openat2",
    "creat",
    "close",
    "close_range",
    "lseek",
    "fstat",
    "stat",
    "lstat",
    "newfstatat",
    "statx",
    "statfs",
    "fstatfs",
    "access",
    "faccessat",
    "faccessat2",
    "readlink",
    "readlinkat",
    "getdents64",
    "getcwd",
    "chdir",
    "fchdir",
    "mkdir",
    "mkdirat",
    "rmdir",
    "unlink",
    "unlinkat",
    "rename",
    "renameat",
    "renameat2",
    "link",
    "linkat",
    "symlink",
    "symlinkat",
    "chmod",
    "fchmod",
    "fchmodat",
    "fchmodat2",
    "utimensat",
    "truncate",
    "ftruncate",
    "fsync",
    "fdatasync",
    "fallocate",
    "fadvise64",
    "flock",
    "fcntl",
    "dup",
    "dup2",
    "dup3",
    "pipe",
    "pipe2",
    "copy_file_range",
    "sendfile",
    "umask",
    "getxattr",
    "lgetxattr",
    "fgetxattr",
    "listxattr",
    "flistxattr",
    # waiting and time
    "poll",
    "ppoll",
    "select",
    "pselect6",
    "epoll_create",
    "epoll_create1",
    "epoll_ctl",
    "epoll_wait",
    "epoll_pwait",
    "epoll_pwait2",
    "eventfd",
    "eventfd2",
    "futex",
    "futex_waitv",
    "nanosleep",
    "clock_nanosleep",
    "clock_gettime",
    "clock_getres",
    "gettimeofday",
    "time",
    "getitimer",
    "setitimer",
    "alarm",
    "sched_yield",
    "restart_syscall",
    # the lab's channel (a socket it inherited)
    "recvfrom",
    "recvmsg",
    "sendto",
    "sendmsg",
    "shutdown",
    "getsockopt",
    "setsockopt",
    "getsockname",
    "getpeername",
    # signals to itself
    "rt_sigaction",
    "rt_sigprocmask",
    "rt_sigreturn",
    "rt_sigsuspend",
    "rt_sigpending",
    "rt_sigtimedwait",
    "sigaltstack",
    "pause",
    # threads and what a process asks of itself
    "set_robust_list",
    "get_robust_list",
    "set_tid_address",
    "rseq",
    "arch_prctl",
    "prctl",
    "exit",
    "exit_group",
    "wait4",
    "waitid",
    "getpid",
    "gettid",
    "getppid",
    "getpgrp",
    "getpgid",
    "getsid",
    "getuid",
    "geteuid",
    "getgid",
    "getegid",
    "getgroups",
    "getresuid",
    "getresgid",
    "uname",
    "sysinfo",
    "getrusage",
    "times",
    "getrlimit",
    "getcpu",
    "getrandom",
    "getpriority",
    "sched_getaffinity",
    "sched_setaffinity",
    "sched_getparam",
    "sched_getscheduler",
    "sched_getattr",
    "sched_get_priority_max",
    "sched_get_priority_min",
    "ioprio_get",
    "capget",
    "seccomp",
)
"""Allowed with any arguments."""

OWN_PROCESS_ONLY = ("setpriority", "sched_setattr", "sched_setscheduler", "sched_setparam", "prlimit64")
"""Allowed with pid (or ``who``) 0: the calling process itself."""

_CLONE_THREAD = 0x00010000
_TIOCSTI = 0x5412


def restrict_calls() -> bool:
    """From now on, this process and its threads make only the calls above. False where
    seccomp or its library is missing (nothing restricted)."""
    try:
        import pyseccomp as seccomp
    except (ImportError, OSError):
        return False
    allow = seccomp.ALLOW
    rules = seccomp.SyscallFilter(defaction=seccomp.ERRNO(errno.EPERM))
    for name in ALLOWED:
        _add(rules, allow, name)
    for name in OWN_PROCESS_ONLY:
        which_pid = 1 if name == "setpriority" else 0  # setpriority(which, who, prio)
        _add(rules, allow, name, seccomp.Arg(which_pid, seccomp.EQ, 0))
    me = os.getpid()
    _add(rules, allow, "kill", seccomp.Arg(0, seccomp.EQ, me))
    _add(rules, allow, "tgkill", seccomp.Arg(0, seccomp.EQ, me))
    _add(rules, allow, "ioctl", seccomp.Arg(1, seccomp.NE, _TIOCSTI))
    _add(rules, allow, "clone", seccomp.Arg(0, seccomp.MASKED_EQ, _CLONE_THREAD, _CLONE_THREAD))
    # clone3's flags are in memory seccomp cannot read: "no such call" makes the C library
    # start its threads with clone, whose flags it can
    rules.add_rule(seccomp.ERRNO(errno.ENOSYS), "clone3")
    rules.load()
    return True


def _add(rules: Any, action: Any, name: str, *args: Any) -> None:
    try:
        rules.add_rule(action, name, *args)
    except (RuntimeError, OSError, ValueError):
        pass  # a call this architecture does not have (open, stat and fork on arm64)
