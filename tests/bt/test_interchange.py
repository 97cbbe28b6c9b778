"""BehaviorTree.CPP v4 / Groot2 interchange: every shipped tree round-trips (same `armbt show`), the XML
has what BT.CPP and Groot2 expect, and BT.CPP itself (behaviortreepy) parses and instantiates it."""

import glob
import os
import re
import xml.etree.ElementTree as ET

import pytest

from armbt.bt import REGISTRY, load_tree
from armbt.bt.interchange import InterchangeError, export_file, from_btcpp
from armbt.bt.render import render_text

HERE = os.path.dirname(__file__)
SHIPPED = sorted(glob.glob(os.path.join(HERE, "..", "..", "trees", "*.yaml")))

CONTROL = """
tree: control
params: {n: 3, pause: "2 s"}
root:
  sequence:
    memory: false
    children:
      - set: {key: mode, value: stack}
      - if:
          condition: {check: {key: mode, in: [sort, stack]}}
          then: {parallel: {success: 2, children: [success, {wait: $pause}, failure]}}
          else: {retry: {attempts: forever, child: {toy_flaky: {failures: 2}}}}
      - switch: {key: mode, cases: {sort: success, stack: {repeat: {count: $n, child: success}}}}
      - switch: {key: mode, cases: {a: success}, default: {timeout: {seconds: 1.5, child: running}}}
      - {selector: {memory: false, children: [failure, {once: success}]}, name: reactive}
      - repeat_until_failure: {toy_counter: {limit: 2}}
      - until: {condition: {toy_counter: {key: m, limit: 3}}, child: {delay: {seconds: 0.5, child: success}}}
      - {parallel: {policy: one, children: [running, {inverter: failure}]}}
"""


def round_trip(path, tmp_path):
    imported = tmp_path / "imported.yaml"
    imported.write_text(from_btcpp(export_file(path)))
    return render_text(load_tree(path)).splitlines()[1:], render_text(load_tree(str(imported))).splitlines()[1:]


@pytest.mark.parametrize("path", SHIPPED, ids=os.path.basename)
def test_shipped_trees_round_trip(path, tmp_path):
    original, imported = round_trip(path, tmp_path)
    assert imported == original


def test_control_flow_round_trips_and_params_stay_params(tmp_path):
    path = tmp_path / "control.yaml"
    path.write_text(CONTROL)
    original, imported = round_trip(str(path), tmp_path)
    assert imported == original
    text = from_btcpp(export_file(str(path)))
    assert "count: $n" in text and "params:\n  n: 3" in text  # still a param where it is used


def test_xml_has_the_btcpp_root_and_a_model_of_every_skill():
    root = ET.fromstring(export_file(SHIPPED[0]))
    assert root.tag == "root" and root.get("BTCPP_format") == "4"
    assert root.find("BehaviorTree").get("ID") == root.get("main_tree_to_execute")
    model = {n.get("ID"): n for n in root.find("TreeNodesModel")}
    assert set(REGISTRY.names()) <= set(model)
    assert model["blocks_remaining"].tag == "Condition" and model["pickup"].tag == "Action"
    assert model["While"].tag == "Control" and model["Until"].tag == "Control"
    for name, info in REGISTRY.items():
        ports = {p.get("name"): p for p in model[name] if p.tag.endswith("_port")}
        assert set(ports) == set(info.params), name
        for p in info.params.values():
            want = "output_port" if p.type == "key" and p.writes else "input_port"
            assert ports[p.name].tag == want, (name, p.name)
    detect = {p.get("name"): p for p in model["detect"]}
    assert detect["into"].get("default") == "{blocks}" and detect["park"].get("default") == "true"


def _btcpp_instantiable(xml: str) -> str:
    """What BT.CPP can build without armbt's nodes: behaviortreepy registers actions by name only (no
    ports) and no custom controls, so the skills' port attributes are dropped and While/Until become
    WhileDoElse (also two children). Every standard node keeps its attributes: BT.CPP checks those."""
    root = ET.fromstring(xml)
    for element in root.iter():
        if element.tag in REGISTRY:
            element.attrib = {k: v for k, v in element.attrib.items() if k == "name"}
        elif element.tag in ("While", "Until"):
            element.tag = "WhileDoElse"
    root.remove(root.find("TreeNodesModel"))
    return ET.tostring(root, encoding="unicode")


def _btcpp_factory():
    bt = pytest.importorskip("behaviortreepy")
    factory = bt.BehaviorTreeFactory()
    for name, info in REGISTRY.items():
        register = factory.register_simple_condition if getattr(info.cls, "condition", False) \
            else factory.register_simple_action
        register(name, lambda node: bt.NodeStatus.SUCCESS)
    return factory


@pytest.mark.parametrize("path", SHIPPED + ["control"], ids=os.path.basename)
def test_behaviortree_cpp_parses_and_builds_the_export(path, tmp_path):
    if path == "control":
        path = tmp_path / "control.yaml"
        path.write_text(CONTROL)
    xml = export_file(str(path))
    factory = _btcpp_factory()
    factory.register_behavior_tree_from_text(_btcpp_instantiable(xml))  # format 4, known nodes, child counts
    assert factory.create_tree(ET.fromstring(xml).get("main_tree_to_execute")) is not None


def test_behaviortree_cpp_check_can_fail():
    xml = _btcpp_instantiable(export_file(SHIPPED[1])).replace("num_attempts=", "num_attempt=", 1)
    factory = _btcpp_factory()
    factory.register_behavior_tree_from_text(xml)
    with pytest.raises(RuntimeError, match="num_attempt"):
        factory.create_tree(re.search(r'main_tree_to_execute="([^"]+)"', xml).group(1))


def test_import_errors_are_one_line():
    with pytest.raises(InterchangeError, match=r"expected <root BTCPP_format=\"4\">"):
        from_btcpp('<root BTCPP_format="3"><BehaviorTree ID="a"><AlwaysSuccess/></BehaviorTree></root>')
    with pytest.raises(InterchangeError, match=r"a/Sequence/MoveBase: unknown node 'MoveBase'"):
        from_btcpp('<root BTCPP_format="4"><BehaviorTree ID="a"><Sequence><MoveBase goal="1;2"/></Sequence>'
                   '</BehaviorTree></root>')


def test_cli_export_pipe_import(tmp_path, capsys, monkeypatch):
    import io
    import sys

    from armbt.cli import main

    assert main(["export", SHIPPED[4], "--format", "btcpp"]) == 0
    xml = capsys.readouterr().out
    monkeypatch.setattr(sys, "stdin", io.StringIO(xml))
    assert main(["import", "-", "-o", str(tmp_path / "back.yaml")]) == 0
    assert render_text(load_tree(str(tmp_path / "back.yaml"))).splitlines()[1:] == \
        render_text(load_tree(SHIPPED[4])).splitlines()[1:]
