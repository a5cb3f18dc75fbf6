"""The page reads the console's messages by name: every name it reads is a field of a model the
console sends (a field renamed on one side only would blank a part of the page)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from arena.console.outbound import OUTBOUND, Hello, HoldKind, Lost, Reply, RobotRow, Route, State, Tree

STATIC = Path(__file__).parents[3] / "arena" / "console" / "static"
PAGE = "\n".join(path.read_text() for path in sorted(STATIC.glob("*.js")))
"""Every module of the page."""

READERS = {
    "hello": Hello,
    "h": Hello,
    "state": State,
    "robot": RobotRow,
    "lost": Lost,
    "route": Route,
    "tree": Tree,
    "reply": Reply,
    "kind": HoldKind,
}
"""The page's names for the messages (``setUp(hello)``, ``for (const robot of state.robots)``)."""


def names_read(variable: str) -> set[str]:
    return set(re.findall(rf"\b{variable}\.([a-z_]+)\b", PAGE))


@pytest.mark.parametrize("variable", sorted(READERS))
def test_every_field_the_page_reads_is_one_the_console_sends(variable):
    model = READERS[variable]
    read = names_read(variable)
    assert read, f"the page reads nothing off {variable!r}: a stale name in this test"
    assert read <= set(model.model_fields), f"{variable}: {sorted(read - set(model.model_fields))}"


def test_every_name_read_off_a_message_is_a_field_of_some_message():
    fields = set().union(*(m.model_fields for m in OUTBOUND))
    read = names_read("message")
    assert read and read <= fields, sorted(read - fields)


def test_every_type_the_page_handles_is_one_the_console_sends():
    handled = set(re.findall(r'case "([a-z_]+)":', PAGE))
    sent = {m.model_fields["type"].default for m in OUTBOUND}
    assert handled == sent, handled ^ sent
