"""What this machine gives the lab's sandbox: bubblewrap, user namespaces, a delegated
cgroup v2. Looked at once per process (:func:`probe`); what is missing is said once, in
the words the verdict carries (:attr:`Machine.missing`)."""

from __future__ import annotations

import functools
import logging
import os
import re
import shutil
import subprocess
from dataclasses import dataclass, field

from lab.sandbox.cgroup import CgroupPlace, delegated_cgroup

log = logging.getLogger(__name__)

BWRAP_AT_LEAST = (0, 8, 0)
"""The first bubblewrap with ``--size`` for a tmpfs (the scratch's room); Debian 12 has 0.8.0."""


@dataclass(frozen=True)
class Machine:
    """The parts of the sandbox this machine has."""

    bwrap: str | None
    """bubblewrap's path; None where it is not installed, too old or cannot make its
    namespaces here (``missing`` says which)."""
    as_root: bool
    """The lab runs as root: bubblewrap runs privileged and the program's process becomes
    ``nobody``; otherwise bubblewrap makes a user namespace and the process is the lab's
    user there, with no capabilities."""
    cgroup: CgroupPlace | None
    """Where each sandbox gets a cgroup of its own; None: rlimits alone."""
    missing: tuple[str, ...] = field(default=())
    """What this machine lacks, each a sentence (empty: everything)."""

    @property
    def sandboxed(self) -> bool:
        return self.bwrap is not None


@functools.cache
def probe() -> Machine:
    """This machine, once per process; what is missing is logged once."""
    machine = look()
    for part in machine.missing:
        log.warning("lab sandbox: %s", part)
    return machine


def look() -> Machine:
    missing = []
    as_root = os.geteuid() == 0
    bwrap = shutil.which("bwrap")
    if bwrap is None:
        missing.append(
            "no bubblewrap (bwrap) here: the program sees the machine's files, processes and network "
            "through its own process's limits alone (apt-get install bubblewrap)"
        )
    else:
        why = _bwrap_unusable(bwrap, as_root)
        if why:
            missing.append(why)
            bwrap = None
    if bwrap is None and as_root:
        missing.append("the program's process stays root (only bubblewrap starts it as nobody)")
    cgroup, why_not = delegated_cgroup()
    if cgroup is None:
        missing.append(f"no cgroup v2 limits ({why_not}): memory, CPU and processes limited by rlimits")
    return Machine(bwrap=bwrap, as_root=as_root, cgroup=cgroup, missing=tuple(missing))


def _bwrap_unusable(bwrap: str, as_root: bool) -> str:
    """Why bubblewrap cannot sandbox here ("" if it can): too old, or no user namespace
    for one who is not root."""
    try:
        done = subprocess.run([bwrap, "--version"], capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.TimeoutExpired) as exc:
        return f"bubblewrap ({bwrap}) does not start: {exc}"
    found = re.search(r"(\d+)\.(\d+)\.(\d+)", done.stdout)
    version = tuple(int(part) for part in found.groups()) if found else (0, 0, 0)
    if version < BWRAP_AT_LEAST:
        wanted = ".".join(map(str, BWRAP_AT_LEAST))
        return f"bubblewrap {done.stdout.strip() or '?'} is older than {wanted} (no --size for the scratch)"
    user = [] if as_root else ["--unshare-user"]
    trial = [bwrap, *user, "--unshare-pid", "--unshare-net", "--ro-bind", "/", "/", "--proc", "/proc", "true"]
    try:
        done = subprocess.run(trial, capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.TimeoutExpired) as exc:
        return f"bubblewrap cannot make a sandbox here: {exc}"
    if done.returncode != 0:
        said = done.stderr.strip().splitlines()[-1] if done.stderr.strip() else f"exit code {done.returncode}"
        what = "namespaces" if as_root else "user namespaces (kernel.unprivileged_userns_clone?)"
        return f"bubblewrap cannot make {what} here: {said}"
    return ""
