"""Where the configs that ship with microbot-arena live, and how a config is named (no heavy
imports: the CLI's parsers use these before any config is loaded).

The project's ``configs/`` folder is package data: ``stack/config/shipped`` in a checkout is a
link to it, and in a wheel a copy of it, so :func:`importlib.resources.files` finds it the same
way in both. It holds the base config (``arena.toml``) and a folder per kind of file
(:data:`KINDS`). A user's own files are given by path; one of them reaches a shipped file with
``include = "shipped:arena.toml"`` (:data:`SHIPPED_PREFIX`), wherever it lives.
"""

from importlib import resources
from pathlib import Path

SHIPPED_PREFIX = "shipped:"
"""An include (or a name) that starts with this names a file relative to :data:`CONFIG_DIR`."""


def _shipped_dir() -> Path:
    folder = resources.files("stack.config").joinpath("shipped")
    # Installed as files (a wheel, a checkout), never from a zip: includes are paths.
    return Path(str(folder))


CONFIG_DIR = _shipped_dir()
"""The configs that ship: ``configs/`` of the checkout, or its copy in the installed package."""
SCENARIO_DIR = CONFIG_DIR / "scenarios"
PROFILE_DIR = CONFIG_DIR / "profiles"
"""Partial configs laid over a scenario: the timing of a table (``reference_table``)."""
FAULTS_DIR = CONFIG_DIR / "faults"
"""Fault profiles: a ``[backend.twin.faults]`` table laid over a scenario (``arena soak --faults``)."""
SWEEP_DIR = CONFIG_DIR / "sweeps"
"""Sweep specs: the reference's studies (``arena sweep NAME``)."""
KINDS: dict[str, Path] = {
    "scenario": SCENARIO_DIR,
    "profile": PROFILE_DIR,
    "fault profile": FAULTS_DIR,
    "sweep spec": SWEEP_DIR,
}
"""Each kind of shipped file and its folder (``arena configs`` lists them)."""
DEFAULT_SCENARIO = "four_robots"


def shipped_path(name: str) -> Path | None:
    """The shipped file a ``shipped:`` name points at (``shipped:scenarios/maze.toml``), or None
    when ``name`` does not start with :data:`SHIPPED_PREFIX`."""
    if not name.startswith(SHIPPED_PREFIX):
        return None
    return CONFIG_DIR / name.removeprefix(SHIPPED_PREFIX)


def named_toml(name_or_path: str | Path, folder: Path, kind: str, error: type[Exception]) -> Path:
    """A TOML file given by path, or by the name of one in ``folder``. When there is no such
    file, raises ``error`` with one line naming the ``kind`` of file and the names ``folder`` has."""
    text = str(name_or_path)
    if len(text) > 255:
        raise error(f"a {kind} name of {len(text)} characters: no file has a name that long")
    candidate = shipped_path(text) or Path(name_or_path)
    if candidate.suffix == ".toml" or candidate.parent != Path("."):
        if not candidate.is_file():
            raise error(f"{text}: no such {kind}")
        return candidate
    named = folder / f"{text}.toml"
    if not named.is_file():
        known = ", ".join(sorted(p.stem for p in folder.glob("*.toml")))
        raise error(f"unknown {kind} {text!r}; known: {known}")
    return named
