"""Registries of plug-ins, keyed by the names configs and the command line use.

Each plug-in point (planners, controllers, safety filters, backends) has one
registry. An entry is a name and the ``"module:attribute"`` path of what it
builds; the module is imported the first time the entry is used. Configs and
the CLI check names against a registry without importing any entry, so
``arena --help`` and loading a config stay cheap while an entry may pull in
compiled code (numba), the twin or the hardware drivers.

Adding a plug-in is one new module and one line in its registry. A plug-in
with settings of its own declares their model (a
:class:`~stack.config.base.PluginSettings`) in its module and names it in its
registry line (``Entry("module:attribute", settings="Model")``), or, a class,
as its ``settings_model``; its table in the config (``[planner.rrtstar]``,
``[control.pid]``) is checked against it. Each registry is a plug-in point the
config finds through the package's metadata (:mod:`stack.config.plugin_points`).
"""

from __future__ import annotations

import importlib
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Any, Generic, TypeVar, cast

T = TypeVar("T")


@dataclass(frozen=True)
class Entry:
    """A registry line with more than the path: the model of the entry's own settings."""

    path: str
    """``"module:attribute"`` of what the entry builds."""
    settings: str | None = None
    """Its settings' model: a name in the entry's module, or ``"module:Model"`` where the
    entry's module is heavy to import (the twin's backend, with pymunk)."""


class UnknownEntry(ValueError):
    """A name that is not in the registry; the message lists the names that are."""


class Registry(Generic[T]):
    def __init__(self, kind: str, entries: Mapping[str, str | Entry] | None = None) -> None:
        """``kind`` names what the entries are ("planner"), for messages."""
        self.kind = kind
        self._paths: dict[str, str] = {}
        self._settings: dict[str, str] = {}
        self._loaded: dict[str, T] = {}
        for name, entry in (entries or {}).items():
            if isinstance(entry, Entry):
                self.add(name, entry.path, settings=entry.settings)
            else:
                self.add(name, entry)

    def add(self, name: str, path: str, *, settings: str | None = None, replace: bool = False) -> None:
        """Register ``name`` for the object at ``"module:attribute"``, with the model of its
        settings (:attr:`Entry.settings`); a name is taken once, unless ``replace`` (a worker
        process taking its parent's entries)."""
        if name in self._paths and not replace:
            raise ValueError(f"{self.kind} {name!r} is registered already (as {self._paths[name]})")
        module, _, attribute = path.partition(":")
        if not module or not attribute:
            raise ValueError(f"{self.kind} {name!r}: expected 'module:attribute', got {path!r}")
        if self._paths.get(name) != path:
            self._loaded.pop(name, None)
        self._paths[name] = path
        if settings is None:
            self._settings.pop(name, None)
        else:
            self._settings[name] = settings if ":" in settings else f"{module}:{settings}"

    def names(self) -> tuple[str, ...]:
        return tuple(sorted(self._paths))

    def __contains__(self, name: object) -> bool:
        return name in self._paths

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())

    def path(self, name: str) -> str:
        """The ``"module:attribute"`` an entry was registered with (nothing is imported)."""
        self.check(name)
        return self._paths[name]

    def check(self, name: str) -> None:
        """Raise :class:`UnknownEntry` unless ``name`` is registered."""
        if name not in self._paths:
            known = ", ".join(repr(n) for n in self.names())
            raise UnknownEntry(f"unknown {self.kind} {name!r}: expected one of {known}")

    def settings_model(self, name: str) -> Any:
        """The model of the entry's own settings (a :class:`~stack.config.base.PluginSettings`),
        or None when it takes none: the one its registry line names, imported alone, or else
        the entry's ``settings_model``, which imports the entry; so a plug-in whose settings a
        config gives keeps its module cheap to import (compiled code imported where it is
        built)."""
        self.check(name)
        if name in self._settings:
            module, _, attribute = self._settings[name].partition(":")
            return getattr(importlib.import_module(module), attribute)
        return getattr(self.load(name), "settings_model", None)

    def load(self, name: str) -> T:
        """The registered object (a class or a function), imported on first use."""
        self.check(name)
        if name not in self._loaded:
            module, _, attribute = self._paths[name].partition(":")
            self._loaded[name] = cast(T, getattr(importlib.import_module(module), attribute))
        return self._loaded[name]
