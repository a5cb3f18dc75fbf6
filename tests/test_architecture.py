"""The package seams of DESIGN.md, checked on the source: the stack runs on both
backends, so it must not import the twin, the hardware adapters, the
application layer, a physics engine, a serial port or a recorder."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FORBIDDEN_IN_STACK = {
    "twin",
    "hardware",
    "envs",
    "arena",
    "lab",
    "pymunk",
    "serial",
    "rerun",
    "matplotlib",
    "tqdm",
}


IMPORTING_CALLS = {"import_module", "__import__"}
"""Calls that import the module their first argument names (``importlib.import_module``,
``from importlib import import_module``, the builtin ``__import__``)."""


def imported_through_calls(tree: ast.AST) -> set[str]:
    """The absolute modules ``tree`` imports through :data:`IMPORTING_CALLS` with a literal name:
    ``importlib.import_module("x.y")`` imports ``x.y`` as surely as ``import x.y`` does."""
    names = set()
    for node in ast.walk(tree):
        if not (isinstance(node, ast.Call) and node.args):
            continue
        called = node.func.attr if isinstance(node.func, ast.Attribute) else getattr(node.func, "id", "")
        named = node.args[0]
        if called in IMPORTING_CALLS and isinstance(named, ast.Constant) and isinstance(named.value, str):
            if named.value and not named.value.startswith("."):
                names.add(named.value)
    return names


def imported_roots(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    roots = {name.split(".")[0] for name in imported_through_calls(tree)}
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            roots.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            roots.add(node.module.split(".")[0])
    return roots


@pytest.mark.parametrize(
    "path", sorted((ROOT / "stack").rglob("*.py")), ids=lambda p: str(p.relative_to(ROOT))
)
def test_the_stack_imports_no_backend_adapter_or_gui(path):
    assert not imported_roots(path) & FORBIDDEN_IN_STACK


@pytest.mark.parametrize(
    "path", sorted((ROOT / "twin").rglob("*.py")), ids=lambda p: str(p.relative_to(ROOT))
)
def test_the_twin_does_not_reach_into_the_hardware_or_the_application(path):
    assert not imported_roots(path) & {"hardware", "arena", "envs", "lab"}


PACKAGE_RULES = {
    "run": {"arena", "lab", "envs", "emulation"},
    "lab": {"arena", "emulation"},
    "hardware": {"twin", "arena", "lab", "run", "envs", "emulation"},
}
"""Packages that must not import others: the runs layer sits below every way in (the command,
the console, the lab), the lab below the command that serves it, and the hardware's side
knows nothing of the twin (the emulated table, :mod:`emulation`, puts the two together)."""


@pytest.mark.parametrize(
    "path",
    sorted(path for package in PACKAGE_RULES for path in (ROOT / package).rglob("*.py")),
    ids=lambda p: str(p.relative_to(ROOT)),
)
def test_a_package_imports_nothing_above_it(path):
    package = path.relative_to(ROOT).parts[0]
    crossing = imported_roots(path) & PACKAGE_RULES[package]
    assert not crossing, f"{package}/ imports {sorted(crossing)}"


@pytest.mark.parametrize("name", ["child.py", "confinement.py", "contract.py"])
def test_a_lab_program_s_process_loads_nothing_of_the_loop(name):
    """What runs beside a program, in its confined process, is the contract and the
    confinement alone: no part of the stack, the backends or the application, and nothing
    heavy (the program imports what it needs itself)."""
    imported = imported_roots(ROOT / "lab" / name)
    assert not imported & {"stack", "twin", "hardware", "envs", "arena", "numpy", "cv2"}, imported


def imported_modules(path: Path) -> set[str]:
    """Every absolute module name ``path`` imports (``from a.b import c`` counts ``a.b``, and so
    does ``importlib.import_module("a.b")``)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    names = imported_through_calls(tree)
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
    return names


INSIDE_THE_STACK = {
    "planning": ("stack.perception", "stack.runtime"),
    "safety": ("stack.perception", "stack.runtime", "stack.planning"),
    "control": ("stack.perception", "stack.runtime", "stack.planning", "stack.safety"),
    "perception": ("stack.runtime", "stack.planning", "stack.safety", "stack.control"),
}
"""Seams inside the stack: planning and safety read the map (``stack.occupancy``) that
perception builds, never perception itself; perception hands frames' results to whoever asks
and imports no part that uses them; messages that cross (``stack.messages``) have their own
module."""


@pytest.mark.parametrize(
    ("package", "path"),
    [
        (package, path)
        for package in INSIDE_THE_STACK
        for path in sorted((ROOT / "stack" / package).rglob("*.py"))
    ],
    ids=lambda value: value if isinstance(value, str) else str(value.relative_to(ROOT)),
)
def test_the_parts_of_the_stack_keep_their_seams(package, path):
    forbidden = INSIDE_THE_STACK[package]
    crossing = sorted(m for m in imported_modules(path) if m.startswith(forbidden))
    assert crossing == [], f"stack.{package} imports {crossing}"


@pytest.mark.parametrize(
    "module",
    [
        "stack.geometry",
        "stack.occupancy",
        "stack.planning.planner",
        "envs.observation",
        "twin.physics",
        "hardware.xbee_radio",
    ],
)
def test_every_module_imports_on_its_own(module):
    """A fresh interpreter importing this module first: catches import cycles that an
    import order elsewhere would hide."""
    import subprocess
    import sys

    result = subprocess.run(
        [sys.executable, "-c", f"import {module}"], capture_output=True, text=True, cwd=ROOT
    )
    assert result.returncode == 0, result.stderr[-2000:]


def test_an_import_through_importlib_counts_as_an_import(tmp_path):
    """A literal name handed to importlib is an import the package rules see; a name built at
    run time (a registry's, a discovered kernel module's) and a relative one are not."""
    source = tmp_path / "module.py"
    source.write_text(
        "import importlib\n"
        "from importlib import import_module\n"
        'importlib.import_module("twin.physics")\n'
        'import_module("hardware")\n'
        '__import__("arena.cli")\n'
        'importlib.import_module(".sibling", "lab")\n'
        "name = 'lab'\n"
        "importlib.import_module(name)\n"
    )
    assert imported_roots(source) == {"importlib", "twin", "hardware", "arena"}
    assert imported_modules(source) == {"importlib", "twin.physics", "hardware", "arena.cli"}

