"""The config reference (``docs/reference/config.md``), generated from the config's models so
that it cannot drift from them: every table and key, its type, default, allowed range and
docstring.

``python -m arena.config_reference > docs/reference/config.md`` writes it again; a test
checks that the file matches the models.
"""

from __future__ import annotations

import ast
import functools
import inspect
import re
import sys
import types
from collections.abc import Iterator
from typing import Any, Literal, Union, get_args, get_origin

import annotated_types
from pydantic import BaseModel
from pydantic.fields import FieldInfo

from stack.config import schema
from stack.config.plugin_points import plugin_points
from stack.config.plugin_tables import selector_keys

HEADER = """\
# Config reference

Every table and key a config file may hold, generated from the models
(`python -m arena.config_reference`), so it always says what the loader accepts:
the stack's own tables (`stack/config/`), and each part's table after the table
of its plug-in point (`[planner.rrtstar]`, `[backend.twin]`), from the model the
part declares beside its code. Values are SI (metres, radians, seconds) unless a key's
name says otherwise (`*_deg`, `*_px`, `*_rpm`). A key not set keeps its default; a
key the table does not list is refused, with the file and the dotted key named.
"How a config file is built" is in [Configuration](../configuration.md).
"""


def reference() -> str:
    """The whole reference as Markdown."""
    parts = [HEADER]
    for path, model, how in sections(schema.ArenaConfig):
        parts.append(section(path, model, how, docs_of(model)))
        for name, plugin in plugin_settings(path):
            parts.append(section(f"{path}.{name}", plugin, "table", docs_of(plugin)))
            for inner, nested, inner_how in sections(plugin, f"{path}.{name}."):
                parts.append(section(inner, nested, inner_how, docs_of(nested)))
    return "\n".join(parts)


def docs_of(model: type[BaseModel]) -> dict[tuple[str, str], str]:
    """The attribute docstrings of the module that defines ``model``."""
    return _module_docs(model.__module__)


@functools.cache
def _module_docs(name: str) -> dict[tuple[str, str], str]:
    return attribute_docs(sys.modules[name])


def plugin_settings(table: str) -> Iterator[tuple[str, type[BaseModel]]]:
    """(registry name, settings model) of every plug-in of ``table`` that has settings."""
    point = plugin_points().get(table)
    if point is None:
        return
    for name in point.names():
        model = point.settings_model(name)
        if model is not None:
            yield name, model


def sections(model: type[BaseModel], prefix: str = "") -> Iterator[tuple[str, type[BaseModel], str]]:
    """(dotted table name, its model, "table" or "array") for every table under ``model``."""
    for name, field in model.model_fields.items():
        path = f"{prefix}{name}"
        for nested, how in _models_in(field.annotation):
            yield path, nested, how
            yield from sections(nested, f"{path}.")


def _models_in(annotation: Any) -> Iterator[tuple[type[BaseModel], str]]:
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        yield annotation, "table"
    elif get_origin(annotation) is list:
        (item,) = get_args(annotation)
        for member in _members(item):
            if isinstance(member, type) and issubclass(member, BaseModel):
                yield member, "array"


def _members(annotation: Any) -> tuple[Any, ...]:
    """The alternatives of a union (through ``Annotated``), or the annotation alone."""
    while get_origin(annotation) is not None and hasattr(annotation, "__metadata__"):
        annotation = get_args(annotation)[0]
    if get_origin(annotation) in (Union, types.UnionType):
        return get_args(annotation)
    return (annotation,)


def section(path: str, model: type[BaseModel], how: str, docs: dict[tuple[str, str], str]) -> str:
    fields = model.model_fields
    kind = fields.get("kind")
    tag = ""
    if how == "array" and kind is not None and get_origin(kind.annotation) is Literal:
        tag = f' with `kind = "{get_args(kind.annotation)[0]}"`'
    title = f"[[{path}]]" if how == "array" else f"[{path}]"
    lines = [f"## `{title}`{tag}", ""]
    about = _clean(inspect.getdoc(model) or "") if model.__doc__ else ""
    if about and not about.startswith(("Base:", "A base")):
        lines += [about, ""]
    lines += ["| key | type | default | allowed | what it is |", "| --- | --- | --- | --- | --- |"]
    for name, field in fields.items():
        if any(True for _ in _models_in(field.annotation)):
            continue  # a table of its own
        doc = _cell(docs.get((model.__name__, name), ""))
        default = "required" if field.is_required() else _default(field.default)
        limits = allowed(field, f"{path}.{name}")
        lines.append(f"| `{name}` | {type_text(field.annotation)} | {default} | {limits} | {doc} |")
    return "\n".join(lines) + "\n"


def type_text(annotation: Any) -> str:
    """A TOML reader's name for the type of a value."""
    origin, args = get_origin(annotation), get_args(annotation)
    if hasattr(annotation, "__metadata__"):
        return type_text(args[0])
    if origin in (Union, types.UnionType):
        shown = [type_text(a) for a in args if a is not type(None)]
        return " or ".join(shown)
    if origin is Literal:
        return "one of " + ", ".join(f'`"{a}"`' for a in args)
    if origin is tuple:
        if len(args) == 2 and args[1] is Ellipsis:
            return f"array of {type_text(args[0])}"
        return "[" + ", ".join(type_text(a) for a in args) + "]"
    if origin is list:
        return f"array of {type_text(args[0])}"
    if origin is dict:
        return f"table of {type_text(args[1])}"
    names = {float: "number", int: "integer", bool: "boolean", str: "string"}
    return names.get(annotation, getattr(annotation, "__name__", str(annotation)))


def allowed(field: FieldInfo, key: str) -> str:
    """The value's range, from the field's constraints, and the registry its name must be in."""
    bounds = []
    selected = selector_keys(schema.ArenaConfig).get(key)
    registry = None if selected is None else plugin_points().get(selected)
    for item in [*field.metadata, *_inner_metadata(field.annotation)]:
        for attribute, sign in (("gt", ">"), ("ge", "≥"), ("lt", "<"), ("le", "≤")):
            value = getattr(item, attribute, None)
            if isinstance(item, annotated_types.BaseMetadata) and value is not None:
                bounds.append(f"{sign} {_number(value)}")
        if isinstance(item, annotated_types.MinLen):
            bounds.append(f"at least {item.min_length} items")
    if registry is not None:
        bounds.append(f"a {registry.kind}: " + ", ".join(f"`{n}`" for n in registry.names()))
    return ", ".join(dict.fromkeys(bounds))


def _inner_metadata(annotation: Any) -> list[Any]:
    """Constraints inside the annotation (``Annotated[float, Field(gt=0)] | None``), and those
    of a tuple's members (``tuple[Positive, Positive]``)."""
    found: list[Any] = []
    for member in (*_members(annotation), *get_args(annotation)):
        if hasattr(member, "__metadata__"):
            for item in member.__metadata__:
                found += getattr(item, "metadata", [item])
    return found


def _default(value: Any) -> str:
    if value is None:
        return "not set"
    if isinstance(value, bool):
        return f"`{str(value).lower()}`"
    if isinstance(value, str):
        return f'`"{value}"`'
    if isinstance(value, float | int):
        return f"`{_number(value)}`"
    if isinstance(value, tuple | list):
        return "`[" + ", ".join(_default(v).strip("`") for v in value) + "]`"
    if isinstance(value, dict):
        return "`{}`" if not value else f"`{value}`"
    return f"`{value}`"


def _number(value: float) -> str:
    if isinstance(value, int):
        return f"{value:_}" if abs(value) >= 1_000_000 else str(value)
    text = f"{value:.6g}"
    return text if any(c in text for c in ".en") else f"{text}.0"


def attribute_docs(module: types.ModuleType) -> dict[tuple[str, str], str]:
    """(class, attribute) -> the docstring written under the attribute in ``module``'s source."""
    tree = ast.parse(inspect.getsource(module))
    docs = {}
    for node in tree.body:
        if not isinstance(node, ast.ClassDef):
            continue
        for statement, following in zip(node.body, node.body[1:], strict=False):
            if (
                isinstance(statement, ast.AnnAssign)
                and isinstance(statement.target, ast.Name)
                and isinstance(following, ast.Expr)
                and isinstance(following.value, ast.Constant)
                and isinstance(following.value.value, str)
            ):
                docs[(node.name, statement.target.id)] = following.value.value
    return docs


def _clean(text: str) -> str:
    """reST literals as Markdown ones, roles as their text, one paragraph on one line."""
    text = re.sub(r":\w+:`~?([^`]+)`", r"`\1`", text)
    text = text.replace("``", "`")
    return " ".join(text.split())


def _cell(text: str) -> str:
    """A table cell: pipes and square brackets (units: [m], [s]) escaped, so that neither
    ends the cell nor reads as a link."""
    return _clean(text).replace("|", "\\|").replace("[", "\\[").replace("]", "\\]")


if __name__ == "__main__":
    sys.stdout.write(reference())
