"""Where the project's configs live, and the default scenario (no heavy imports: the CLI's
parsers use these before any config is loaded)."""

from pathlib import Path

CONFIG_DIR = Path(__file__).resolve().parents[2] / "configs"
"""The project's own configs/ folder."""
SCENARIO_DIR = CONFIG_DIR / "scenarios"
PROFILE_DIR = CONFIG_DIR / "profiles"
"""Partial configs laid over a scenario: the timing of a table (``reference_table``)."""
FAULTS_DIR = CONFIG_DIR / "faults"
"""Fault profiles: a ``[faults]`` table laid over a scenario (``arena soak --faults``)."""
DEFAULT_SCENARIO = "four_robots"


def named_toml(name_or_path: str | Path, folder: Path, kind: str, error: type[Exception]) -> Path:
    """A TOML file given by path, or by the name of one in ``folder``. When there is no such
    file, raises ``error`` with one line naming the ``kind`` of file and the names ``folder`` has."""
    candidate = Path(name_or_path)
    if len(str(name_or_path)) > 255:
        raise error(f"a {kind} name of {len(str(name_or_path))} characters: no file has a name that long")
    if candidate.suffix == ".toml" or candidate.parent != Path("."):
        if not candidate.is_file():
            raise error(f"{candidate}: no such {kind}")
        return candidate
    named = folder / f"{name_or_path}.toml"
    if not named.is_file():
        known = ", ".join(sorted(p.stem for p in folder.glob("*.toml")))
        raise error(f"unknown {kind} {str(name_or_path)!r}; known: {known}")
    return named
