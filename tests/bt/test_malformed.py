"""Every malformed tree reports its problems at the exact line:col with the exact message."""

import os

import pytest

from armbt.bt import validate_file

HERE = os.path.dirname(__file__)
M = os.path.join(HERE, "malformed")

# file -> list of (line, col, message): ALL problems, in order
EXPECTED = {
    "01_yaml_syntax.yaml": [(3, 7, "YAML syntax error: expected ',' or ']', but got ':' (while parsing a flow sequence)")],
    "02_yaml_indent.yaml": [(4, 4, "YAML syntax error: expected <block end>, but found '<block sequence start>' (while parsing a block mapping)")],
    "03_duplicate_key.yaml": [(5, 5, "duplicate key 'memory' (first at line 4)")],
    "04_duplicate_top.yaml": [(2, 1, "duplicate key 'root' (first at line 1)")],
    "05_unknown_skill.yaml": [(4, 7, "unknown node kind or skill 'toy_mvoe' (did you mean 'toy_move'?)")],
    "06_unknown_kind.yaml": [(2, 3, "unknown node kind or skill 'sequense' (did you mean 'sequence'?)")],
    "07_unknown_decorator.yaml": [(2, 3, "unknown node kind or skill 'retyr' (did you mean 'retry'?)")],
    "08_unknown_param.yaml": [(2, 33, "'toy_move' has no parameter 'sped' (did you mean 'speed'?) (parameters: target, speed, duration, color, count, careful)")],
    "09_missing_param.yaml": [(3, 17, "'toy_move' is missing required parameter 'target'")],
    "10_mistyped_float.yaml": [(2, 40, "'toy_move' parameter 'speed': not a number with a unit: 'fast' (write e.g. '250 mm', '90 deg', '2 s')")],
    "11_mistyped_int.yaml": [(2, 40, "'toy_move' parameter 'count': expected an integer, got 2.5")],
    "12_mistyped_bool.yaml": [(2, 42, "'toy_move' parameter 'careful': expected true or false, got 'yes'")],
    "13_out_of_range.yaml": [(4, 12, "'toy_move' parameter 'speed': 900 mm = 0.9 m is out of range [0, 0.5] m")],
    "14_wrong_unit.yaml": [(2, 40, "'toy_move' parameter 'speed': '90 deg' is an angle, expected a length (m)")],
    "15_unknown_unit.yaml": [(2, 22, "'toy_move' parameter 'target': unknown unit 'furlong' in '3 furlong' (known: cm, deg, g, hz, kg, m, min, mm, ms, n, rad, s, °)")],
    "16_bad_choice.yaml": [(2, 40, "'toy_move' parameter 'color': 'blu' is not one of red, green, blue (did you mean 'blue'?)")],
    "17_vector_length.yaml": [(2, 22, "'toy_move' parameter 'target': expected a list of 3 numbers, got 2")],
    "18_ref_undefined.yaml": [(5, 27, "'$blokcs' is not a param and no node before it writes blackboard key 'blokcs' (did you mean 'blocks'?)")],
    "19_ref_before_write.yaml": [(3, 27, "'$blocks' is not a param and no node before it writes blackboard key 'blocks'")],
    "20_param_field.yaml": [(3, 23, "'$origin.z': param 'origin' has no field 'z'")],
    "21_include_missing.yaml": [(3, 23, "include file '{M}/does_not_exist.yaml' not found")],
    "22_include_cycle_a.yaml": [(2, 12, "include cycle: 22_include_cycle_a.yaml -> 22_include_cycle_b.yaml -> 22_include_cycle_a.yaml", "22_include_cycle_b.yaml")],
    "23_empty_composite.yaml": [(3, 7, "'selector' has no children")],
    "24_composite_no_children.yaml": [(2, 3, "'parallel' has no children")],
    "25_decorator_two_children.yaml": [(3, 5, "'inverter' takes exactly one child, got a list of 2 (wrap them in a sequence)")],
    "26_decorator_no_child.yaml": [(3, 7, "'retry' needs exactly one child ('child: ...')")],
    "27_decorator_children_key.yaml": [(2, 25, "'timeout' takes exactly one child ('child:'), not 'children'")],
    "28_retry_attempts_zero.yaml": [(2, 21, "'retry' parameter 'attempts': 0 is out of range [1, inf]")],
    "29_timeout_wrong_unit.yaml": [(2, 22, "'timeout' parameter 'seconds': '5 mm' is a length, expected a time (s)")],
    "30_include_unknown_param.yaml": [(2, 52, "'move_sub.yaml' has no param 'hieght' (did you mean 'height'?)")],
    "31_include_missing_param.yaml": [(2, 19, "'move_sub.yaml' needs param 'target' (it has no default)")],
    "32_unknown_top_key.yaml": [(2, 1, "unknown top-level key 'parms' (did you mean 'params'?) (allowed: tree, doc, imports, params, inputs, root)")],
    "33_missing_root.yaml": [(1, 1, "missing 'root:' (the tree's top node)")],
    "34_two_kinds.yaml": [(3, 39, "a node has exactly one kind, got 'toy_move', 'toy_detect' (put several nodes in a list under a composite)")],
    "35_params_not_mapping.yaml": [(2, 13, "parameters of 'toy_move' must be a mapping, got a list of 3"),
                                   (2, 3, "'toy_move' is missing required parameter 'target'")],
    "36_bad_import.yaml": [(1, 11, "cannot import 'no_such_skill_module_xyz': No module named 'no_such_skill_module_xyz'")],
    "37_bb_ref_structural.yaml": [(3, 21, "'retry' parameter 'attempts' must be known when the tree is built (blackboard references are not allowed here)")],
    "38_key_param_read.yaml": [(4, 33, "'$go' is not a param and no node before it writes blackboard key 'go'")],
    "39_while_missing.yaml": [(2, 3, "'until' needs 'condition'")],
    "41_unknown_filter_key.yaml": [(4, 53, "'select_block' parameter 'where': unknown filter key 'colur' (known: color, colour, half_plane, level, misplaced, not_id, region, size, top) (did you mean 'colour'?)")],
    "40_many_problems.yaml": [
        (3, 7, "unknown node kind or skill 'toy_mvoe' (did you mean 'toy_move'?)"),
        (4, 44, "'toy_move' parameter 'speed': -1 m is out of range [0, 0.5] m"),
        (5, 17, "'inverter' takes exactly one child, got a list of 0"),
        (6, 27, "'$nothing' is not a param and no node before it writes blackboard key 'nothing'"),
    ],
}


def test_corpus_size():
    assert len([f for f in os.listdir(M) if f.endswith(".yaml")]) >= 25
    assert set(EXPECTED) <= set(os.listdir(M))


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_malformed(name):
    problems = validate_file(os.path.join(M, name))
    got = [(p.loc.line, p.loc.col, p.message, os.path.basename(p.loc.path)) for p in problems]
    want = [(e[0], e[1], e[2].replace("{M}", M), e[3] if len(e) > 3 else name) for e in EXPECTED[name]]
    assert got == want


def test_cli_exit_codes(capsys):
    from armbt.cli import main

    assert main(["validate", os.path.join(M, "05_unknown_skill.yaml")]) == 1
    out = capsys.readouterr().out
    assert "05_unknown_skill.yaml:4:7: unknown node kind or skill 'toy_mvoe'" in out
    assert main(["validate", os.path.join(HERE, "trees", "move_sub.yaml"), "-p", "target=[0, 0, 0]"]) == 0
    assert main(["validate", os.path.join(M, "nope.yaml")]) == 2
    assert main(["validate", os.path.join(HERE, "trees", "move_sub.yaml"), "-p", "tagret=[0,0,0]"]) == 1
    assert "<command line>: the tree has no param 'tagret' (did you mean 'target'?)" in capsys.readouterr().out


def test_invalid_tree_never_reaches_backend():
    from armbt.bt import TreeInvalid, run_tree
    from toys import fake_backend

    backend = fake_backend()
    with pytest.raises(TreeInvalid):
        run_tree(os.path.join(M, "40_many_problems.yaml"), backend)
    assert backend.arm.commands == []
    assert backend.clock.now() == 0.0
