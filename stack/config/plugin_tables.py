"""The checks of the plug-in tables: a key that names a plug-in (``planner.planner``) names a
registered one, and each plug-in's table (``[planner.rrtstar]``, ``[backend.twin]``) holds
its settings, checked against the model its registry gives for it, with the dotted key of
the first mistake. A part's settings may also check themselves against the rest of the
config (a ``cross_checks(config)`` method yielding ``(dotted key, message)``).
"""

from __future__ import annotations

from collections.abc import Iterator

from pydantic import BaseModel, ValidationError

from stack.config.base import PluginTable, Selects
from stack.config.plugin_points import PluginPoint, plugin_points


def plugin_errors(config: BaseModel) -> Iterator[tuple[str, str]]:
    """Every mistake in the plug-in names and tables of ``config`` (an ArenaConfig)."""
    points = plugin_points()
    chosen = dict(_chosen(config, points))
    for key, (point, name) in chosen.items():
        if name not in point:
            known = ", ".join(repr(n) for n in point.names())
            yield key, f"unknown {point.kind} {name!r}: expected one of {known}"
    for table, point in points.items():
        section = getattr(config, table, None)
        if not isinstance(section, PluginTable):
            continue
        yield from _tables(table, section, point)
        given = set(section.sections()) & set(point.names())
        named = {name for p, name in chosen.values() if p is point and name in point}
        checked = given | named if named else set(point.names())
        for name in sorted(checked):
            model = point.settings_model(name)
            cross = getattr(model, "cross_checks", None)
            if model is not None and cross is not None and not _invalid(model, section, name):
                yield from cross(section.settings(model, name), config)


def selector_keys(config_model: type[BaseModel]) -> dict[str, str]:
    """Dotted key -> the plug-in point whose entry it names (``{"planner.planner": "planner"}``),
    read from the schema's fields (:class:`~stack.config.base.Selects`)."""
    keys = {}
    for table, field in config_model.model_fields.items():
        model = field.annotation
        if not (isinstance(model, type) and issubclass(model, BaseModel)):
            continue
        for name, inner in model.model_fields.items():
            for item in inner.metadata:
                if isinstance(item, Selects):
                    keys[f"{table}.{name}"] = item.point
    return keys


Chosen = tuple[PluginPoint, str]
"""A plug-in point and the name of the entry a key chooses from it."""


def _chosen(config: BaseModel, points: dict[str, PluginPoint]) -> Iterator[tuple[str, Chosen]]:
    for key, point in selector_keys(type(config)).items():
        table, name = key.split(".")
        if point in points:
            yield key, (points[point], getattr(getattr(config, table), name))


def _tables(table: str, section: PluginTable, point: PluginPoint) -> Iterator[tuple[str, str]]:
    for name in section.sections():
        key = f"{table}.{name}"
        if name not in point:
            known = ", ".join(f"[{table}.{n}]" for n in point.names())
            yield key, f"unknown key: not a setting of [{table}], nor a {point.kind}'s table ({known})"
            continue
        model = point.settings_model(name)
        if model is None:
            yield key, f"the {point.kind} {name!r} takes no settings"
            continue
        problem = _invalid(model, section, name)
        if problem is not None:
            where, message = problem
            yield f"{key}.{where}" if where else key, message


def _invalid(model: type[BaseModel], section: PluginTable, name: str) -> tuple[str, str] | None:
    try:
        section.settings(model, name)  # type: ignore[type-var]
    except ValidationError as exc:
        error = exc.errors()[0]
        message = str(error["ctx"]["error"]) if error["type"] == "value_error" else error["msg"]
        return ".".join(str(p) for p in error["loc"]), message
    return None
