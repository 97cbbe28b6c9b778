"""The lists a user reads in docs/ and in `--help` name what the code has: every built-in skill, every layout
with its options, the goal layouts an error names, every event and scene level."""

import re
from pathlib import Path

import pytest

from armbt import events
from armbt.bt import load_tree
from armbt.bt.problems import TreeInvalid
from armbt.bt.skill import REGISTRY
from armbt.cli import main

DOCS = Path(__file__).resolve().parents[2] / "docs"


def _section(text: str, marker: str) -> str:
    """The paragraph or table after ``<!-- marker -->`` (up to the next blank line)."""
    found = re.search(rf"<!-- {marker} -->\n(.*?)(?:\n\n|\Z)", text, re.S)
    assert found, f"docs mark the list with <!-- {marker} -->"
    return found.group(1)


def _table_rows(text: str, heading: str) -> dict[str, str]:
    """First-column names of a markdown table following ``heading`` -> that row (a cell may name several)."""
    rows: dict[str, str] = {}
    body = text.split(heading, 1)[1]
    for line in body.splitlines()[1:]:
        if rows and not line.startswith("|"):
            break
        if line.startswith("| `"):
            first = line.split("|")[1]
            for name in re.findall(r"`([^`]+)`", first):
                rows[name] = line
    return rows


def test_the_goal_layouts_in_the_docs_are_those_an_unknown_goal_layout_names(tmp_path):
    tree = tmp_path / "t.yaml"
    tree.write_text("tree: t\ngoal: {layout: {towr: {}}}\nroot: {success: {}}\n")
    with pytest.raises(TreeInvalid) as caught:
        load_tree(str(tree))
    message = str(caught.value.problems[0])
    named = re.search(r"unknown layout 'towr' \(known: ([^)]*)\)", message).group(1).split(", ")
    listed = _section((DOCS / "trees.md").read_text(encoding="utf-8"), "goal-layouts")
    documented = re.findall(r"`([a-z_]+)`", listed.split("):", 1)[1].split("`free` only")[0])
    assert documented == named
    assert "free" not in named and {"row", "stack", "colour_pairs"} <= set(named)


def test_every_layout_has_a_row_in_the_docs_naming_each_of_its_options():
    rows = _table_rows((DOCS / "trees.md").read_text(encoding="utf-8"), "| layout | options |")
    assert set(rows) == set(events.LAYOUTS)
    for kind, cls in events.LAYOUTS.items():
        for option in cls.options:
            assert f"`{option}" in rows[kind], f"docs/trees.md's {kind} row does not name its option {option!r}"


def test_every_built_in_skill_is_in_the_docs_skill_table():
    text = (DOCS / "trees.md").read_text(encoding="utf-8")
    documented = set(re.findall(r"^\| `([^|]*)\|", _section(text, "skills"), re.M))
    documented = {name for cell in documented for name in re.findall(r"([a-z_]+)`", cell)}
    built_in = {name for name, info in REGISTRY.load_builtins().items() if info.module.startswith("armbt.")}
    assert "goal_met" in built_in
    assert documented == built_in


def test_every_event_and_scene_level_is_in_the_docs_and_in_run_help(capsys):
    assert "pairs" in events.names() and "pairs-l1" in events.scene_names()
    event_doc = (DOCS / "events.md").read_text(encoding="utf-8")
    for event in events.all_events():
        assert re.search(rf"^## .*{re.escape(event.title)}", event_doc, re.M | re.I), event.name
    scenes = _table_rows((DOCS / "scenes.md").read_text(encoding="utf-8"), "| name | blocks |")
    assert set(scenes) == set(events.scene_names())
    with pytest.raises(SystemExit):
        main(["run", "--help"])
    help_text = " ".join(capsys.readouterr().out.split())
    for level in events.scene_names():
        assert level in help_text
