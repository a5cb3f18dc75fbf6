"""The bubblewrap command a program's process starts under: its own pid, ipc, network
(loopback alone), uts and mount namespaces (and user namespace, where the lab is not root),
no capabilities, a fresh ``/proc`` with its own processes only, a minimal ``/dev``, and a
read-only view of what Python needs and nothing else of the host: this interpreter's
prefixes and packages, the lab's own packages, the system's libraries, a few files of
``/etc`` (not ``/etc/shadow``, not ``/etc/passwd``), the program's own file(s), copied
to ``/program``. Its scratch is a tmpfs of a fixed size at ``/scratch``, the one place it
may write; every bubblewrap mount is ``nosuid,nodev``.
"""

from __future__ import annotations

import importlib.util
import os
import site
import sys
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from stack import compiled, kernel_build

SANDBOX_UID = 65534
"""The program's user inside (``nobody``); as root, the process really becomes it."""
PROGRAM_DIR = Path("/program")
SCRATCH = Path("/scratch")
ETC_FILES = ("ld.so.cache", "ld.so.conf", "localtime", "nsswitch.conf", "host.conf")
"""What the dynamic loader and the C library read; nothing with a secret or a user's name."""
CHILD_PACKAGES = ("lab", "stack", "envs", "twin")
"""The packages a program's process imports: the lab's child, and what a policy's
observation is built with (with the sources its compiled kernels are checked against)."""
SYSTEM = (Path("/usr"), Path("/lib"), Path("/lib64"), Path("/lib32"), Path("/bin"), Path("/sbin"))


@dataclass(frozen=True)
class SandboxSpec:
    """One sandbox's settings."""

    program_files: tuple[tuple[str, int], ...]
    """The program, and a policy's manifest beside it, as (name, open descriptor): copied
    into ``/program``, read-only and readable whatever their modes on the host."""
    scratch_bytes: int
    info_fd: int
    """Where bubblewrap writes its JSON about the sandbox (its first process's pid)."""
    as_root: bool


def python_roots() -> list[Path]:
    """This Python, its packages, and the lab's packages a program's process imports (the
    rest of a checkout, a server's state folder among it, stays out of sight)."""
    named = {Path(p) for p in (sys.prefix, sys.base_prefix, sys.exec_prefix)}
    named.add(Path(sys.executable).parent)
    named |= {Path(p) for p in site.getsitepackages()}
    named |= {Path(p) for p in sys.path if Path(p).name in ("site-packages", "dist-packages")}
    for package in CHILD_PACKAGES:
        spec = importlib.util.find_spec(package)
        if spec is not None and spec.submodule_search_locations:
            named |= {Path(p) for p in spec.submodule_search_locations}
    roots = named | {p.resolve() for p in named}  # where a link points, and the link's own path
    return _outermost(p for p in roots if p.is_dir() and not _under_system(p))


def bwrap_command(bwrap: str, spec: SandboxSpec, inner: list[str]) -> list[str]:
    """The command: bubblewrap and its view of the machine, then ``inner``."""
    command = [
        bwrap,
        "--unshare-pid",
        "--unshare-ipc",
        "--unshare-net",
        "--unshare-uts",
        "--unshare-cgroup-try",
        "--hostname",
        "lab",
        "--die-with-parent",
        "--new-session",
        "--cap-drop",
        "ALL",
    ]
    if spec.as_root:
        # bubblewrap runs privileged: the process keeps only what it needs to become nobody
        command += ["--cap-add", "CAP_SETUID", "--cap-add", "CAP_SETGID"]
    else:
        command += [
            "--unshare-user",
            "--uid",
            str(SANDBOX_UID),
            "--gid",
            str(SANDBOX_UID),
            "--disable-userns",
        ]
    command += ["--proc", "/proc", "--dev", "/dev"]
    for path in SYSTEM:
        if path.is_symlink():
            command += ["--symlink", os.readlink(path), str(path)]
        elif path.is_dir():
            command += ["--ro-bind", str(path), str(path)]
    binds = [(path, path) for path in python_roots()]
    binds += [(path, path) for path in _kernels()]
    binds += [(path, path) for path in (Path("/etc") / name for name in ETC_FILES) if path.exists()]
    for folder in _ancestors([PROGRAM_DIR / "x", *(inside for _, inside in binds)]):
        command += ["--perms", "0755", "--dir", str(folder)]  # (bubblewrap would make them 0700)
    for outside, inside in binds:
        command += ["--ro-bind", str(outside), str(inside)]
    for name, fd in spec.program_files:
        command += ["--perms", "0444", "--ro-bind-data", str(fd), str(PROGRAM_DIR / name)]
    if not kernel_build.in_checkout():
        command += ["--setenv", kernel_build.CACHE_ENV, str(kernel_build.cache_root())]
    if not _kernels_built():  # a build would need a process of its own: the JIT serves
        command += ["--setenv", compiled.JIT_ONLY, "1"]
    command += ["--perms", "0777", "--size", str(spec.scratch_bytes), "--tmpfs", str(SCRATCH)]
    # bubblewrap's own tmpfs (the root, /dev) are the sandbox user's in a user namespace, and
    # of no fixed size: read-only, they leave the scratch the one place it writes
    command += ["--remount-ro", "/dev", "--remount-ro", "/"]
    command += ["--chdir", str(SCRATCH), "--info-fd", str(spec.info_fd), "--", *inner]
    return command


def through_fd(command: list[str], fd: int) -> tuple[list[str], bytes]:
    """The command with bubblewrap's options read from ``fd`` (``--args``, NUL-separated),
    and what to write there: so given, no host path shows in the sandbox's
    ``/proc/1/cmdline``."""
    end = command.index("--")
    options = b"".join(option.encode() + b"\0" for option in command[1:end])
    return [command[0], "--args", str(fd), *command[end:]], options


def _kernels() -> list[Path]:
    """What a policy's compiled kernels need, read-only: a checkout's project file (which says
    it is one: the build is beside the source), or an installed package's cache of builds."""
    if kernel_build.in_checkout():
        return [kernel_build.package_folder().parent / "pyproject.toml"]
    cache = kernel_build.cache_root() / "kernels"
    return [cache] if cache.is_dir() else []


def _kernels_built() -> bool:
    return compiled.find_build(compiled.source_digest()) is not None


def _ancestors(paths: list[Path]) -> list[Path]:
    """The folders above ``paths`` (not the root), outermost first."""
    return sorted({parent for path in paths for parent in path.parents if parent != Path("/")})


def _under_system(path: Path) -> bool:
    return any(path == root or root in path.parents for root in SYSTEM if not root.is_symlink())


def _outermost(paths: Iterable[Path]) -> list[Path]:
    """The paths, less any inside another of them."""
    ordered = sorted(set(paths))
    kept: list[Path] = []
    for path in ordered:
        if not any(path == k or k in path.parents for k in kept):
            kept.append(path)
    return kept
