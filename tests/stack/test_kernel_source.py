"""The kernel modules found in the source, with no list and no import: a module that marks a
kernel is compiled ahead of time the day it is written, and the digest a build is checked
against changes with its source."""

from __future__ import annotations

import ast
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from stack import kernel_source
from stack.kernel_source import KernelSourceError, listed, project_packages, scan

ROOT = Path(__file__).resolve().parents[2]


def write(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(textwrap.dedent(text))


@pytest.fixture
def project(tmp_path: Path) -> Path:
    """A checkout of two packages: kernels in a module, a subpackage and a package's own
    ``__init__``; a plain module, bytecode's folder, a folder the packaging leaves out and a
    build's hidden folders (one unreadable, as another user's build leaves it)."""
    write(
        tmp_path / "pyproject.toml",
        '[tool.setuptools.packages.find]\ninclude = ["alpha*", "beta", "beta.*"]\n',
    )
    write(tmp_path / "alpha/__init__.py", "")
    write(
        tmp_path / "alpha/hot.py",
        'from stack.compiled import entry\n\n@entry("f8(f8)")\ndef f(x):\n    return x\n',
    )
    write(
        tmp_path / "alpha/sub/helpers.py",
        "from stack.compiled import inner\n\n@inner\ndef g(x):\n    return x\n",
    )
    write(tmp_path / "alpha/plain.py", "def entry(x):\n    return x  # @entry( in a comment is no kernel\n")
    write(tmp_path / "alpha/__pycache__/stale.py", '@entry("f8(f8)")\n')
    write(tmp_path / "beta/__init__.py", "@inner\ndef h(x):\n    return x\n")
    write(tmp_path / "beta/.build-x1/half_built.py", '@entry("f8(f8)")\n')
    (tmp_path / "alpha/.build-locked").mkdir(mode=0o000)
    write(tmp_path / "gamma/outside.py", '@entry("f8(f8)")\n')
    return tmp_path


def test_every_module_that_marks_a_kernel_is_found(project):
    found = scan(project, project_packages(project))
    assert project_packages(project) == ("alpha", "beta")
    assert found.modules == ("alpha.hot", "alpha.sub.helpers", "beta")
    assert found.root == project and 0 < found.digest < 2**63


def test_the_digest_follows_the_kernels_source_and_a_new_kernel_module(project):
    packages = project_packages(project)
    before = scan(project, packages).digest
    write(project / "alpha/plain.py", "x = 2\n")
    assert scan(project, packages).digest == before, "a module with no kernel is not in the digest"
    write(project / "alpha/hot.py", '@entry("f8(f8)")\ndef f(x):\n    return x + 1\n')
    edited = scan(project, packages)
    assert edited.digest != before
    write(project / "beta/fleet/step.py", '@entry("f8(f8)")\ndef s(x):\n    return x\n')
    grown = scan(project, packages)
    assert "beta.fleet.step" in grown.modules and grown.digest != edited.digest
    assert scan(project, (*packages, "missing")) == grown, "a package not there has no kernel"


def test_an_installed_package_names_its_packages_in_its_metadata(project):
    (project / "pyproject.toml").unlink()
    write(project / "microbot_arena-0.2.0.dist-info/top_level.txt", "beta\nalpha\n")
    assert project_packages(project) == ("alpha", "beta")
    (project / "microbot_arena-0.2.0.dist-info/top_level.txt").unlink()
    with pytest.raises(KernelSourceError, match=r"neither .*pyproject.toml nor .*top_level.txt"):
        project_packages(project)
    write(project / "pyproject.toml", "[project]\nname = 'x'\n")
    with pytest.raises(KernelSourceError, match=r"no \[tool.setuptools.packages.find\] include"):
        project_packages(project)


def test_a_wheel_s_list_of_kernel_modules_gives_the_digest_the_scan_gives(project):
    found = scan(project, project_packages(project))
    assert listed(project, found.modules) == found
    with pytest.raises(FileNotFoundError):
        listed(project, [*found.modules, "alpha.gone"])


def test_an_installed_package_reads_its_wheel_s_list_not_its_files(project, monkeypatch):
    (project / "pyproject.toml").unlink()
    write(project / "stack/kernel_modules.txt", "alpha.hot\nbeta\n")
    monkeypatch.setattr(kernel_source, "package_folder", lambda: project / "stack")
    kernel_source.kernel_source.cache_clear()
    try:
        assert kernel_source.kernel_source() == listed(project, ["alpha.hot", "beta"])
        write(project / "stack/kernel_modules.txt", "alpha.gone\n")
        kernel_source.kernel_source.cache_clear()
        with pytest.raises(KernelSourceError, match="lists a kernel module that is not there"):
            kernel_source.kernel_source()
    finally:
        kernel_source.kernel_source.cache_clear()


def marked_kernels(path: Path) -> bool:
    """Whether ``path`` decorates a function with ``entry(...)`` or ``inner`` (read as syntax,
    not as text: a check of the scan by other means)."""
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.FunctionDef):
            for decorator in node.decorator_list:
                called = decorator.func if isinstance(decorator, ast.Call) else decorator
                if isinstance(called, ast.Name) and called.id in ("entry", "inner"):
                    return True
    return False


def test_this_checkout_s_kernel_modules_are_those_that_mark_kernels():
    found = kernel_source.kernel_source()
    expected = set()
    for package in project_packages(ROOT):
        for path in (ROOT / package).rglob("*.py"):
            text = path.read_text()
            maybe = "entry" in text or "inner" in text  # (parsing only these keeps the test fast)
            if "__pycache__" not in path.parts and maybe and marked_kernels(path):
                expected.add(".".join(path.relative_to(ROOT).with_suffix("").parts))
    assert set(found.modules) == expected
    assert {"stack.planning.tree", "twin.drive_kernel", "envs.observation"} <= expected


def test_finding_the_kernel_modules_imports_none_of_them():
    probe = (
        "import sys\n"
        "from stack import kernel_source\n"
        "found = kernel_source.kernel_source()\n"
        "ours = {name.split('.')[0] for name in found.modules}\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] in ours | {'numpy', 'numba'}))\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, cwd=ROOT, timeout=60
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "['stack', 'stack.kernel_source']"


def test_the_runtime_of_the_kernels_does_not_import_their_build():
    """No circle: the decorators and the choice of a build (compiled) read the source
    (kernel_source) and the cache (kernel_cache); only the build imports them all."""

    def imports(module: str) -> set[str]:
        tree = ast.parse((ROOT / f"{module.replace('.', '/')}.py").read_text())
        names = {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module}
        names |= {
            f"{n.module}.{a.name}" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) for a in n.names
        }
        names |= {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
        return {name for name in names if name.startswith("stack.")}

    assert imports("stack.kernel_source") == set()
    assert imports("stack.kernel_cache") == set()
    assert not any("kernel_build" in name for name in imports("stack.compiled"))
    assert "stack.compiled" in imports("stack.kernel_build")
