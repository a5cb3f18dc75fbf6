"""``arena configs``: what ships is listed, shown and copied; a copy loads from anywhere."""

from __future__ import annotations

import json
import tomllib
from importlib import metadata

import pytest

from arena.cli import main
from stack.config import load_config
from stack.config.paths import CONFIG_DIR, SHIPPED_PREFIX


def test_the_list_names_every_shipped_file_with_its_kind(capsys):
    assert main(["configs", "list", "--json"]) == 0
    listed = json.loads(capsys.readouterr().out)
    on_disk = {p.relative_to(CONFIG_DIR).as_posix() for p in CONFIG_DIR.rglob("*.toml")}
    assert {e["path"] for e in listed} == on_disk
    kinds = {(e["kind"], e["name"]) for e in listed}
    assert {("base", "arena"), ("scenario", "maze"), ("profile", "reference_table")} <= kinds
    assert {("fault profile", "harsh"), ("sweep spec", "controllers")} <= kinds
    maze = next(e for e in listed if e["name"] == "maze")
    assert maze["about"].startswith("The reference study's maze")


def test_the_plain_command_lists_them_as_lines(capsys):
    assert main(["configs"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert any(line.split()[:2] == ["scenario", "four_robots"] for line in lines)


def test_show_prints_the_file(capsys):
    assert main(["configs", "show", "reference_table"]) == 0
    assert capsys.readouterr().out == (CONFIG_DIR / "profiles" / "reference_table.toml").read_text()


@pytest.mark.parametrize(
    ("name", "message"),
    [
        ("scenarios", None),  # the sweep spec of that name: one match
        ("nowhere", "no shipped config named 'nowhere'"),
        ("scenarios/nowhere.toml", "no shipped config 'scenarios/nowhere.toml'"),
    ],
)
def test_names_resolve_or_say_why_not(name, message, capsys):
    code = main(["configs", "show", name])
    err = capsys.readouterr().err
    if message is None:
        assert code == 0
    else:
        assert code == 2 and message in err and "arena configs" in err


def test_a_name_two_kinds_share_asks_for_the_path(monkeypatch, capsys, tmp_path):
    from arena.commands import configs

    shared = tmp_path / "configs"
    for folder in ("scenarios", "sweeps"):
        (shared / folder).mkdir(parents=True)
        (shared / folder / "twice.toml").write_text("# twice\n")
    (shared / "arena.toml").write_text("# base\n")
    monkeypatch.setattr(configs, "CONFIG_DIR", shared)
    monkeypatch.setattr(configs, "KINDS", {"scenario": shared / "scenarios", "sweep spec": shared / "sweeps"})
    assert main(["configs", "show", "twice"]) == 2
    assert "say scenarios/twice.toml or sweeps/twice.toml" in capsys.readouterr().err


def test_a_copy_loads_as_the_shipped_file_does_from_another_folder(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["configs", "copy", "maze", "mine.toml"]) == 0
    text = (tmp_path / "mine.toml").read_text()
    assert tomllib.loads(text)["include"] == f"{SHIPPED_PREFIX}arena.toml"
    assert load_config(tmp_path / "mine.toml") == load_config("maze")
    assert main(["configs", "copy", "maze", "mine.toml"]) == 2
    assert "exists: --force writes over it" in capsys.readouterr().err
    assert main(["configs", "copy", "maze", "mine.txt"]) == 2
    assert "ends in .toml" in capsys.readouterr().err


def test_a_copied_sweep_spec_still_finds_the_spec_it_includes(tmp_path):
    from arena.sweep.spec import read_spec

    assert main(["configs", "copy", "controllers_table", str(tmp_path / "table.toml")]) == 0
    assert read_spec(tmp_path / "table.toml") == read_spec(CONFIG_DIR / "sweeps" / "controllers_table.toml")


def test_version_is_the_installed_package_s(capsys):
    with pytest.raises(SystemExit) as exit:
        main(["--version"])
    assert exit.value.code == 0
    assert capsys.readouterr().out == f"arena (microbot-arena) {metadata.version('microbot-arena')}\n"
