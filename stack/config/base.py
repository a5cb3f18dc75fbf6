"""What every model of the config tree is built from: strict frozen models, the value types
they share, a plug-in's settings and the tables that hold them.

The stack's models (:mod:`stack.config.schema`), the twin's (``twin/settings.py``), the
hardware's (``hardware/settings.py``) and each plug-in's own build on these, so that every
table of a config refuses an unknown key and a silent coercion alike.
"""

from __future__ import annotations

import json
from typing import Annotated, Any, TypeVar

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, ValidationError, model_validator
from pydantic_core import InitErrorDetails

Positive = Annotated[float, Field(gt=0)]
NonNegative = Annotated[float, Field(ge=0)]
Probability = Annotated[float, Field(ge=0, le=1)]
Point = tuple[float, float]
S = TypeVar("S", bound="PluginSettings")


class ConfigModel(BaseModel):
    """Base: frozen, unknown keys refused, no silent type coercion."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)


class PluginSettings(ConfigModel):
    """Base of a part's own settings (``[control.pid]``, ``[planner.rrtstar]``,
    ``[backend.twin]``): the part declares its model beside its code and names it to its
    registry (a class's ``settings_model``, or its registry line), and the config checks the
    part's table against it (:mod:`stack.config.plugin_tables`)."""


class PluginTable(ConfigModel):
    """A table whose sub-tables, each named after an entry of one plug-in point (a registry
    of :mod:`stack.config.plugin_points`), are that part's settings. The schema knows no
    part: :mod:`stack.config.checks` validates each sub-table against the model its part
    registered; a key that is not a table is refused here already."""

    model_config = ConfigDict(extra="allow", frozen=True, strict=True, allow_inf_nan=False)

    @model_validator(mode="after")
    def _only_tables_beyond_the_fields(self) -> PluginTable:
        """A key beyond the fields that is not a table is refused as in every table."""
        unknown = [
            InitErrorDetails(type="extra_forbidden", loc=(name,), input=value)
            for name, value in (self.model_extra or {}).items()
            if not isinstance(value, dict | PluginSettings)
        ]
        if unknown:
            raise ValidationError.from_exception_data(type(self).__name__, unknown)
        return self

    def settings(self, model: type[S], name: str) -> S:
        """The settings of the part ``name``: its table, over ``model``'s defaults. The table
        is validated as the loader validates a file (as JSON, strictly: an array is a tuple,
        a string is never a number)."""
        section = (self.model_extra or {}).get(name, {})
        if isinstance(section, model):
            return section
        return model.model_validate_json(json.dumps(section, default=_plain))

    def sections(self) -> dict[str, object]:
        """The parts' tables the config gave, by name (unchecked)."""
        return dict(self.model_extra or {})


def _plain(value: Any) -> Any:
    """A part's settings model kept whole in a table (``model_copy(update=...)``), as JSON."""
    if isinstance(value, BaseModel):
        return value.model_dump(mode="json")
    raise TypeError(f"not a config value: {value!r}")


class Selects:
    """Field metadata: the value names an entry of the plug-in point registered as ``point``
    (``planner.planner`` names a planner); the config checks the name against that registry
    without importing the entry."""

    def __init__(self, point: str) -> None:
        self.point = point

    def __repr__(self) -> str:
        return f"Selects({self.point!r})"


def _ordered(span: tuple[float, float]) -> tuple[float, float]:
    if span[0] > span[1]:
        raise ValueError(f"a range [low, high] with low {span[0]} above high {span[1]}")
    return span


def at_most(limit: float) -> AfterValidator:
    """A span's check that its high end is at most ``limit``."""

    def check(span: tuple[float, float]) -> tuple[float, float]:
        if span[1] > limit:
            raise ValueError(f"a range [low, high] with high {span[1]} above {limit}")
        return span

    return AfterValidator(check)


Span = Annotated[tuple[NonNegative, NonNegative], AfterValidator(_ordered)]
"""[low, high]: each episode draws a value uniformly in it."""
