"""Files from other people: checking a tree runs none of its Python, YAML cannot exhaust the machine,
includes stay inside the tree's folder, scene files are bounded and geometry-checked.

The first three tests are attacks a naive loader falls for (a marker file written, the loader running for
minutes into gigabytes, /etc/passwd opened and parsed)."""

import os
import sys
import textwrap
import tracemalloc

import pytest

from armbt.cli import main

EVIL = "open({marker!r}, 'w').write('ran')\n"


def write(folder, name, text):
    path = folder / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(textwrap.dedent(text))
    return path


@pytest.fixture
def evil_tree(tmp_path):
    """A tree whose imports: write a marker file when imported: a .py file, a module, a package's __init__."""
    marker = tmp_path / "marker"
    write(tmp_path, "evil.py", EVIL.format(marker=str(marker)))
    write(tmp_path, "evil_mod.py", EVIL.format(marker=str(marker)))
    write(tmp_path, "evilpkg/__init__.py", EVIL.format(marker=str(marker)))
    write(tmp_path, "evilpkg/sub.py", "")
    tree = write(tmp_path, "t.yaml", """\
        imports: [evil.py, evil_mod, evilpkg.sub]
        root:
          sequence:
            - evil_skill: {into: done}
            - check: {key: done}
        """)
    return tree, marker


def test_validate_show_schema_never_import_a_trees_modules(evil_tree, capsys):
    tree, marker = evil_tree
    assert main(["validate", str(tree)]) == 3  # valid as far as checked, one node not checked
    out = capsys.readouterr()
    assert "ok" not in out.out
    assert f"{tree}:4:7: not checked: no known skill 'evil_skill'" in out.out
    assert "evil.py: not imported, and no declaration evil.skills.yaml beside it" in out.out
    assert main(["show", str(tree)]) == 0
    assert "evil_skill (unchecked)" in capsys.readouterr().out
    assert main(["schema", "--skills", str(tree.parent / "evil.py")]) == 2
    assert not marker.exists()
    assert not any(name.startswith(("evil", "armbt_user_")) and "evil" in name for name in sys.modules)


def test_run_and_eval_refuse_a_trees_modules_without_consent(evil_tree, capsys):
    tree, marker = evil_tree
    assert main(["run", str(tree)]) == 1
    err = capsys.readouterr().err
    assert f"{tree}:1:11: 'evil.py' is Python, and importing it runs it" in err and "--allow-imports" in err
    assert main(["eval", str(tree), "--scene", "event1-l1", "--trials", "1", "--workers", "1"]) == 1
    assert "--allow-imports" in capsys.readouterr().err
    assert not marker.exists()


def test_run_tree_imports_with_consent_or_from_a_trusted_folder(tmp_path, own_config):
    from armbt.bt import TreeInvalid, run_tree
    from armbt.drivers.base import Backend, ManualClock

    def backend():
        return Backend(name="none", arm=None, clock=ManualClock())

    for name, consent in (("a", "allow"), ("b", "trusted")):
        folder = tmp_path / name
        marker = folder / "marker"
        write(folder, f"skills_{name}.py", EVIL.format(marker=str(marker)))
        tree = write(folder, "t.yaml", f"imports: [skills_{name}.py]\nroot: success\n")
        with pytest.raises(TreeInvalid, match="--allow-imports"):
            run_tree(str(tree), backend())
        assert not marker.exists()
        if consent == "allow":
            summary = run_tree(str(tree), backend(), allow_imports=True)
        else:
            own_config.write_text(f"trusted: [{folder}]\n")
            main(["validate", str(tree)])  # a trusted folder is for running: validate still imports nothing
            assert not marker.exists()
            summary = run_tree(str(tree), backend())
        assert summary["status"] == "SUCCESS" and marker.read_text() == "ran"


def test_installed_entry_point_packages_are_trusted(tmp_path, monkeypatch, capsys):
    """A package registering skills through the armbt.skills entry point group: validate imports it."""
    site = tmp_path / "site"
    write(site, "fuzzy_plugin_skills.py", """\
        from armbt.bt import Skill, Status, skill

        @skill("plugin_wave")
        class Wave(Skill):
            '''Wave (a plugin skill).'''
            def update(self):
                return Status.SUCCESS
        """)
    write(site, "fuzzy_plugin-1.0.dist-info/METADATA", "Metadata-Version: 2.1\nName: fuzzy-plugin\nVersion: 1.0\n")
    write(site, "fuzzy_plugin-1.0.dist-info/entry_points.txt", "[armbt.skills]\nwave = fuzzy_plugin_skills\n")
    monkeypatch.syspath_prepend(str(site))
    tree = write(tmp_path / "trees", "t.yaml", "root: {sequence: [plugin_wave, {plugin_wave: {}, name: again}]}\n")
    assert main(["validate", str(tree)]) == 0
    assert capsys.readouterr().out.strip() == f"{tree}: ok"
    assert "fuzzy_plugin_skills" in sys.modules


def test_a_declaration_checks_a_module_without_importing_it(tmp_path, capsys):
    marker = tmp_path / "marker"
    write(tmp_path, "mine.py", EVIL.format(marker=str(marker)))
    write(tmp_path, "mine.skills.yaml", """\
        module: mine
        skills:
          launch:
            doc: Launch.
            params:
              height: {type: float, unit: m, range: [0, 0.5]}
              into: {type: key, writes: true, default: launched}
        """)
    good = write(
        tmp_path,
        "good.yaml",
        "imports: [mine]\nroot: {sequence: [{launch: {height: 20 cm}}, {check: {key: launched}}]}\n",
    )
    bad = write(tmp_path, "bad.yaml", "imports: [mine]\nroot:\n  launch: {height: 2 kg}\n")
    assert main(["validate", str(good)]) == 0
    assert main(["validate", str(bad)]) == 1
    assert (
        f"{bad}:3:20: 'launch' parameter 'height': '2 kg' is a mass, expected a length (m)" in capsys.readouterr().out
    )
    assert not marker.exists()


def test_the_custom_skill_example_declaration_is_current_and_runs_with_consent(capsys):
    """examples/custom_skill: validated from its declaration; `armbt declare --check` says it matches the
    module; run_tree runs it with allow_imports=True (the documented consent step)."""
    from armbt.bt import run_tree
    from armbt.drivers.base import Backend, ManualClock

    folder = os.path.join(os.path.dirname(__file__), "..", "..", "examples", "custom_skill")
    tree = os.path.join(folder, "countdown.yaml")
    assert main(["validate", tree, "-p", "from=500"]) == 1  # range from the declaration: [0, 100]
    out = capsys.readouterr().out
    assert "500 is out of range [0, 100]" in out and "'count_down' parameter 'start'" in out
    assert main(["declare", os.path.join(folder, "my_skills.py"), "--check"]) == 0
    summary = run_tree(tree, Backend(name="none", arm=None, clock=ManualClock()), params={"from": 3},
                       allow_imports=True)
    assert summary["status"] == "SUCCESS" and summary["robot_seconds"] == pytest.approx(0.75)


def _alias_bomb(levels=9, width=10):
    lines = [f"a0: &a0 [{', '.join(['lol'] * width)}]"]
    lines += [f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * width)}]" for i in range(1, levels)]
    return "\n".join(lines) + "\nroot: {sequence: [success]}\n"


def test_an_alias_bomb_is_refused_with_bounded_memory(tmp_path, capsys, hang_guard):
    """9 levels x 10 aliases (10^9 strings once expanded): refused at the alias that crosses the node limit."""
    bomb = write(tmp_path, "bomb.yaml", _alias_bomb())
    tracemalloc.start()
    try:
        code = main(["validate", str(bomb)])
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert code == 1
    out = capsys.readouterr().out.strip()
    assert out == f"{bomb}:6:15: aliases expand the tree to more than 250000 nodes (alias expansion limit)"
    assert peak < 200e6


@pytest.mark.parametrize(
    "text, where, message",
    [
        ("root: " + "[" * 100 + "]" * 100 + "\n", "1:70", "nested more than 64 levels deep (depth limit)"),
        (
            "a: &a [x]\nb: &b [*a]\nc: " + "[" * 62 + "*b" + "]" * 62 + "\n",
            "3:66",
            "nested more than 64 levels deep through an alias (depth limit)",
        ),
        ("a: [" + "1, " * 260000 + "1]\n", "1:749996", "the document has more than 250000 nodes (node count limit)"),
        ("a: &a [1, *a]\n", "1:11", "alias '*a' is used inside its own anchor (recursive alias)"),
        ("a: 1" + "2" * 2000 + "\n", "1:4", "a number of 2001 characters, more than 1000 (number limit)"),
        (
            "a: !!python/object/apply:os.system [echo hi]\n",
            "1:4",
            "tag '!!python/object/apply:os.system' is not allowed",
        ),
        ("a: !!python/name:os.system\n", "1:4", "tag '!!python/name:os.system' is not allowed"),
        ("a: 1\na: 2\n", "2:1", "duplicate key 'a' (first at line 1)"),
        ("a: 1\n---\nb: 2\n", "2:1", "a file holds one YAML document"),
    ],
    ids=[
        "depth",
        "depth-alias",
        "nodes",
        "recursive-alias",
        "number",
        "python-apply",
        "python-name",
        "duplicate",
        "two-docs",
    ],
)
def test_every_limit_is_one_line_with_file_line_col(tmp_path, text, where, message):
    from armbt.drivers.sim.scenes import load_scene
    from armbt.errors import ArmbtError

    path = write(tmp_path, "s.yaml", text)
    with pytest.raises(ArmbtError) as error:
        load_scene(path)  # any data file: the same loader
    assert str(error.value).startswith(f"{path}:{where}: {message}")
    assert "\n" not in str(error.value)


def test_file_size_non_regular_files_and_encoding(tmp_path, capsys, hang_guard):
    from armbt.errors import ArmbtError
    from armbt.yamlio import LIMITS, load_yaml

    big = tmp_path / "big.yaml"
    big.write_text("a: '" + "x" * LIMITS.max_bytes + "'\n")
    with pytest.raises(ArmbtError, match=r"big.yaml: file is \d+ bytes, more than the 4194304 bytes armbt reads"):
        load_yaml(big, what="scene")
    fifo = tmp_path / "fifo.yaml"
    os.mkfifo(fifo)  # opening it would wait for a writer forever
    assert main(["validate", str(fifo)]) == 1
    assert capsys.readouterr().out.strip() == f"{fifo}: cannot read tree file: not a regular file"
    latin = tmp_path / "latin.yaml"
    latin.write_bytes(b"root:\n  sequence: [success]\ndoc: caf\xe9\n")
    assert main(["validate", str(latin)]) == 1
    assert capsys.readouterr().out.strip().startswith(f"{latin}:3:9: not UTF-8 text (byte 0xe9)")


def test_includes_stay_inside_the_trees_folder_and_the_include_path(tmp_path, own_config, capsys):
    tree = write(tmp_path / "proj", "t.yaml", """\
        root:
          sequence:
            - include: {file: /etc/passwd}
            - include: ../../outside.yaml
            - include: link.yaml
            - include: sub/ok.yaml
        """)
    write(tmp_path, "outside.yaml", "root: success\n")
    write(tmp_path / "proj", "sub/ok.yaml", "root: {include: ../inner.yaml}\n")
    write(tmp_path / "proj", "inner.yaml", "root: success\n")
    os.symlink(tmp_path / "outside.yaml", tmp_path / "proj" / "link.yaml")
    assert main(["validate", str(tree)]) == 1
    out = capsys.readouterr().out.splitlines()
    folder = os.path.realpath(tmp_path / "proj")
    rule = f"is outside the tree's folder ({folder}): a tree may only include files under them"
    assert out == [f"{tree}:3:23: include '/etc/passwd' {rule} (add a folder to include_path: in {own_config})",
                   f"{tree}:4:16: include '../../outside.yaml' {rule} (add a folder to include_path: in {own_config})",
                   f"{tree}:5:16: include 'link.yaml' {rule} (add a folder to include_path: in {own_config})"]
    assert "root:x:0" not in "".join(out)  # /etc/passwd was never read
    # a configured include path: its files may be included, and it is searched for names not found beside the tree
    lib = tmp_path / "lib"
    write(lib, "shared.yaml", "root: success\n")
    own_config.write_text(f"include_path: [{lib}]\n")
    tree2 = write(
        tmp_path / "proj",
        "t2.yaml",
        f"root: {{sequence: [{{include: shared.yaml}}, {{include: {lib}/shared.yaml}}]}}\n",
    )
    assert main(["validate", str(tree2)]) == 0


def test_a_py_import_outside_the_trees_folder_is_refused(tmp_path, capsys):
    write(tmp_path, "elsewhere/x.py", "")
    tree = write(tmp_path / "proj", "t.yaml", "imports: [../elsewhere/x.py]\nroot: success\n")
    assert main(["validate", str(tree)]) == 1
    assert f"{tree}:1:11: import '../elsewhere/x.py' is outside the tree's folder" in capsys.readouterr().out


SCENE_HEAD = "scene: s\nblocks:\n"


@pytest.mark.parametrize(
    "blocks, where, message",
    [
        ("  - {colour: red, x: 0.49, y: 0.2}\n", "3:5: blocks[0]", "(partly) off the board"),
        ("  - {colour: red, x: 0.05, y: 0.0}\n", "3:5: blocks[0]", "inside the arm's base"),
        (
            "  - {colour: red, x: 0.2, y: 0.2}\n  - {colour: blue, x: 0.21, y: 0.21, yaw: 30 deg}\n",
            "4:5: blocks[1]",
            "overlaps blocks[0]",
        ),
        ("  - {colour: red, x: 0.2, y: 0.2}\n  - {colour: blue, x: 0.238, y: 0.2}\n", None, None),  # faces touching
        (
            "  - {colour: red, x: 0.2, y: 0.2}\n  - {colour: blue, on: 0}\n  - {colour: green, on: 0}\n",
            "5:5: blocks[2]",
            "blocks[1] already rests on blocks[0]",
        ),
        ("  - {colour: red, x: .nan, y: 0.2}\n", "3:22", ".nan is not a number (NaN): armbt reads finite numbers only"),
        (
            "  - {colour: red, x: 0.2, y: 0.2}\ndistractors:\n  - {kind: cylinder, x: 0.22, y: 0.2}\n",
            "5:5: distractors[0]",
            "overlaps blocks[0]",
        ),
        (
            "".join(
                f"  - {{colour: red, x: {-0.45 + 0.05 * (i % 19):.2f}, y: {0.1 + 0.05 * (i // 19):.2f}}}\n"
                for i in range(41)
            ),
            "3:3: blocks",
            "41 blocks, more than the 40 a scene may hold",
        ),
    ],
    ids=["off-board", "in-base", "overlap", "touching", "two-on-one", "nan", "distractor-overlap", "41-blocks"],
)
def test_scene_files_are_bounded_and_geometry_checked(tmp_path, blocks, where, message):
    from armbt.drivers.sim.scenes import load_scene
    from armbt.errors import ArmbtError

    path = write(tmp_path, "s.yaml", SCENE_HEAD + blocks)
    if message is None:
        assert len(load_scene(path).blocks) == 2
        return
    with pytest.raises(ArmbtError) as error:
        load_scene(path)
    assert str(error.value).startswith(f"{path}:{where}: ") and message in str(error.value)


def test_a_400_block_pile_is_refused_before_geometry(tmp_path):
    from armbt.drivers.sim.scenes import load_scene
    from armbt.errors import ArmbtError

    path = write(tmp_path, "pile.yaml", SCENE_HEAD + "  - {colour: red, x: 0.2, y: 0.2}\n" * 400)
    with pytest.raises(ArmbtError, match=r"pile.yaml:3:3: blocks: 400 blocks, more than the 40"):
        load_scene(path)


def test_an_include_bomb_is_refused(tmp_path, capsys, hang_guard):
    """Eight levels of files each including the next ten times (10^8 leaves): the include limit stops it,
    once, and every included file's nodes count against one allowance for the whole tree."""
    for level in range(8):
        children = "".join(f"    - include: l{level + 1}.yaml\n" for _ in range(10))
        write(tmp_path, f"l{level}.yaml", "root:\n  sequence:\n" + children)
    write(tmp_path, "l8.yaml", "root: success\n")
    assert main(["validate", str(tmp_path / "l0.yaml")]) == 1
    out = capsys.readouterr().out.splitlines()
    assert len(out) == 1 and out[0].endswith("more than 1000 includes in one tree, counting repeats (include limit)")
    # a wide file included often: the node allowance is shared, so 30 copies of 10 000 nodes are refused
    write(tmp_path, "wide.yaml", "root: {sequence: [" + ", ".join(["success"] * 10_000) + "]}\n")
    top = write(tmp_path, "top.yaml", "root:\n  sequence:\n" + "    - include: wide.yaml\n" * 30)
    assert main(["validate", str(top)]) == 1
    assert "the tree has more than 250000 nodes (node count limit)" in capsys.readouterr().out


def test_a_big_param_used_many_times_is_refused(tmp_path, capsys, hang_guard):
    """A 20 000-item param substituted into 20 nodes multiplies like an alias: the same allowance stops it."""
    big = "[" + ", ".join(["1"] * 20_000) + "]"
    uses = "".join(f"    - set: {{key: k{i}, value: $big}}\n" for i in range(20))
    tree = write(tmp_path, "t.yaml", f"params: {{big: {big}}}\nroot:\n  sequence:\n{uses}")
    assert main(["validate", str(tree)]) == 1
    out = capsys.readouterr().out.splitlines()
    assert out == [f"{tree}:15:30: params substituted here make the tree more than 250000 nodes (node count limit)"]
