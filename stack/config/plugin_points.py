"""The plug-in points the config's tables are assembled from, found without naming them.

Each plug-in point (the planners, the controllers, the safety filters, the backends) is a
registry (:class:`stack.registry.Registry`) whose module declares it, under the name of its
table in the config, as an entry point of :data:`GROUP` in ``pyproject.toml``::

    [project.entry-points."microbot_arena.plugin_points"]
    planner = "stack.planning.registry:PLANNERS"
    backend = "run.backends:BACKENDS"

The config sits below every part (the twin, the hardware and the runs layer import it, and
the stack may import neither), so it imports no registry and names no module of one: it
reads the package's own metadata the first time a config is checked, and each registry
says, per entry, the model of the entry's settings (:meth:`PluginPoint.settings_model`).
A new plug-in point is its registry and one line there; a new plug-in is its module and one
line in its registry.
"""

from __future__ import annotations

import functools
from importlib import metadata
from typing import TYPE_CHECKING, Protocol

if TYPE_CHECKING:
    from stack.config.base import PluginSettings

GROUP = "microbot_arena.plugin_points"
DISTRIBUTION = "microbot-arena"


class PluginPoint(Protocol):
    """What the config needs of a registry: its entries' names and their settings' models."""

    kind: str
    """What its entries are ("planner"), for messages."""

    def names(self) -> tuple[str, ...]: ...

    def __contains__(self, name: object) -> bool: ...

    def settings_model(self, name: str) -> type[PluginSettings] | None:
        """The model of the entry's own table, or None when it takes none."""
        ...


class PluginPointsMissing(RuntimeError):
    """The package's metadata is not there: it runs from a folder it was not installed from."""


@functools.cache
def plugin_points() -> dict[str, PluginPoint]:
    """Table name -> its plug-in point, every registry the package declares (loaded once)."""
    try:
        found = metadata.distribution(DISTRIBUTION).entry_points
    except metadata.PackageNotFoundError:
        raise PluginPointsMissing(
            f"{DISTRIBUTION} is not installed, so the config cannot find its plug-in points "
            "(the entry points of its metadata): install it (pip install -e .)"
        ) from None
    return {point.name: point.load() for point in found if point.group == GROUP}
