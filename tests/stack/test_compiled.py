"""The planners' kernels, compiled ahead of time at installation: used when built from the
current source (without importing numba), the JIT otherwise, with the same results."""

from __future__ import annotations

import json
import logging
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from stack import compiled

ROOT = Path(__file__).resolve().parents[2]
PLAN = ["-m", "arena.cli", "plan", "--scenario", "maze", "--time-limit", "2", "--json", "--seed", "3"]


def fresh(*argv: str, jit: bool = False) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != compiled.JIT_ONLY}
    if jit:
        env[compiled.JIT_ONLY] = "1"
    return subprocess.run(
        [sys.executable, *argv], capture_output=True, text=True, env=env, cwd=ROOT, timeout=300
    )


@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler: the kernels cannot be built here")
def test_installation_built_the_kernels_and_a_fresh_plan_never_imports_numba():
    assert compiled.aot_module() is not None or os.environ.get(compiled.JIT_ONLY), "run make: it builds them"
    probe = "import sys, stack.planning.planner, stack.occupancy; print('numba' in sys.modules)"
    assert fresh("-c", probe).stdout.strip() == "False"


def test_the_compiled_and_the_jit_kernels_plan_the_same_route():
    ahead, jit = fresh(*PLAN), fresh(*PLAN, jit=True)
    assert ahead.returncode == jit.returncode == 0, ahead.stderr + jit.stderr
    a, b = json.loads(ahead.stdout), json.loads(jit.stdout)
    assert a["solved"] and a["path"] == b["path"] and a["iterations"] == b["iterations"]


def test_kernels_older_than_their_source_are_not_used(monkeypatch, caplog):
    if compiled.aot_module() is None:
        pytest.skip("no compiled kernels in this checkout")
    monkeypatch.setattr(compiled, "source_digest", lambda: 12345)
    compiled.aot_module.cache_clear()
    try:
        with caplog.at_level(logging.WARNING):
            assert compiled.aot_module() is None
        assert "older than their source" in caplog.text
    finally:
        monkeypatch.undo()
        compiled.aot_module.cache_clear()
    assert compiled.aot_module() is not None


def test_the_makefile_rebuilds_when_any_kernel_module_changes():
    """make's list of what the build depends on is found as the build finds its modules."""
    printer = "print-kernels:\n\t@echo $(KERNELS)\n"
    listed = subprocess.run(
        ["make", "-s", "-f", "Makefile", "-f", "-", "print-kernels"],
        input=printer, capture_output=True, text=True, cwd=ROOT, timeout=60, check=True,
    )  # fmt: skip
    files = {os.path.normpath(name) for name in listed.stdout.split()}
    modules = {f"{name.replace('.', '/')}.py" for name in compiled.kernel_modules()}
    assert modules <= files
    assert {"stack/compiled.py", "stack/kernel_build.py", "stack/kernel_source.py"} <= files


def test_every_entry_has_a_signature_and_every_kernel_module_is_found():
    for name in compiled.kernel_modules():
        __import__(name)
    modules = {function.__module__ for function, _ in compiled.ENTRIES.values()}
    assert modules <= set(compiled.kernel_modules())
    assert {"stack.planning.tree", "stack.occupancy", "twin.drive_kernel", "envs.observation"} <= modules
    assert all(re.fullmatch(r"[\w(]+.*\)", signature) for _, signature in compiled.ENTRIES.values())


def test_jit_kernels_outside_the_compiled_module_compile_beside_it(tmp_path):
    """numba's JIT cannot call into the compiled module: a JIT kernel that calls an entry
    compiles only where the entries are JIT too. Every JIT kernel the loop, the envs or the
    reference planner use must compile, from an empty cache, where the build serves."""
    probe = (
        "import numpy as np\n"
        "from stack import compiled\n"
        "assert compiled.aot_module() is not None\n"
        "from arena.precompile import warm_caches\n"
        "warm_caches()\n"
        "print('ok')\n"
    )
    env = {k: v for k, v in os.environ.items() if k != compiled.JIT_ONLY}
    env["NUMBA_CACHE_DIR"] = str(tmp_path)
    if compiled.aot_module() is None:
        pytest.skip("no compiled kernels in this checkout (make)")
    result = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, env=env, cwd=ROOT, timeout=300
    )
    assert result.returncode == 0 and result.stdout.strip() == "ok", result.stderr[-3000:]
