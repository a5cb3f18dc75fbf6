"""A job's results as the lab hands them out: a ``.tar.gz`` of its folder with regular
files only (links, devices, pipes and sockets left out), every mode 0644 or 0755 (no
setuid, setgid or sticky bit, nothing writable by others) and no owner; built once per
job, in a process of its own (a thread of the server's would hold its interpreter's lock
for much of the walk and the headers, and its answers would wait), and kept beside the
queue for every later request.

The server's state folder holds other users' programs and tokens' owners: it is made
0700 and the queue's database 0600 (:func:`keep_private`).
"""

from __future__ import annotations

import asyncio
import os
import stat
import subprocess
import sys
import tarfile
from pathlib import Path

ARCHIVES = "archives"
"""The state folder's folder of built archives, one ``<job id>.tar.gz`` each."""


def pack(folder: Path, archive: Path) -> None:
    """``folder`` into ``archive``, paths relative to it; written whole or not at all. The
    fastest level: the video, the recording and the plots are compressed already."""
    partial = archive.with_name(archive.name + ".partial")
    with tarfile.open(partial, mode="w:gz", compresslevel=1) as tar:
        for path in _walk(folder):
            info = path.lstat()
            if not stat.S_ISREG(info.st_mode):
                continue  # a link, a device, a pipe, a socket (a folder comes with its files)
            member = tar.gettarinfo(path, arcname=str(path.relative_to(folder)))
            member.mode = 0o755 if info.st_mode & 0o111 else 0o644
            member.uid = member.gid = 0
            member.uname = member.gname = ""
            with open(path, "rb") as content:
                tar.addfile(member, content)
    os.replace(partial, archive)


def _walk(folder: Path) -> list[Path]:
    """Every path beneath ``folder``, sorted; links to folders are not followed."""
    found = []
    for parent, dirs, names in os.walk(folder):
        found += [Path(parent) / name for name in [*dirs, *names]]
    return sorted(found)


def pack_apart(folder: Path, archive: Path) -> None:
    """:func:`pack` in a process of its own (``python -m lab.results FOLDER ARCHIVE``)."""
    done = subprocess.run(
        [sys.executable, "-m", "lab.results", str(folder), str(archive)],
        stdin=subprocess.DEVNULL,
        capture_output=True,
        text=True,
    )
    if done.returncode != 0:
        raise OSError(f"packing {folder} failed: {done.stderr.strip()[-500:]}")


class ResultsArchives:
    """Each ended job's archive, built on its first request in a process of its own, which
    a thread waits for (requests that come while it is built wait for that one build), and
    served from disk after."""

    def __init__(self, state: Path) -> None:
        self.folder = state / ARCHIVES
        self._building: dict[str, asyncio.Future[Path]] = {}

    async def archive(self, job_id: str, job_folder: Path) -> Path:
        path = self.folder / f"{job_id}.tar.gz"
        if path.is_file():
            return path
        building = self._building.get(job_id)
        if building is None:
            building = asyncio.ensure_future(self._build(job_folder, path))
            self._building[job_id] = building
            building.add_done_callback(lambda _: self._building.pop(job_id, None))
        return await asyncio.shield(building)

    async def _build(self, job_folder: Path, path: Path) -> Path:
        self.folder.mkdir(mode=0o700, exist_ok=True)
        await asyncio.to_thread(pack_apart, job_folder, path)
        return path


def keep_private(database: Path) -> None:
    """The state folder (made if need be) 0700, and its database, made here if new, 0600
    (SQLite gives its journal files the database's mode)."""
    state = database.parent
    state.mkdir(parents=True, exist_ok=True)
    state.chmod(0o700)
    os.close(os.open(database, os.O_CREAT | os.O_WRONLY, 0o600))
    database.chmod(0o600)


if __name__ == "__main__":
    pack(Path(sys.argv[1]), Path(sys.argv[2]))
