"""``arena configs``: the configs that ship with microbot-arena, and copies of them to edit.

``arena configs`` lists every shipped file (its kind, the name commands take, its first
comment line); ``arena configs show NAME`` prints one; ``arena configs copy NAME FILE``
writes a copy whose includes name the shipped files (``include = "shipped:arena.toml"``), so
that the copy loads from wherever it is put. A name is what the commands take (``maze``,
``reference_table``, ``controllers``), or a path inside the shipped folder
(``scenarios/maze.toml``) where two kinds share a name.
"""

from __future__ import annotations

import argparse
import json
import re
import tomllib
from dataclasses import asdict, dataclass
from pathlib import Path

from arena.errors import UsageError
from stack.config.paths import CONFIG_DIR, KINDS, SHIPPED_PREFIX

BASE = "arena.toml"
"""The base config every shipped scenario includes."""


@dataclass(frozen=True)
class Shipped:
    kind: str
    name: str
    path: str
    """Inside the shipped folder, as ``shipped:`` names it."""
    about: str
    """The file's first comment line."""


def configure(configs: argparse.ArgumentParser) -> None:
    verbs = configs.add_subparsers(dest="verb", metavar="VERB")
    listing = verbs.add_parser("list", help="every shipped config (the default)")
    listing.add_argument("--json", action="store_true", help="one JSON array")
    show = verbs.add_parser("show", help="print a shipped config")
    show.add_argument("name", help="a name (maze, reference_table, controllers) or scenarios/maze.toml")
    copy = verbs.add_parser("copy", help="copy a shipped config to edit; its includes keep working")
    copy.add_argument("name", help="a name (maze, reference_table, controllers) or scenarios/maze.toml")
    copy.add_argument("out", type=Path, help="the new file (.toml)")
    copy.add_argument("--force", action="store_true", help="write over an existing file")
    configs.set_defaults(handler=run, verb="list", json=False)


def run(args: argparse.Namespace) -> int:
    if args.verb == "list":
        entries = shipped()
        if args.json:
            print(json.dumps([asdict(e) for e in entries]))
        else:
            width = max(len(e.name) for e in entries)
            for entry in entries:
                print(f"{entry.kind:<14} {entry.name:<{width}}  {entry.about}")
        return 0
    path = find(args.name)
    if args.verb == "show":
        print(path.read_text(encoding="utf-8"), end="")
        return 0
    if args.out.suffix != ".toml":
        raise UsageError(f"{args.out}: a config's name ends in .toml")
    if args.out.exists() and not args.force:
        raise UsageError(f"{args.out} exists: --force writes over it")
    if not args.out.parent.is_dir():
        raise UsageError(f"{args.out.parent}: no such folder")
    args.out.write_text(portable_copy(path), encoding="utf-8")
    print(f"wrote {args.out} (a copy of shipped:{path.relative_to(CONFIG_DIR).as_posix()})")
    return 0


def shipped() -> list[Shipped]:
    """Every shipped file: the base config, then each kind's files by name."""
    entries = [Shipped("base", BASE.removesuffix(".toml"), BASE, _about(CONFIG_DIR / BASE))]
    for kind, folder in KINDS.items():
        for path in sorted(folder.glob("*.toml")):
            entries.append(Shipped(kind, path.stem, path.relative_to(CONFIG_DIR).as_posix(), _about(path)))
    return entries


def find(name: str) -> Path:
    """The shipped file a name means; one line naming the candidates when it is unknown or
    when two kinds share it."""
    inside = name.removeprefix(SHIPPED_PREFIX)
    if "/" in inside or inside.endswith(".toml"):
        path = CONFIG_DIR / (inside if inside.endswith(".toml") else f"{inside}.toml")
        if not path.is_file():
            raise UsageError(f"no shipped config {inside!r} (`arena configs` lists them)")
        return path
    matches = [CONFIG_DIR / e.path for e in shipped() if e.name == inside]
    if not matches:
        raise UsageError(f"no shipped config named {inside!r} (`arena configs` lists them)")
    if len(matches) > 1:
        paths = " or ".join(m.relative_to(CONFIG_DIR).as_posix() for m in matches)
        raise UsageError(f"{inside!r} names more than one shipped config: say {paths}")
    return matches[0]


_INCLUDE_LINE = re.compile(r"^include\s*=.*$", re.MULTILINE)


def portable_copy(path: Path) -> str:
    """``path``'s text with each relative include replaced by its ``shipped:`` name."""
    text = path.read_text(encoding="utf-8")
    includes = _includes(text)
    match = _INCLUDE_LINE.search(text)
    if not includes or match is None:
        return text
    line = match.group(0)
    for include in includes:
        if include.startswith(SHIPPED_PREFIX):
            continue
        target = (path.parent / include).resolve().relative_to(CONFIG_DIR.resolve()).as_posix()
        line = line.replace(json.dumps(include), json.dumps(SHIPPED_PREFIX + target))
    copied = text[: match.start()] + line + text[match.end() :]
    left = [i for i in _includes(copied) if not i.startswith(SHIPPED_PREFIX)]
    if left:
        raise UsageError(f"{path}: cannot rewrite its includes {left} (write them on one line)")
    return copied


def _includes(text: str) -> list[str]:
    includes = tomllib.loads(text).get("include", [])
    return [includes] if isinstance(includes, str) else list(includes)


def _about(path: Path) -> str:
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.startswith("#"):
            return line.lstrip("# ").strip()
        if line.strip():
            break
    return ""
