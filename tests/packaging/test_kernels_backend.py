"""The build backend's choices, without building: what the platform wheel asks for and
declares, its fallback to the pure wheel, and the CPU its kernels are built for. The builds
themselves (the sdist, both wheels, each installed and run) are ``make wheel-check``."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

from stack import kernel_build

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "build_hooks"))
import kernels_backend as backend  # noqa: E402


@pytest.fixture
def setuptools_alone(monkeypatch):
    """setuptools' hooks answered without running setup.py; the calls recorded."""
    calls: list[str | None] = []
    monkeypatch.chdir(ROOT)
    monkeypatch.delenv(backend.PURE_ENV, raising=False)
    monkeypatch.setattr(backend._setuptools, "get_requires_for_build_wheel", lambda settings=None: ["wheel"])

    def build_wheel(directory, settings=None, metadata=None):
        calls.append(os.environ.get(backend.KERNELS_ENV))
        return "microbot_arena-0.2.0-cp311-cp311-linux_x86_64.whl"

    monkeypatch.setattr(backend._setuptools, "build_wheel", build_wheel)
    return calls


def test_the_platform_wheel_asks_for_the_project_s_dependencies_and_the_pure_one_does_not(
    setuptools_alone, monkeypatch
):
    wanted = backend.get_requires_for_build_wheel()
    assert wanted[0] == "wheel"
    assert any(r.startswith("numba") for r in wanted) and any(r.startswith("numpy") for r in wanted)
    if sys.platform.startswith("linux"):
        assert any(r.startswith("auditwheel") for r in wanted)
    monkeypatch.setenv(backend.PURE_ENV, "1")
    assert backend.get_requires_for_build_wheel() == ["wheel"]


def test_the_kernels_module_is_declared_only_while_the_platform_wheel_is_built(setuptools_alone, monkeypatch):
    assert backend.kernel_extensions() == [], "the sdist and an editable install declare no extension"
    monkeypatch.setattr(backend, "manylinux", lambda folder, wheel: wheel.replace("linux", "manylinux_2_35"))
    built = backend.build_wheel("dist")
    assert setuptools_alone == ["1"] and os.environ.get(backend.KERNELS_ENV) is None
    if sys.platform.startswith("linux"):
        assert built == "microbot_arena-0.2.0-cp311-cp311-manylinux_2_35_x86_64.whl"
    monkeypatch.setenv(backend.KERNELS_ENV, "1")
    (extension,) = backend.kernel_extensions()
    assert extension.name == "stack._aot_kernels"


def test_where_the_kernels_cannot_be_compiled_the_pure_wheel_is_made(setuptools_alone, monkeypatch, capsys):
    def build_wheel(directory, settings=None, metadata=None):
        setuptools_alone.append(os.environ.get(backend.KERNELS_ENV))
        if os.environ.get(backend.KERNELS_ENV):
            raise backend.KernelBuildError("CompileError: command 'cc' failed")
        return "microbot_arena-0.2.0-py3-none-any.whl"

    monkeypatch.setattr(backend._setuptools, "build_wheel", build_wheel)
    assert backend.build_wheel("dist") == "microbot_arena-0.2.0-py3-none-any.whl"
    assert setuptools_alone == ["1", None]
    assert "cannot be compiled here (CompileError: command 'cc' failed): making the pure wheel" in (
        capsys.readouterr().err
    )


def test_a_failed_kernel_build_says_its_last_line(monkeypatch, tmp_path):
    from setuptools import Distribution

    command = backend.BuildKernels(Distribution({"name": "x", "ext_modules": []}))
    command.initialize_options()
    command.build_lib, command.inplace = str(tmp_path), False
    monkeypatch.setattr(command, "get_ext_fullpath", lambda name: str(tmp_path / "stack" / "_aot.so"))
    failed = type(
        "Done", (), {"returncode": 1, "stdout": "", "stderr": "Traceback\nModuleNotFoundError: numba"}
    )
    monkeypatch.setattr(backend.subprocess, "run", lambda *a, **k: failed)
    with pytest.raises(backend.KernelBuildError, match="^ModuleNotFoundError: numba$"):
        command.build_extension(backend.Extension(backend.AOT_MODULE, sources=[]))


def test_a_wheel_s_kernels_are_built_for_the_platform_s_baseline_cpu(monkeypatch):
    monkeypatch.delenv(kernel_build.WHEEL_CPU_ENV, raising=False)
    assert kernel_build.portable_cpu("x86_64") == "x86-64"
    assert kernel_build.portable_cpu("aarch64") == "generic"
    assert kernel_build.portable_cpu("riscv64") == "generic"
    monkeypatch.setenv(kernel_build.WHEEL_CPU_ENV, "x86-64-v3")
    assert kernel_build.portable_cpu("x86_64") == "x86-64-v3"
    assert backend.AOT_MODULE == kernel_build.AOT_MODULE


def test_every_wheel_lists_the_kernel_modules_it_ships(monkeypatch, tmp_path):
    from setuptools import Distribution

    source, built = tmp_path / "source", tmp_path / "build"
    for tree in (source, built):
        (tree / "stack").mkdir(parents=True)
        (tree / "alpha").mkdir()
        (tree / "alpha" / "hot.py").write_text('@entry("f8(f8)")\ndef f(x):\n    return x\n')
        (tree / "alpha" / "plain.py").write_text("x = 1\n")
    (source / "stack" / "kernel_source.py").write_text((ROOT / "stack" / "kernel_source.py").read_text())
    (source / "pyproject.toml").write_text(
        '[tool.setuptools.packages.find]\ninclude = ["alpha*", "stack*"]\n'
    )
    monkeypatch.chdir(source)
    monkeypatch.setattr(backend.build_py, "run", lambda self: None)  # the files are copied above
    command = backend.ListKernels(Distribution({"name": "x"}))
    command.initialize_options()
    command.build_lib, command.editable_mode = str(built), False
    command.run()
    assert (built / "stack" / "kernel_modules.txt").read_text() == "alpha.hot\n"
