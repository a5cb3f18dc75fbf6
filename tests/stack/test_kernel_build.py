"""The kernels' build for an installed package: found in the user's kernel cache, made there
once in the background, and, where it cannot be made (numba.pycc gone, no compiler), the JIT
with the reason kept. The wheel's whole path (a real background build from a clean install)
is ``make wheel-check``, which CI runs."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from stack import compiled, kernel_cache

ROOT = Path(__file__).resolve().parents[2]


def run_as_installed(script: str, cache: Path) -> subprocess.CompletedProcess:
    """``script`` in a fresh interpreter that takes the package for an installed one with no
    build beside it (its kernels come from ``cache`` or the JIT)."""
    prelude = textwrap.dedent(
        """
        import stack.kernel_build as kernel_build, stack.compiled as compiled
        import stack.kernel_cache as kernel_cache, stack.kernel_source as kernel_source
        kernel_source.in_checkout = lambda: False
        compiled._import = lambda name: None
        """
    )
    env = {k: v for k, v in os.environ.items() if k != compiled.JIT_ONLY}
    env[kernel_cache.CACHE_ENV] = str(cache)
    return subprocess.run(
        [sys.executable, "-c", prelude + textwrap.dedent(script)],
        capture_output=True,
        text=True,
        env=env,
        cwd=ROOT,
        timeout=300,
    )


def test_the_cache_is_keyed_by_source_and_cpu(monkeypatch, tmp_path):
    monkeypatch.setenv(kernel_cache.CACHE_ENV, str(tmp_path))
    folder = kernel_cache.cache_folder(0x1234)
    assert folder.parent == tmp_path / "kernels"
    assert folder.name.startswith("0000000000001234-") and kernel_cache.cpu_tag() in folder.name
    monkeypatch.delenv(kernel_cache.CACHE_ENV)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert kernel_cache.cache_root() == tmp_path / "xdg" / "microbot-arena"


@pytest.mark.skipif(compiled.aot_module() is None, reason="no compiled kernels in this checkout (make)")
def test_an_installed_package_loads_its_build_from_the_cache_without_numba(tmp_path):
    folder = kernel_cache.cache_folder(compiled.source_digest()).relative_to(kernel_cache.cache_root())
    built = Path(compiled.aot_module().__file__)  # type: ignore[union-attr,arg-type]
    (tmp_path / folder).mkdir(parents=True)
    shutil.copy(built, tmp_path / folder / built.name)
    result = run_as_installed(
        """
        import sys
        import stack.planning.planner
        module = compiled.aot_module()
        print(module.__file__, "numba" in sys.modules)
        """,
        tmp_path,
    )
    assert result.returncode == 0, result.stderr
    path, numba = result.stdout.split()
    assert Path(path) == tmp_path / folder / built.name and numba == "False"
    assert "in the background" not in result.stderr


def test_without_numba_pycc_the_build_leaves_its_reason_and_the_jit_plans(tmp_path):
    result = run_as_installed(
        """
        import sys
        sys.modules["numba.pycc"] = None  # the day numba drops it
        assert kernel_build.build_into_cache() is None
        folder = kernel_cache.cache_folder(compiled.source_digest())
        print((folder / kernel_cache.UNAVAILABLE).read_text().strip())
        print(sorted(p.name for p in folder.iterdir()))
        """,
        tmp_path,
    )
    assert result.returncode == 0, result.stderr
    reason, files = result.stdout.splitlines()
    assert reason.startswith("ModuleNotFoundError") and "numba.pycc" in reason
    assert files == "['unavailable.txt']", "no lock or half-made build is left"

    plan = run_as_installed(
        """
        import logging
        logging.basicConfig(level=logging.INFO)
        assert compiled.aot_module() is None
        from arena.cli import main
        main(["plan", "--scenario", "maze", "--time-limit", "0.5", "--json", "--seed", "2"])
        """,
        tmp_path,
    )
    assert plan.returncode == 0, plan.stderr
    assert json.loads(plan.stdout.splitlines()[-1])["solved"]
    assert "compiled kernels unavailable here (ModuleNotFoundError" in plan.stderr
    assert "in the background" not in plan.stderr, "no build is tried again"


def test_precompile_check_says_why_the_jit_serves(tmp_path):
    from stack.compiled import source_digest

    result = run_as_installed(
        f"""
        import os
        folder = kernel_cache.cache_folder({source_digest()})
        folder.mkdir(parents=True)
        (folder / kernel_cache.UNAVAILABLE).write_text("CompileError: no C compiler\\n")
        from arena import precompile
        print(precompile.kernels_source())
        """,
        tmp_path,
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith("numba's JIT: CompileError: no C compiler (from ")


def test_one_background_build_at_a_time(tmp_path, monkeypatch):
    monkeypatch.setenv(kernel_cache.CACHE_ENV, str(tmp_path))
    folder = kernel_cache.cache_folder(7)
    folder.mkdir(parents=True)
    (folder / kernel_cache.LOCK).write_text(str(os.getpid()))  # a live builder
    started = []
    monkeypatch.setattr(kernel_cache.subprocess, "Popen", lambda *a, **k: started.append(a))
    kernel_cache.start_background_build(7)
    assert started == []
    (folder / kernel_cache.LOCK).write_text("999999999")  # a builder that died
    kernel_cache.start_background_build(7)
    assert len(started) == 1 and started[0][0][1:] == ["-m", "stack.kernel_build", "--cache", "--nice"]


def test_a_build_compiles_its_kernels_afresh_never_from_numba_s_cache():
    """numba keys a function's cache on its own file alone: a kernel's cached code can hold an
    inner kernel of another file as it was before that file changed."""
    probe = (
        "import os\n"
        f"os.environ[{compiled.JIT_ONLY!r}] = '1'\n"
        "import stack.safety.barrier_kernel as kernel\n"
        "print(type(kernel.nearest_in_polygon._cache).__name__)\n"
    )
    caches = {}
    for building in ("", "1"):
        env = {**{k: v for k, v in os.environ.items() if k != compiled.BUILDING}, compiled.BUILDING: building}
        done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, env=env)
        assert done.returncode == 0, done.stderr
        caches[building] = done.stdout.strip()
    assert caches == {"": "FunctionCache", "1": "NullCache"}
    build = (  # the build, stopped where it starts to compile: does it say it is building?
        "import os, numba.pycc\n"
        "class Compiling(Exception): pass\n"
        "class CC:\n"
        "    def __init__(self, name):\n"
        f"        raise Compiling(os.environ.get({compiled.BUILDING!r}))\n"
        "numba.pycc.CC = CC\n"
        "from stack import kernel_build\n"
        "try:\n"
        "    kernel_build.compile_ahead(kernel_build.Path('unused'))\n"
        "except Compiling as why:\n"
        "    print(why)\n"
    )
    env = {k: v for k, v in os.environ.items() if k not in (compiled.BUILDING, compiled.JIT_ONLY)}
    done = subprocess.run([sys.executable, "-c", build], capture_output=True, text=True, env=env)
    assert done.returncode == 0 and done.stdout.strip() == "1", done.stderr
