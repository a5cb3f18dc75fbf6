"""A lab job's scenario and fault profile: a shipped one's name, or a scenario uploaded with
the job as TOML text, parsed and validated in memory. Never a path on the server: a name is
looked up among the shipped files alone, and nothing a submission gives is opened as a file.

An uploaded scenario sets its ``[scenario]`` table and nothing else: its name and
description, its robots' starts and goals (or an antipodal swap), its obstacles. The rest of
the config (the table, the robots' geometry and wheel limits, the camera, the radio, timing,
control and safety) is the server's, the shipped base config with the server's profile laid
over it, because it describes the lab's hardware and holds its limits: a program's author
may not raise ``robot.max_wheel_rpm`` past what the lab's motors are run at, shrink the
safety filter's margins or change the camera the lab calibrated. An ``include`` is not
followed (it would name a file on the server); the server's own base stands in for it.

Errors name what was wrong in the submission's terms, never a server path or a file's
content.
"""

from __future__ import annotations

import re
import reprlib
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from stack.config.paths import CONFIG_DIR, FAULTS_DIR, SCENARIO_DIR

if TYPE_CHECKING:
    from stack.config.schema import ArenaConfig

MAX_SCENARIO_BYTES = 64 * 1024
"""An uploaded scenario's TOML text, at most [bytes] (the largest shipped one is ~3 KiB)."""
UPLOADED = "the uploaded scenario"
"""How errors name an uploaded scenario."""
_NAME = re.compile(r"^[A-Za-z0-9_-]{1,64}$")
_cut = reprlib.Repr()
_cut.maxstring, _cut.maxother = 60, 60
_short = _cut.repr


class ScenarioRefused(ValueError):
    """A submission's scenario or fault profile cannot be used; the message says why."""


class ScenarioTooBig(ScenarioRefused):
    """An uploaded scenario past :data:`MAX_SCENARIO_BYTES`."""


@dataclass(frozen=True)
class JobScenario:
    name: str
    """A shipped scenario's name, or the uploaded one's ``[scenario] name``."""
    toml: str | None = None
    """The uploaded scenario's TOML text; None for a shipped one."""

    def config(self, *, profile: str | None = None, faults: str | None = None) -> ArenaConfig:
        """The job's config: the shipped scenario, or the server's base with the uploaded
        ``[scenario]`` over it; then the server's ``profile`` and the job's ``faults``
        (a shipped fault profile's name)."""
        from stack.config import ConfigError, config_from_dict, load_config

        faults_path = (
            None
            if faults is None
            else FAULTS_DIR / f"{shipped_name(faults, FAULTS_DIR, 'fault profile')}.toml"
        )
        try:
            if self.toml is None:
                path = SCENARIO_DIR / f"{shipped_name(self.name, SCENARIO_DIR, 'scenario')}.toml"
                return load_config(path, profile=profile, faults=faults_path)
            base = load_config(CONFIG_DIR / "arena.toml", profile=profile, faults=faults_path)
            tree = base.model_dump(mode="json")
            tree["scenario"] = _scenario_table(self.toml)
            return config_from_dict(tree, UPLOADED)
        except ConfigError as exc:
            raise ScenarioRefused(_without_paths(str(exc))) from None


def from_submission(name: Any, toml: Any) -> JobScenario:
    """The scenario a submission asks for: ``scenario`` (a shipped name) or ``scenario_toml``
    (its own TOML text), one of the two. Checked as far as it can be without the server's
    settings (:meth:`JobScenario.config` checks the rest)."""
    if toml is not None:
        if name is not None:
            raise ScenarioRefused("give scenario (a shipped scenario's name) or scenario_toml, not both")
        if not isinstance(toml, str):
            raise ScenarioRefused("scenario_toml: a scenario's TOML text")
        table = _scenario_table(toml)
        given = table.get("name", "uploaded")
        return JobScenario(given if isinstance(given, str) else "uploaded", toml)
    if not isinstance(name, str):
        raise ScenarioRefused(
            f"scenario: a shipped scenario's name ({', '.join(shipped(SCENARIO_DIR))}), "
            "or scenario_toml: a scenario's TOML text"
        )
    return JobScenario(shipped_name(name, SCENARIO_DIR, "scenario"))


def shipped(folder: Path) -> list[str]:
    """The names of the shipped files of a kind (``arena configs`` lists them)."""
    return sorted(path.stem for path in folder.glob("*.toml"))


def shipped_name(name: Any, folder: Path, kind: str) -> str:
    """``name`` if it names a shipped file of ``folder``; else why not, with the names there."""
    known = shipped(folder)
    if isinstance(name, str) and _NAME.match(name) and name in known:
        return name
    given = _short(name)
    if isinstance(name, str) and ("/" in name or name.endswith(".toml")):
        own = "; send a scenario of your own as its TOML text (scenario_toml)" if kind == "scenario" else ""
        raise ScenarioRefused(
            f"{kind} {given}: a shipped {kind}'s name ({', '.join(known)}), not a path{own}"
        )
    raise ScenarioRefused(f"unknown {kind} {given}; the shipped ones: {', '.join(known)}")


def _scenario_table(text: str) -> dict[str, Any]:
    """The uploaded text's ``[scenario]`` table; refused if it is too long, not TOML, or
    sets anything else."""
    size = len(text.encode("utf-8", errors="replace"))
    if size > MAX_SCENARIO_BYTES:
        raise ScenarioTooBig(
            f"{UPLOADED} is {size:,} bytes: a lab server takes at most {MAX_SCENARIO_BYTES:,}"
        )
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioRefused(f"{UPLOADED}: not valid TOML: {exc}") from None
    others = sorted(set(raw) - {"scenario", "include"})
    if others:
        tables = ", ".join(f"[{key}]" for key in others)
        raise ScenarioRefused(
            f"{UPLOADED} sets {tables}: a scenario sent to the lab sets its [scenario] table only "
            "(the table, the robots, the camera, the radio, control and safety are the lab server's)"
        )
    table = raw.get("scenario")
    if not isinstance(table, dict):
        raise ScenarioRefused(f"{UPLOADED} has no [scenario] table (its robots, goals and obstacles)")
    return table


def _without_paths(message: str) -> str:
    """A config error with the shipped folder's place on this machine left out."""
    for folder in {str(CONFIG_DIR), str(CONFIG_DIR.resolve())}:
        message = message.replace(folder + "/", "shipped:")
    return message
