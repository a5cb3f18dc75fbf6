"""The ``arena`` command starts light: help and usage errors import no heavy library."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys

import pytest

HEAVY = ("numba", "matplotlib", "rerun", "cv2", "scipy", "pymunk", "twin", "hardware", "digi.xbee", "tqdm")
"""("digi" alone is a namespace stub the digi-xbee package's .pth file loads at every start.)"""


def modules_after(argv: list[str]) -> tuple[int, set[str]]:
    """Run ``arena ARGV`` in a fresh interpreter; its exit status and the heavy modules it loaded."""
    probe = (
        "import json, sys\n"
        "from arena.cli import main\n"
        "try:\n"
        f"    code = main({argv!r})\n"
        "except SystemExit as exit:\n"
        "    code = exit.code\n"
        f"heavy = sorted(h for h in {list(HEAVY)!r} if h in sys.modules)\n"
        "print(json.dumps([code, heavy]), file=sys.stderr)\n"
    )
    result = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True)
    code, heavy = json.loads(result.stderr.strip().splitlines()[-1])
    return code, set(heavy)


@pytest.mark.parametrize(
    "argv",
    [
        ["--help"],
        ["run", "--help"],
        ["plan", "--help"],
        ["detect", "--help"],
        ["twin", "--help"],
        ["experiment", "controllers", "--help"],
        ["hardware", "check", "--help"],
        ["run", "--controller", "mpc"],
        ["nonsense"],
    ],
    ids=" ".join,
)
def test_help_and_usage_errors_import_no_heavy_library(argv):
    code, heavy = modules_after(argv)
    assert code in (0, 2)
    assert heavy == set()


def test_the_choices_come_from_the_registries(capsys):
    from arena.cli import main

    with pytest.raises(SystemExit):
        main(["run", "--controller", "mpc"])
    err = capsys.readouterr().err
    assert "invalid choice: 'mpc' (choose from 'ik', 'pid')" in err
    with pytest.raises(SystemExit):
        main(["plan", "--planner", "prm", "--map", "x.png"])
    assert "(choose from 'informed', 'rrtstar')" in capsys.readouterr().err


def test_precompile_builds_the_kernels_once_and_fills_the_compiled_code_cache():
    result = subprocess.run([sys.executable, "-m", "arena.precompile"], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    first, last = result.stdout.splitlines()
    if shutil.which("cc") is not None:
        assert first.startswith("ahead-of-time kernels: up to date"), "make built them from this source"
    assert last.startswith("compiled code ready")
