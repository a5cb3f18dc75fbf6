"""The console's shape: the session is the mission's lifecycle only, and the page is native ES
modules of one job each, loaded from one entry with nothing left unreached."""

from __future__ import annotations

import re
from pathlib import Path

CONSOLE = Path(__file__).parents[3] / "arena" / "console"
STATIC = CONSOLE / "static"
IMPORT = re.compile(r'^import \{[^}]*\} from "\./([\w-]+\.js)";$', re.MULTILINE)


def lines(path: Path) -> int:
    return len(path.read_text().splitlines())


def test_the_session_is_at_most_300_lines_and_no_page_module_over_400():
    assert lines(CONSOLE / "session.py") <= 300
    sizes = {path.name: lines(path) for path in STATIC.glob("*.js")}
    assert len(sizes) >= 8 and max(sizes.values()) <= 400, sizes


def test_the_page_loads_one_module_that_reaches_every_other_and_no_import_is_missing():
    scripts = re.findall(r"<script[^>]*>", (STATIC / "index.html").read_text())
    assert scripts == ['<script type="module" src="/static/main.js">']
    reached, todo = set(), ["main.js"]
    while todo:
        name = todo.pop()
        assert (STATIC / name).is_file(), f"{name} is imported and missing"
        if name not in reached:
            reached.add(name)
            todo += IMPORT.findall((STATIC / name).read_text())
    assert reached == {path.name for path in STATIC.glob("*.js")}
