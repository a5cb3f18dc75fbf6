"""Where the project's configs live, and the default scenario (no heavy imports: the CLI's
parsers use these before any config is loaded)."""

from pathlib import Path

CONFIG_DIR = Path(__file__).resolve().parents[2] / "configs"
"""The project's own configs/ folder."""
SCENARIO_DIR = CONFIG_DIR / "scenarios"
DEFAULT_SCENARIO = "four_robots"
