"""Where the project's configs live, and the default scenario (no heavy imports: the CLI's
parsers use these before any config is loaded)."""

from pathlib import Path

CONFIG_DIR = Path(__file__).resolve().parents[2] / "configs"
"""The project's own configs/ folder."""
SCENARIO_DIR = CONFIG_DIR / "scenarios"
PROFILE_DIR = CONFIG_DIR / "profiles"
"""Partial configs laid over a scenario: the timing of a table (``reference_table``)."""
DEFAULT_SCENARIO = "four_robots"


def named_toml(name_or_path: str | Path, folder: Path, kind: str) -> Path | str:
    """A TOML file given by path, or by the name of one in ``folder``: the file, or (when there is
    no such file) one line saying so, naming the ``kind`` of file and the names ``folder`` has."""
    candidate = Path(name_or_path)
    if len(str(name_or_path)) > 255:
        return f"a {kind} name of {len(str(name_or_path))} characters: no file has a name that long"
    if candidate.suffix == ".toml" or candidate.parent != Path("."):
        return candidate if candidate.is_file() else f"{candidate}: no such {kind}"
    named = folder / f"{name_or_path}.toml"
    if named.is_file():
        return named
    known = ", ".join(sorted(p.stem for p in folder.glob("*.toml")))
    return f"unknown {kind} {str(name_or_path)!r}; known: {known}"
