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
    "run": {"arena", "lab", "envs", "emulation", "twin"},
    "lab": {"arena", "emulation"},
    "hardware": {"twin", "arena", "lab", "run", "envs", "emulation"},
}
"""Packages that must not import others: the runs layer sits below every way in (the command,
the console, the lab) and below the backends it opens (the twin among them), the lab below
the command that serves it, and the hardware's side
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


CONFIG_NEVER_IMPORTS = (
    "stack.planning",
    "stack.control",
    "stack.safety",
    "stack.runtime",
    "run",
    "twin",
    "hardware",
)
"""The config imports no plug-in module nor any registry of one: the parts import the config,
and it assembles their settings from the registries the package's metadata declares
(:mod:`stack.config.plugin_points`), so no import runs back from the config to a part."""


@pytest.mark.parametrize(
    "path", sorted((ROOT / "stack" / "config").glob("*.py")), ids=lambda p: str(p.relative_to(ROOT))
)
def test_the_config_imports_no_plug_in_module(path):
    crossing = sorted(
        m
        for m in imported_modules(path)
        if any(m == p or m.startswith(f"{p}.") for p in CONFIG_NEVER_IMPORTS)
    )
    assert crossing == [], f"stack/config imports {crossing}"


MISSION_SURFACE = {
    # commands, events, the view and the snapshot
    "commands",
    "bus",
    "view",
    "snapshot",
    "report",
    # what it was made of, and its run's clock (the loop's to start and end)
    "config",
    "ids",
    "clock",
    "lost",
    # its life: survey, ticks (the loop's), stops, close
    "survey",
    "tick",
    "settled",
    "run",
    "stop_robots",
    "wind_up",
    "settle_heap",
    "close",
}
"""What a :class:`~stack.runtime.mission.Mission` shows; its parts (routes, records, fleet,
backend, safety filter, ...) are private to it and to the runtime."""

OUTSIDE_THE_RUNTIME = ("arena", "lab", "envs", "run", "twin", "hardware", "emulation")


def test_a_mission_shows_its_surface_and_none_of_its_parts():
    source = (ROOT / "stack" / "runtime" / "mission.py").read_text()
    mission = next(
        node for node in ast.parse(source).body if isinstance(node, ast.ClassDef) and node.name == "Mission"
    )
    shown = {n.name for n in mission.body if isinstance(n, ast.FunctionDef) and not n.name.startswith("_")}
    for node in ast.walk(mission):
        if isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Store):
            if isinstance(node.value, ast.Name) and node.value.id == "self" and not node.attr.startswith("_"):
                shown.add(node.attr)
    assert shown == MISSION_SURFACE


def _mission_reads(path: Path, root: Path = ROOT) -> list[str]:
    """Attributes read or written on an expression that names a mission (``mission.x``,
    ``self.mission.x``, ``run.mission.x``), where ``x`` is not on the mission's surface."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if not isinstance(node, ast.Attribute):
            continue
        owner = node.value
        name = (
            owner.id
            if isinstance(owner, ast.Name)
            else owner.attr
            if isinstance(owner, ast.Attribute)
            else ""
        )
        if name == "mission" and node.attr not in MISSION_SURFACE:
            found.append(f"{path.relative_to(root)}:{node.lineno}: {ast.unparse(node)}")
    return sorted(found, key=lambda hit: int(hit.split(":")[1]))


@pytest.mark.parametrize("package", OUTSIDE_THE_RUNTIME)
def test_nothing_outside_the_runtime_reaches_into_a_mission(package):
    reads = [hit for path in sorted((ROOT / package).rglob("*.py")) for hit in _mission_reads(path)]
    assert reads == [], "\n".join(reads)


def test_a_reach_into_a_mission_is_seen(tmp_path):
    source = tmp_path / "probe.py"
    source.write_text("def f(run, mission):\n    run.mission.fleet.slots\n    mission.ended_by = 'x'\n")
    assert [hit.split(": ")[1] for hit in _mission_reads(source, tmp_path)] == [
        "run.mission.fleet",
        "mission.ended_by",
    ]


STEPPING_ENVIRONMENTS = ("navigate.py", "navigate_vector.py", "multi_navigate_v0.py")


@pytest.mark.parametrize("name", STEPPING_ENVIRONMENTS)
def test_the_environments_step_through_the_mission_s_actuation(name):
    """The safety filter, the saturation and the actions' shaping come from
    :mod:`stack.runtime.actuation`, the mission's own: an environment calls none of them
    itself."""
    path = ROOT / "envs" / name
    tree = ast.parse(path.read_text(), filename=str(path))
    calls = {
        node.func.attr
        for node in ast.walk(tree)
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
    }
    assert not calls & {"saturate", "wheel_rpm"}
    assert not any(
        isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "monitor"
        for node in ast.walk(tree)
    )
    uses = "stack.runtime.actuation" in imported_modules(path) or "actuation" in {
        node.attr for node in ast.walk(tree) if isinstance(node, ast.Attribute)
    }
    assert uses, f"envs/{name} steps without stack.runtime.actuation"


def test_the_runtime_s_files_import_each_other_in_no_circle():
    """Counting the imports made for type checking too: the loop ticks a mission it knows by
    its protocol, the view and the snapshot read the mission's parts, not the mission."""
    folder = ROOT / "stack" / "runtime"
    names = {f"stack.runtime.{p.stem}" for p in folder.glob("*.py")}
    graph = {
        f"stack.runtime.{p.stem}": {m for m in imported_modules(p) if m in names} for p in folder.glob("*.py")
    }
    done: set[str] = set()

    def visit(name: str, path: tuple[str, ...]) -> None:
        assert name not in path, f"a circle: {' -> '.join((*path[path.index(name) :], name))}"
        if name in done:
            return
        for imported in sorted(graph[name]):
            visit(imported, (*path, name))
        done.add(name)

    for name in sorted(graph):
        visit(name, ())
