"""What a backend declares of itself: its arguments, its ground truth; no command asks its name."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from arena.cli import main
from run.backends import BACKEND_SPECS, BACKENDS

ARENA = Path(__file__).parents[2] / "arena"


def test_every_declared_backend_is_registered_and_its_arguments_reach_its_opener():
    """The command line's backend arguments arrive in the options by the names the backend
    declared; the options name no backend's device themselves."""
    from dataclasses import fields

    from arena.backends import backend_options
    from arena.cli import build_parser
    from stack.runtime.backend import BackendOptions

    assert set(BACKEND_SPECS) == set(BACKENDS.names())
    assert {f.name for f in fields(BackendOptions)} == {"seed", "devices"}
    parser = build_parser(["run"])
    for name, spec in BACKEND_SPECS.items():
        given = [word for i, a in enumerate(spec.arguments) for word in (a.flag, f"value-{i}")]
        args = parser.parse_args(["run", "--backend", name, "--seed", "3", *given])
        options = backend_options(args)
        assert options.seed == 3
        assert options.devices == {a.option: f"value-{i}" for i, a in enumerate(spec.arguments)}


def test_a_backend_s_arguments_belong_to_it(capsys, tmp_path):
    assert main(["run", "--serial", "/dev/ttyUSB0", "--out", str(tmp_path)]) == 2
    assert "--serial: not an argument of the twin backend" in capsys.readouterr().err
    assert main(["run", "--backend", "hardware", "--feedback", "truth", "--out", str(tmp_path)]) == 2
    assert "--feedback truth needs ground truth: the hardware backend has none" in capsys.readouterr().err


@pytest.mark.parametrize(
    "path",
    sorted(p.relative_to(ARENA) for folder in ("commands", "console") for p in (ARENA / folder).glob("*.py")),
)
def test_no_command_branches_on_a_backend_s_name(path):
    """A comparison with a backend's name belongs in the backend's declaration, not a command."""
    tree = ast.parse((ARENA / path).read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Compare):
            names = [c.value for c in [node.left, *node.comparators] if isinstance(c, ast.Constant)]
            assert not set(names) & set(BACKEND_SPECS), f"{path}:{node.lineno} compares with a backend's name"
