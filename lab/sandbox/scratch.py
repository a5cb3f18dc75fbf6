"""The files a program left in its scratch, taken out of its sandbox as plain files.

The scratch is a tmpfs inside the sandbox; the lab holds a descriptor of its top folder
(opened through ``/proc/<pid>/root`` while the sandbox lives), which keeps the tmpfs
readable after the sandbox has gone. Every name is opened relative to its folder's
descriptor without following a link, so nothing the program made can point the lab
anywhere else: regular files are copied, with mode 0644 (0755 if the program made it
executable), and links, devices, pipes and sockets are left out, as is everything past
:data:`MAX_FILES`.
"""

from __future__ import annotations

import os
import shutil
import stat
from dataclasses import dataclass
from pathlib import Path

MAX_FILES = 1000
"""Files kept from one scratch; a program that leaves more has the rest left out."""
MAX_DEPTH = 16
"""Folders deeper than this are not walked."""
MAX_SEEN = 20 * MAX_FILES
"""Entries looked at, files and folders: past them the rest is not walked (and not counted)."""


@dataclass(frozen=True)
class Taken:
    files: int
    bytes: int
    left_out: int
    """Links, devices, pipes, sockets and files past :data:`MAX_FILES`."""


def open_scratch(pid: int, inside: Path) -> int:
    """A descriptor of the sandbox's scratch folder (``inside``, as the sandbox names it)."""
    return os.open(f"/proc/{pid}/root/{str(inside).lstrip('/')}", os.O_RDONLY | os.O_DIRECTORY | os.O_CLOEXEC)


def take_out(scratch_fd: int, destination: Path, max_files: int = MAX_FILES) -> Taken:
    """Copy the scratch's regular files into ``destination`` (a folder is made for a file it
    holds); what cannot be copied (a name too long here, a folder past :data:`MAX_DEPTH`) is
    left out like a link, and the walk stops after :data:`MAX_SEEN` entries."""
    files = size = left_out = seen = 0
    for folder, dirs, names, folder_fd in os.fwalk(".", dir_fd=scratch_fd, follow_symlinks=False):
        seen += len(dirs) + len(names)
        if folder.count("/") >= MAX_DEPTH:
            left_out += len(dirs)
            dirs.clear()
        dirs.sort()
        for name in sorted(names):
            copied = None if files >= max_files else _copy(name, folder_fd, destination / folder)
            if copied is None:
                left_out += 1
            else:
                files += 1
                size += copied
        if seen > MAX_SEEN:
            break
    return Taken(files, size, left_out)


def _copy(name: str, folder_fd: int, target: Path) -> int | None:
    """One file, if it is a regular one: its size; None if it was left out."""
    try:
        fd = os.open(name, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC, dir_fd=folder_fd)
    except OSError:
        return None  # a link (ELOOP), or gone
    with open(fd, "rb") as source:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            return None
        path = target / name
        try:
            target.mkdir(parents=True, exist_ok=True)
            with open(path, "wb") as out:
                shutil.copyfileobj(source, out)
            path.chmod(0o755 if mode & 0o111 else 0o644)
        except OSError:
            return None  # a name too long here, or no room
        return path.stat().st_size
