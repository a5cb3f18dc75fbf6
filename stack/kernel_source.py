"""Which modules hold compiled kernels, found in the source, and the digest of their source.

A module declares its kernels by using the decorators of :mod:`stack.compiled`
(a line ``@entry(...)`` or ``@inner``): nothing lists it. The build compiles
every entry of the modules found so, and a process takes a build only where
it was made from the same source (:func:`source_digest`). The modules are
found by reading the project's packages as files, with no import: a package's
import can be heavy (``envs`` imports gymnasium), and this runs in every
process that loads a kernel (about 290 files in a checkout: 70 ms in an installed package
read so, on a loaded machine, hence the wheels' list below).

The project's packages are those the packaging names: in a checkout, the
``include`` patterns of ``[tool.setuptools.packages.find]`` in its
``pyproject.toml``; in an installed package, its distribution's
``top_level.txt``. A wheel's files never change once installed, so a wheel
carries the list its build found (:data:`MANIFEST`, written by the build
backend) and an installed package reads that list and the kernel modules
alone, not every file of its packages.
"""

from __future__ import annotations

import functools
import hashlib
import os
import re
import tomllib
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

MARKER = re.compile(rb"^@(?:entry|inner)\b", re.MULTILINE)
"""A line of a kernel module: a kernel marked for :mod:`stack.compiled`."""
DISTRIBUTION = "microbot_arena"
"""The distribution's name as its ``.dist-info`` folder spells it."""
MANIFEST = "kernel_modules.txt"
"""In an installed package's ``stack`` folder: the kernel modules its wheel's build found, one
dotted name a line."""


class KernelSourceError(RuntimeError):
    """The project's packages cannot be told (no project file, no distribution's metadata)."""


@dataclass(frozen=True)
class KernelSource:
    """The kernel modules of the packages under ``root`` and the digest of their source."""

    root: Path
    modules: tuple[str, ...]
    """Dotted names, sorted."""
    digest: int
    """A digest of the modules' names and source, as a positive int64 (the compiled module
    carries the one it was built from)."""


def package_folder() -> Path:
    """The folder of the ``stack`` package (where a checkout keeps its build)."""
    return Path(__file__).resolve().parent


def in_checkout() -> bool:
    """Whether the package runs from a checkout (its project file beside it), not an install."""
    return (package_folder().parent / "pyproject.toml").is_file()


def project_packages(root: Path) -> tuple[str, ...]:
    """The top-level packages of the project under ``root``: from ``root/pyproject.toml``
    where there is one (a checkout), else from the distribution's ``top_level.txt`` there."""
    project = root / "pyproject.toml"
    if project.is_file():
        settings = tomllib.loads(project.read_text(encoding="utf-8"))
        try:
            patterns = settings["tool"]["setuptools"]["packages"]["find"]["include"]
        except KeyError as exc:
            raise KernelSourceError(f"{project}: no [tool.setuptools.packages.find] include") from exc
        return tuple(sorted({pattern.split(".")[0].rstrip("*") for pattern in patterns}))
    for listed in sorted(root.glob(f"{DISTRIBUTION}-*.dist-info/top_level.txt")):
        return tuple(sorted(line.strip() for line in listed.read_text().splitlines() if line.strip()))
    raise KernelSourceError(
        f"neither {project} nor {root}/{DISTRIBUTION}-*.dist-info/top_level.txt: the packages "
        "whose kernels are compiled cannot be told"
    )


def scan(root: Path, packages: Iterable[str]) -> KernelSource:
    """The kernel modules of ``packages`` under ``root`` (a package that is not there has
    none: a sandbox may show only some), and their digest."""
    found: dict[str, bytes] = {}
    for package in packages:
        for path in _python_files(root / package):
            text = path.read_bytes()
            if MARKER.search(text):
                parts = path.relative_to(root).with_suffix("").parts
                found[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = text
    return _source(root, found)


def listed(root: Path, modules: Iterable[str]) -> KernelSource:
    """The kernel modules ``modules`` under ``root`` (as a wheel's :data:`MANIFEST` lists
    them), and their digest: the same as :func:`scan` finds where the list is right."""
    found = {}
    for name in modules:
        module = root.joinpath(*name.split("."))
        path = module / "__init__.py" if module.is_dir() else module.with_suffix(".py")
        found[name] = path.read_bytes()
    return _source(root, found)


def _source(root: Path, found: dict[str, bytes]) -> KernelSource:
    digest = hashlib.sha256()
    for name in sorted(found):
        digest.update(name.encode() + b"\0" + found[name] + b"\0")
    return KernelSource(root, tuple(sorted(found)), int.from_bytes(digest.digest()[:8], "little") >> 1)


def _python_files(folder: Path) -> Iterable[Path]:
    """The ``.py`` files of the packages under ``folder``: only folders an import can name
    (``__pycache__``, a build's hidden ``.build-*`` folder, which may be another user's and
    unreadable, and the like are no package)."""
    try:
        entries = list(os.scandir(folder))
    except (FileNotFoundError, NotADirectoryError):
        return
    for item in entries:
        if item.is_dir(follow_symlinks=False) and item.name.isidentifier() and item.name != "__pycache__":
            yield from _python_files(Path(item.path))
        elif item.name.endswith(".py") and item.is_file():
            yield Path(item.path)


@functools.cache
def kernel_source() -> KernelSource:
    """This installation's kernel modules and their digest, read once per process: from its
    wheel's :data:`MANIFEST` where it has one, else found in its packages."""
    root = package_folder().parent
    manifest = package_folder() / MANIFEST
    if not in_checkout() and manifest.is_file():
        try:
            return listed(root, manifest.read_text(encoding="utf-8").split())
        except OSError as exc:
            raise KernelSourceError(f"{manifest} lists a kernel module that is not there ({exc})") from exc
    return scan(root, project_packages(root))
