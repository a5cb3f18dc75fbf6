"""The project's build backend: setuptools' own, with the compiled kernels in the wheel.

``python -m build`` (or ``pip wheel .``) makes a platform wheel: setuptools
builds the extension module ``stack._aot_kernels`` (declared in ``setup.py``)
through :class:`BuildKernels`, which runs ``python -m stack.kernel_build`` on
the source being built, for the portable baseline CPU of the platform
(:func:`stack.kernel_build.portable_cpu`), not for the CPU of the machine that
builds it. On Linux the wheel is then given its manylinux tag by ``auditwheel
repair``, which checks the libraries and symbol versions the module needs
(the tag is the oldest glibc that has them all). An installed platform wheel's
first process finds the build beside :mod:`stack.compiled` and never imports
numba for its kernels.

Every wheel, pure or not, also carries the list of its kernel modules
(:class:`ListKernels`), which its installed processes read instead of every
file of the packages.

``MICROBOT_ARENA_PURE_WHEEL=1`` makes the pure wheel instead (``py3-none-any``,
for platforms no platform wheel is made for: an install of it builds the
kernels in the background on first use). Where the kernels cannot be built
(no C compiler, no ``numba.pycc``) the platform build says why and makes the
pure wheel.

Why a backend around setuptools rather than setuptools alone: the kernel build
imports the kernel modules, so it needs the project's own dependencies
(numba, numpy, and what those modules import); the backend asks for them only
when it builds the platform wheel (``get_requires_for_build_wheel``), so an
editable install and the sdist keep setuptools alone.
"""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
import tempfile
import tomllib
from pathlib import Path
from typing import Any

from setuptools import Extension
from setuptools import build_meta as _setuptools
from setuptools.build_meta import (  # the hooks this backend leaves as setuptools has them
    build_editable,
    build_sdist,
    get_requires_for_build_editable,
    get_requires_for_build_sdist,
    prepare_metadata_for_build_editable,
    prepare_metadata_for_build_wheel,
)
from setuptools.command.build_ext import build_ext
from setuptools.command.build_py import build_py

__all__ = [
    "build_editable",
    "build_sdist",
    "build_wheel",
    "get_requires_for_build_editable",
    "get_requires_for_build_sdist",
    "get_requires_for_build_wheel",
    "prepare_metadata_for_build_editable",
    "prepare_metadata_for_build_wheel",
]

PURE_ENV = "MICROBOT_ARENA_PURE_WHEEL"
"""Set to 1 for the pure wheel."""
KERNELS_ENV = "MICROBOT_ARENA_WHEEL_KERNELS"
"""Set by :func:`build_wheel` while setuptools runs ``setup.py``: declare the kernels' module."""
AOT_MODULE = "stack._aot_kernels"
"""The kernels' extension module (:data:`stack.kernel_cache.AOT_MODULE`)."""
REPAIR_REQUIRES = ["auditwheel>=6.1,<7", "patchelf>=0.17"]
"""What gives a Linux wheel its manylinux tag."""


class KernelBuildError(RuntimeError):
    """The kernels could not be compiled here (the reason is in the message)."""


def pure_wheel_wanted() -> bool:
    return os.environ.get(PURE_ENV, "") not in ("", "0")


def get_requires_for_build_wheel(config_settings: dict[str, Any] | None = None) -> list[str]:
    """setuptools' needs; for the platform wheel also the project's dependencies (the kernel
    build imports the kernel modules) and, on Linux, auditwheel."""
    requires = list(_setuptools.get_requires_for_build_wheel(config_settings))
    if pure_wheel_wanted():
        return requires
    project = tomllib.loads(Path("pyproject.toml").read_text(encoding="utf-8"))["project"]
    requires += project["dependencies"]
    if sys.platform.startswith("linux"):
        requires += REPAIR_REQUIRES
    return requires


def build_wheel(
    wheel_directory: str,
    config_settings: dict[str, Any] | None = None,
    metadata_directory: str | None = None,
) -> str:
    """The platform wheel (manylinux-tagged on Linux), or the pure one (see the module's
    docstring); returns its file name in ``wheel_directory``."""
    if pure_wheel_wanted():
        return _setuptools.build_wheel(wheel_directory, config_settings, metadata_directory)
    os.environ[KERNELS_ENV] = "1"
    try:
        built = _setuptools.build_wheel(wheel_directory, config_settings, metadata_directory)
    except KernelBuildError as exc:
        print(f"the kernels cannot be compiled here ({exc}): making the pure wheel", file=sys.stderr)
        del os.environ[KERNELS_ENV]
        return _setuptools.build_wheel(wheel_directory, config_settings, metadata_directory)
    finally:
        os.environ.pop(KERNELS_ENV, None)
    if sys.platform.startswith("linux"):
        return manylinux(Path(wheel_directory), built)
    return built


def manylinux(folder: Path, wheel: str) -> str:
    """``auditwheel repair`` of ``folder/wheel`` to the most compatible manylinux tag its
    libraries allow, in place of it; returns the new file's name."""
    with tempfile.TemporaryDirectory(dir=folder, prefix=".repair-") as out:
        subprocess.run(
            [sys.executable, "-m", "auditwheel", "repair", "--plat", "auto", "-w", out, str(folder / wheel)],
            check=True,
        )
        (repaired,) = Path(out).glob("*.whl")
        os.replace(repaired, folder / repaired.name)
    (folder / wheel).unlink()
    return repaired.name


def kernel_extensions() -> list[Extension]:
    """For ``setup.py``: the kernels' module while :func:`build_wheel` makes the platform wheel,
    none otherwise (the sdist, an editable install, the pure wheel)."""
    if os.environ.get(KERNELS_ENV) != "1":
        return []
    return [Extension(AOT_MODULE, sources=[])]  # its sources are the kernel modules themselves


class BuildKernels(build_ext):
    """setuptools' ``build_ext``, with the kernels' module built by ``numba.pycc`` (``python -m
    stack.kernel_build``) from the source tree being built."""

    def build_extension(self, ext: Extension) -> None:
        if ext.name != AOT_MODULE:
            super().build_extension(ext)
            return
        target = Path(self.get_ext_fullpath(ext.name)).resolve()
        source = Path.cwd()
        with tempfile.TemporaryDirectory(prefix="kernels-") as scratch:
            env = {
                **os.environ,
                "PYTHONPATH": str(source),
                "PYTHONDONTWRITEBYTECODE": "1",  # nothing written into the tree being built
                "NUMBA_CACHE_DIR": scratch,
            }
            argv = [sys.executable, "-m", "stack.kernel_build", "--out", str(target.parent), "--portable"]
            result = subprocess.run(argv, cwd=source, env=env, capture_output=True, text=True)
        if result.returncode != 0:
            said = (result.stderr.strip() or result.stdout.strip()).splitlines()
            raise KernelBuildError(
                said[-1] if said else f"python -m stack.kernel_build: exit {result.returncode}"
            )
        print(result.stdout.strip())
        if not target.is_file():
            raise KernelBuildError(f"the kernel build made no {target.name}: {result.stdout.strip()}")


class ListKernels(build_py):
    """setuptools' ``build_py``, and the list of the kernel modules it copied, in
    ``stack/kernel_modules.txt`` (:data:`stack.kernel_source.MANIFEST`): an installed wheel
    reads that list instead of reading every file of its packages in every process."""

    def run(self) -> None:
        super().run()
        if self.editable_mode:  # a checkout finds its kernel modules itself
            return
        kernel_source = _load_kernel_source(Path.cwd())
        built = Path(self.build_lib)
        found = kernel_source.scan(built, kernel_source.project_packages(Path.cwd()))
        (built / "stack" / kernel_source.MANIFEST).write_text("".join(f"{m}\n" for m in found.modules))


def _load_kernel_source(source: Path) -> Any:
    """``stack/kernel_source.py`` of the tree being built, loaded on its own (it imports nothing
    of the project; importing ``stack`` here would take the build's own environment's)."""
    name = "_kernel_source_of_the_build"
    spec = importlib.util.spec_from_file_location(name, source / "stack" / "kernel_source.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # (dataclasses look their module up)
    spec.loader.exec_module(module)
    return module
