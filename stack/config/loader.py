"""Load TOML configuration files into an :class:`ArenaConfig`.

A file may start with ``include = "other.toml"`` (or a list of files), paths
relative to the including file, or ``"shipped:arena.toml"`` for a file that ships
with the package (:mod:`stack.config.paths`), wherever the including file lives.
Included files load first, in order; the including file's tables then override
them key by key (arrays are replaced whole). Every leaf remembers the file that
set it, so an error names the file a user has to edit.
"""

from __future__ import annotations

import copy
import json
import tomllib
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from stack.config.checks import semantic_errors
from stack.config.moved import moved_keys
from stack.config.paths import (
    CONFIG_DIR,
    DEFAULT_SCENARIO,
    FAULTS_DIR,
    PROFILE_DIR,
    SCENARIO_DIR,
    named_toml,
    shipped_path,
)
from stack.config.schema import ArenaConfig

__all__ = ["CONFIG_DIR", "DEFAULT_SCENARIO", "SCENARIO_DIR", "ConfigError", "config_from_dict", "load_config"]

_DISCRIMINATOR_TAGS = {"circle", "rect", "polygon"}


class ConfigError(ValueError):
    """A configuration mistake; the message is one line naming file, key and expectation."""


def resolve_scenario(name_or_path: str | Path) -> Path:
    """Map a scenario name (``maze``) or a path to an existing file."""
    return named_toml(name_or_path, SCENARIO_DIR, "scenario", ConfigError)


def load_config(
    name_or_path: str | Path = DEFAULT_SCENARIO,
    profile: str | Path | None = None,
    faults: str | Path | None = None,
) -> ArenaConfig:
    """Load, merge and validate a config file (a scenario name or a path); ``profile`` (a name
    from ``configs/profiles/`` or a path) is laid over it key by key, as an include is, and
    then ``faults`` (a name from ``configs/faults/`` or a path: a ``[backend.twin.faults]`` table only)."""
    path = resolve_scenario(name_or_path)
    data, origins = _load_tree(path, chain=())
    if profile is not None:
        _overlay(data, origins, named_toml(profile, PROFILE_DIR, "profile", ConfigError))
    if faults is not None:
        fault_path = named_toml(faults, FAULTS_DIR, "fault profile", ConfigError)
        overlay = _overlay(data, origins, fault_path)
        _refuse_moved(overlay, {}, fault_path)
        others = sorted(_leaf_tables(overlay) - {FAULTS_TABLE})
        if others:
            only = f"a fault profile sets [{FAULTS_TABLE}] only"
            raise ConfigError(f"{fault_path}: {only}, not {', '.join(others)}")
    return _validate(data, origins, path)


FAULTS_TABLE = "backend.twin.faults"
"""The one table a fault profile sets (the twin's faults, :mod:`twin.settings`)."""


def _leaf_tables(tree: dict[str, Any]) -> set[str]:
    """The dotted name of the table that holds each leaf of ``tree``."""
    return {key.rpartition(".")[0] or key for key in _leaf_keys(tree)}


def _overlay(data: dict[str, Any], origins: dict[str, Path], path: Path) -> dict[str, Any]:
    overlay, overlay_origins = _load_tree(path, chain=())
    _merge(data, copy.deepcopy(overlay))
    origins.update(overlay_origins)
    return overlay


def config_from_dict(data: dict[str, Any], source: str = "<dict>") -> ArenaConfig:
    """Validate a plain tree (as TOML would give it) exactly like a file."""
    return _validate(data, {}, Path(source))


def _validate(data: dict[str, Any], origins: dict[str, Path], path: Path) -> ArenaConfig:
    _refuse_moved(data, origins, path)
    try:
        config = ArenaConfig.model_validate_json(json.dumps(data, default=str), strict=True)
    except ValidationError as exc:
        key, message = first_error(exc)
        raise ConfigError(f"{_origin(origins, key, path)}: {key}: {message}") from None
    problems = semantic_errors(config)
    if problems:
        key, message = problems[0]
        raise ConfigError(f"{_origin(origins, key, path)}: {key}: {message}")
    return config


def _refuse_moved(data: dict[str, Any], origins: dict[str, Path], path: Path) -> None:
    """An old key (:mod:`stack.config.moved`) fails with where it went, naming its file."""
    moved = moved_keys(data)
    if moved:
        key, message = moved[0]
        leaf = next((k for k in origins if k.startswith(f"{key}.")), key)  # a table: a key in it
        raise ConfigError(f"{_origin(origins, leaf, path)}: {key}: {message}")


def load_tree(path: Path) -> dict[str, Any]:
    """A TOML file with its includes merged, unvalidated (for files that are not configs but
    use the same includes, such as sweep specs)."""
    return _load_tree(path, chain=())[0]


def _load_tree(path: Path, chain: tuple[Path, ...]) -> tuple[dict[str, Any], dict[str, Path]]:
    path = path.resolve()
    if path in chain:
        raise ConfigError(f"{path}: include: the file includes itself through {chain[-1]}")
    try:
        raw = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        where = f" (included from {chain[-1]})" if chain else ""
        raise ConfigError(f"{path}: no such config file{where}") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: not UTF-8 text (byte {exc.start}): configs are TOML in UTF-8") from None
    except OSError as exc:
        where = f" (included from {chain[-1]})" if chain else ""
        raise ConfigError(f"{path}: cannot read it{where}: {exc.strerror}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from None

    includes = raw.pop("include", [])
    if isinstance(includes, str):
        includes = [includes]
    if not isinstance(includes, list) or not all(isinstance(i, str) for i in includes):
        raise ConfigError(f"{path}: include: expected a file name or a list of file names")

    merged: dict[str, Any] = {}
    origins: dict[str, Path] = {}
    for include in includes:
        sub, sub_origins = _load_tree(shipped_path(include) or path.parent / include, chain + (path,))
        _merge(merged, sub)
        origins.update(sub_origins)
    _merge(merged, raw)
    origins.update({key: path for key in _leaf_keys(raw)})
    return merged, origins


def _merge(base: dict[str, Any], override: dict[str, Any]) -> None:
    for key, value in override.items():
        if isinstance(value, dict) and isinstance(base.get(key), dict):
            _merge(base[key], value)
        else:
            base[key] = value


def _leaf_keys(tree: dict[str, Any], prefix: str = "") -> list[str]:
    keys = []
    for key, value in tree.items():
        dotted = f"{prefix}.{key}" if prefix else key
        if isinstance(value, dict):
            keys.extend(_leaf_keys(value, dotted))
        else:
            keys.append(dotted)
    return keys


def _origin(origins: dict[str, Path], key: str, default: Path) -> Path:
    """The file that set ``key`` or its nearest enclosing key."""
    probe = key
    while probe:
        if probe in origins:
            return origins[probe]
        cut = max(probe.rfind("."), probe.rfind("["))
        probe = probe[:cut] if cut > 0 else ""
    return default.resolve() if default.exists() else default


def first_error(exc: ValidationError) -> tuple[str, str]:
    """The dotted key of a validation error's first problem, and one line saying what is wrong."""
    first = exc.errors()[0]
    return _dotted(first["loc"]), _describe(first)


def _dotted(loc: tuple[Any, ...]) -> str:
    parts: list[str] = []
    previous_was_index = False
    for part in loc:
        if isinstance(part, int):
            parts.append(f"[{part}]")
            previous_was_index = True
            continue
        if previous_was_index and part in _DISCRIMINATOR_TAGS:
            previous_was_index = False
            continue
        parts.append(f".{part}" if parts else str(part))
        previous_was_index = False
    return "".join(parts)


def _describe(error: Any) -> str:
    kind = error["type"]
    if kind == "extra_forbidden":
        return "unknown key"
    if kind == "missing":
        return "required key is missing"
    if kind == "value_error":
        return str(error["ctx"]["error"])
    message = error["msg"]
    if "input" in error and kind not in ("union_tag_invalid",):
        message += f", got {error['input']!r}"
    return message
