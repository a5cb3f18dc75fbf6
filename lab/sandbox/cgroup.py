"""cgroup v2 limits for a sandbox, where the machine delegates a cgroup to the lab: its
memory (the scratch's tmpfs counts), its CPU share and its number of processes and threads,
for the sandbox's processes together (rlimits are per process).

The lab's own cgroup is delegated when it is on a cgroup2 file system, the lab may write
it and the memory, cpu and pids controllers are offered to it (``cgroup.controllers``).
A cgroup with processes in it cannot hand controllers to children, so the lab first
moves itself into a leaf of its own (``lab``), as systemd asks of a service with
``Delegate=yes``; each sandbox then gets ``sandbox-<pid>-<n>`` beside it, removed when
the sandbox ends.
"""

from __future__ import annotations

import itertools
import os
from dataclasses import dataclass
from pathlib import Path

CONTROLLERS = ("memory", "cpu", "pids")
CPU_PERIOD_US = 100_000


@dataclass(frozen=True)
class CgroupLimits:
    memory_bytes: int
    cpus: float
    """CPU share [cores]: 1.0 is one core's time."""
    processes: int
    """Processes and threads together."""

    def files(self) -> dict[str, str]:
        """The cgroup's files and what goes in each."""
        return {
            "memory.max": str(self.memory_bytes),
            "memory.swap.max": "0",
            "cpu.max": f"{max(int(self.cpus * CPU_PERIOD_US), 1000)} {CPU_PERIOD_US}",
            "pids.max": str(self.processes),
        }


class CgroupPlace:
    """The folder the lab makes its sandboxes' cgroups in."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self._serial = itertools.count()

    def make(self, limits: CgroupLimits) -> Path:
        """A new cgroup with ``limits``; its ``cgroup.procs`` takes the sandbox's first process."""
        group = self.folder / f"sandbox-{os.getpid()}-{next(self._serial)}"
        group.mkdir()
        for name, value in limits.files().items():
            if name != "memory.swap.max" or (group / name).exists():  # (where swap is accounted)
                (group / name).write_text(value)
        return group

    @staticmethod
    def remove(group: Path) -> None:
        """The sandbox's cgroup, once its processes have gone (an rmdir; a cgroup has no files)."""
        try:
            group.rmdir()
        except OSError:
            pass  # a process still leaving: the kernel frees it with the last one


def delegated_cgroup(
    cgroup_file: Path = Path("/proc/self/cgroup"), mountinfo: Path = Path("/proc/self/mountinfo")
) -> tuple[CgroupPlace | None, str]:
    """The lab's cgroup, made ready for sandboxes beside it; or None and why not."""
    mount = _cgroup2_mount(mountinfo)
    if mount is None:
        return None, "no cgroup2 file system mounted"
    own = _own_cgroup(cgroup_file)
    if own is None:
        return None, "this process is in no cgroup2 group"
    folder = mount / own.lstrip("/")
    try:
        offered = (folder / "cgroup.controllers").read_text().split()
    except OSError as exc:
        return None, f"{folder} cannot be read: {exc.strerror}"
    lacking = [name for name in CONTROLLERS if name not in offered]
    if lacking:
        return None, f"{folder} is offered no {', '.join(lacking)} controller"
    if not os.access(folder / "cgroup.subtree_control", os.W_OK):
        return None, f"{folder} is not delegated to this user"
    try:
        leaf = folder / "lab"
        leaf.mkdir(exist_ok=True)
        (leaf / "cgroup.procs").write_text(str(os.getpid()))
        (folder / "cgroup.subtree_control").write_text(" ".join(f"+{name}" for name in CONTROLLERS))
    except OSError as exc:
        return None, f"{folder} cannot take children ({exc.strerror}: other processes share it?)"
    return CgroupPlace(folder), ""


def _cgroup2_mount(mountinfo: Path) -> Path | None:
    try:
        lines = mountinfo.read_text().splitlines()
    except OSError:
        return None
    for line in lines:
        fields = line.split()
        if "-" in fields and fields[fields.index("-") + 1] == "cgroup2":
            return Path(fields[4])
    return None


def _own_cgroup(cgroup_file: Path) -> str | None:
    try:
        lines = cgroup_file.read_text().splitlines()
    except OSError:
        return None
    for line in lines:
        if line.startswith("0::"):
            return line[3:]
    return None
