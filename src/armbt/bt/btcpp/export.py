"""``armbt export TREE --format btcpp``: a validated tree as BehaviorTree.CPP v4 XML that BT.CPP runs as armbt does.

:func:`to_btcpp` writes ``<root BTCPP_format="4">``, one ``<BehaviorTree>`` per tree (the main one, then one
per distinct include) and a ``<TreeNodesModel>`` declaring every registered skill with its ports (type,
default, doc), so Groot2 opens and edits the file and a BT.CPP program needs to register only those
actions and conditions. By default every armbt control is written with **standard BT.CPP nodes only**;
``controls="custom"`` writes ``while``/``until`` as the custom controls ``While``/``Until`` (declared in the
model) for a program that registers them. The mapping (armbt -> BT.CPP):

========================================  =============================================================
``sequence`` (memory true / false)        ``Sequence`` / ``ReactiveSequence``
``selector`` (memory true / false)        ``Fallback`` / ``ReactiveFallback``
``parallel`` (all / one / ``success: N``)  ``Parallel success_count=-1|1|N failure_count=1|1|M-N+1``
``retry`` / ``repeat`` (forever = -1)     ``RetryUntilSuccessful num_attempts`` / ``Repeat num_cycles``
``repeat_until_failure``                  ``ForceSuccess`` over ``KeepRunningUntilFailure``
``timeout`` / ``delay``                   ``Timeout msec`` / ``Delay delay_msec``
``wait`` (a leaf)                         ``Sleep msec``
``inverter`` / ``force_*`` / ``once``     ``Inverter`` / ``ForceSuccess``, ``ForceFailure`` /
                                          ``RunOnce then_skip=false``
``if``                                    ``IfThenElse``
``switch`` (N cases)                      ``SwitchN variable={key} case_1..case_N`` (no default: ``AlwaysFailure``)
``while`` / ``until``                     see :func:`_loop` (Sequence, Fallback, KeepRunningUntilFailure,
                                          Script, ScriptCondition)
``include``                               ``<SubTree ID=... port="{key}">`` and its own ``<BehaviorTree>``
a skill                                   an ``Action`` (``Condition`` for conditions) with the skill's name
========================================  =============================================================

Values follow :mod:`.values` (``{key}`` for a blackboard entry or a tree param, ``json:`` for a structure);
a value equal to the parameter's default is left out. The tree's ``doc`` is ``_description`` on its
``<BehaviorTree>``; its params (as declared: type, default, min/max, unit, choices, doc), goal, inputs and
outputs ride there as ``_armbt_params`` etc. in ``json:`` (attributes BT.CPP keeps but does not read), so
``armbt import`` gives the tree file back. Whatever BT.CPP cannot do exactly as armbt does is refused
with one line naming the node (:class:`InterchangeError`).
"""

from __future__ import annotations

import math
import os
import re
import xml.etree.ElementTree as ET
from typing import Any

from ...yamlio import YamlError, load_yaml
from ..kinds import KINDS
from ..loader import load_tree
from ..skill import REGISTRY, ParamRef, Ref, Registry
from ..spec import NodeSpec, TreeSpec
from ..values import refs_in
from .values import JSON, InterchangeError, braced, port_name, port_text, scalar_text, to_json

CONTROLS = ("standard", "custom")
CUSTOM_LOOPS = {"while": "While", "until": "Until"}
CUSTOM_ACHIEVE = "Achieve"
#: the leaves the standard form of ``achieve`` needs for what BT.CPP's scripts cannot do (a count of failed
#: fixes per block, the loop's clock): name -> (BT.CPP kind, ports, what each tick does)
ACHIEVE_LEAVES = {
    "achieve_start": ("Action", ("state",),
                      "an achieve loop starts: no failed fixes yet, its clock starts now; SUCCESS"),
    "achieve_time_left": ("Condition", ("state", "time_limit"),
                          "SUCCESS while less than time_limit seconds have passed since achieve_start (no "
                          "time_limit: always), else FAILURE"),
    "achieve_fixed": ("Action", ("state",), "a fix succeeded: the count of failed fixes in a row is 0; SUCCESS"),
    "achieve_failed": ("Condition", ("state", "attempts", "target"),
                       "a fix failed: count it for the block in target (the fix's node when it chose none) and "
                       "in a row; FAILURE once that block has attempts failed fixes or 3 x attempts fixes in a "
                       "row failed, else SUCCESS"),
}
LOOP_KEY = "armbt_{kind}{n}_failed"  #: the blackboard entry a standard-node loop keeps its body's failure in
ACHIEVE_KEY = "armbt_achieve{n}_{what}"  #: the entries of a standard-node achieve (met, lost, state)
NO_CASE = "_no_default"  #: the name of the AlwaysFailure that stands where a switch has no case or no default
HEADER = ("imports", "params", "goal", "inputs", "outputs")  #: the tree file's sections kept on its <BehaviorTree>
_SIMPLE = {"inverter": "Inverter", "force_success": "ForceSuccess", "force_failure": "ForceFailure"}
_TYPES = {
    "float": "double",
    "int": "int",
    "bool": "bool",
    "str": "std::string",
    "choice": "std::string",
    "key": "std::string",
}
__all__ = ["CONTROLS", "InterchangeError", "export_file", "to_btcpp"]


def _count(value: Any, where: str) -> str:
    if isinstance(value, Ref):  # a tree param: BT.CPP reads the port from the entry
        return braced(value.key)
    return "-1" if math.isinf(value) else str(int(value))


def _msec(seconds: Any, params: dict, where: str, what: str) -> str:
    if isinstance(seconds, ParamRef):  # BT.CPP's ports are milliseconds, the param is seconds: its value
        seconds = KINDS["timeout"].params[0].coerce(params[seconds.key])
    msec = seconds * 1000
    if abs(msec - round(msec)) > 1e-6:
        raise InterchangeError(
            f"{where}: {what} of {seconds:g} s is not a whole number of milliseconds (BT.CPP's unit)"
        )
    if round(msec) <= 0:
        raise InterchangeError(
            f"{where}: a {what} of 0 s has no BehaviorTree.CPP form (BT.CPP's {what} of 0 ms "
            + ("never fires)" if what == "timeout" else "still waits for the next tick)")
        )
    return str(int(round(msec)))


class _Export:
    """What one export collects: the params' values, a ``<BehaviorTree>`` per distinct subtree, the
    loops numbered in document order (each keeps its body's failure in an entry of its own)."""

    def __init__(self, params: dict, controls: str):
        self.params = params
        self.controls = controls
        self.loops = 0
        self.achieves = 0
        self.trees: dict[str, ET.Element] = {}  # SubTree ID -> its <BehaviorTree>
        self.ports: dict[str, tuple] = {}  # SubTree ID -> (input ports, output ports)
        self.nodes: dict[int, NodeSpec] = {}  # id(element) -> the node it stands for (the .btlog's uids)
        self.bodies: dict[int, ET.Element] = {}  # id(<SubTree> element) -> this include's own body


def _subtree(node: NodeSpec, ex: _Export) -> ET.Element:
    """An include as BT.CPP's ``<SubTree ID=... port="{key}"/>``: BT.CPP gives a SubTree a blackboard of
    its own and remaps exactly the ports written on the element, which is armbt's include scope."""
    _check_visible(node.children[0], node)
    body = _element(node.children[0], ex)
    base = re.sub(r"[^A-Za-z0-9_]", "_", os.path.splitext(os.path.basename(node.args["file"]))[0])
    tree_id, n, text = base, 1, ET.tostring(body)
    while tree_id in ex.trees and ET.tostring(ex.trees[tree_id][0]) != text:  # other params: another tree
        n += 1
        tree_id = f"{base}_{n}"
    if tree_id not in ex.trees:
        header = _header(node.children[0].loc.path, keep=("inputs", "outputs"))
        ex.trees[tree_id] = ET.Element("BehaviorTree", {"ID": tree_id, **header})
        ex.trees[tree_id].append(body)
        ex.ports[tree_id] = (set(), set())
    ex.ports[tree_id][0].update(node.args["in"])
    ex.ports[tree_id][1].update(node.args["out"])
    attrs = {
        "ID": tree_id,
        **{p: braced(v[1:]) for p, v in node.args["in"].items()},
        **{p: braced(v) for p, v in node.args["out"].items()},
    }
    if node.name != f"include {node.args['file']}":
        attrs["name"] = node.name
    element = ET.Element("SubTree", attrs)
    ex.bodies[id(element)] = body
    return element


def _check_visible(node: NodeSpec, include: NodeSpec) -> None:
    """A subtree's ``$refs`` must be its own entries or its ports: a value an include passes through
    ``params:`` as a ``$ref`` is the includer's entry, which a BT.CPP SubTree does not see."""
    if node.kind == "include":
        return
    ports = set(include.keys.values())
    for value in node.args.values():
        for ref in refs_in(value):
            rest = ref.key[len(include.scope) :] if ref.key.startswith(include.scope) else None
            if ref.key in ports or (rest is not None and "/" not in rest):
                continue
            raise InterchangeError(
                f"{node.loc}: '{ref}' comes from the including tree through params: -- a BT.CPP "
                f"SubTree sees only its ports (map it with in: to export this tree)"
            )
    for child in node.children:
        _check_visible(child, include)


def _skill(node: NodeSpec, ex: _Export) -> ET.Element:
    attrs = {}
    for name, value in node.args.items():
        param = node.skill.params[name]
        if not param.required and _same(value, param.default):
            continue
        where = f"{node.loc}: '{node.label}' parameter '{name}'"
        port = port_name(name, node.skill.params, f"{node.loc}: '{node.label}'")
        if param.type == "key" and isinstance(value, str):
            attrs[port] = braced(value)
        else:
            attrs[port] = port_text(value, ex.params, where)
    return ET.Element(node.skill.name, _named(node, attrs))


def _same(value: Any, default: Any) -> bool:
    if isinstance(value, Ref) or isinstance(default, Ref):
        return isinstance(value, Ref) and isinstance(default, Ref) and str(value) == str(default)
    return value == default and type(value) is type(default)


def _loop(node: NodeSpec, ex: _Export) -> ET.Element:
    """``while``/``until`` from standard nodes. armbt's loop ticks the condition to completion; while it
    holds (SUCCESS; FAILURE for ``until``) the body runs to completion, and each iteration ends with
    RUNNING, the next starting on the next tick; SUCCESS once the condition does not hold, FAILURE
    once the body fails. Written as::

        Sequence name=while
          Script                 code="armbt_while1_failed:=false"
          Fallback
            KeepRunningUntilFailure        <- an iteration that succeeds: RUNNING, next tick again
              Sequence
                <condition>                <- (until: Inverter over it) not holding: FAILURE
                Fallback
                  <body>
                  ForceFailure
                    Script       code="armbt_while1_failed:=true"
            ScriptCondition      code="armbt_while1_failed==false"   <- stopped: SUCCESS unless the body failed

    The entry is the loop's own (numbered in document order; a SubTree's blackboard is private).
    """
    cond, body = node.children
    if ex.controls == "custom":
        element = ET.Element(CUSTOM_LOOPS[node.kind], _named(node, {}, always=False))
        element.append(_element(cond, ex))
        element.append(_element(body, ex))
        return element
    ex.loops += 1
    key = LOOP_KEY.format(kind=node.kind, n=ex.loops)
    outer = ET.Element("Sequence", {"name": node.name})
    ET.SubElement(outer, "Script", {"code": f"{key}:=false"})
    stop = ET.SubElement(outer, "Fallback")
    iteration = ET.SubElement(ET.SubElement(stop, "KeepRunningUntilFailure"), "Sequence")
    condition = _element(cond, ex)
    if node.kind == "until":
        ET.SubElement(iteration, "Inverter").append(condition)
    else:
        iteration.append(condition)
    run = ET.SubElement(iteration, "Fallback")
    run.append(_element(body, ex))
    ET.SubElement(ET.SubElement(run, "ForceFailure"), "Script", {"code": f"{key}:=true"})
    ET.SubElement(stop, "ScriptCondition", {"code": f"{key}==false"})
    return outer


def _achieve(node: NodeSpec, ex: _Export) -> ET.Element:
    """``achieve`` (look, check the goal, confirm, fix one discrepancy, again) from standard nodes and the
    :data:`ACHIEVE_LEAVES`. Each round runs in one tick up to a child that is RUNNING, as armbt's: the look;
    the check -- if it holds, the confirming look and the check again: both hold, SUCCESS -- else, while
    time is left, one fix, and the next round on the next tick. FAILURE when a look or the confirming
    look fails, when time is up with the goal unmet, or when ``achieve_failed`` gives up::

        Sequence name=achieve
          Script code="armbt_achieve1_met:=false; armbt_achieve1_lost:=false"
          achieve_start state={armbt_achieve1_state}
          Fallback
            KeepRunningUntilFailure
              Sequence
                <look>
                Fallback
                  Sequence                                          <- the goal holds, seen twice
                    <check>
                    Fallback: <confirm>, ForceFailure: Script lost:=true
                    <check>
                    Script code="armbt_achieve1_met:=true"
                  Sequence                                          <- else one fix
                    ScriptCondition code="armbt_achieve1_lost==false"
                    achieve_time_left
                    Fallback: Sequence(<fix>, achieve_fixed), Sequence(achieve_failed, ForceSuccess(<set_down>))
                ScriptCondition code="armbt_achieve1_met==false"    <- met: the round fails, the loop stops
            ScriptCondition code="armbt_achieve1_met==true"
    """
    a = node.args
    look, check, confirm, fix, set_down = node.children
    if ex.controls == "custom":
        attrs = {"attempts": str(a["attempts"]), "target": braced(a["target"])}
        if a.get("time_limit") is not None:
            attrs["time_limit"] = scalar_text(a["time_limit"])
        element = ET.Element(CUSTOM_ACHIEVE, _named(node, attrs))
        for child in node.children:
            element.append(_element(child, ex))
        return element
    ex.achieves += 1
    met, lost, state = (ACHIEVE_KEY.format(n=ex.achieves, what=w) for w in ("met", "lost", "state"))
    outer = ET.Element("Sequence", {"name": node.name})
    ET.SubElement(outer, "Script", {"code": f"{met}:=false; {lost}:=false"})
    ET.SubElement(outer, "achieve_start", {"state": braced(state)})
    stop = ET.SubElement(outer, "Fallback")
    round_ = ET.SubElement(ET.SubElement(stop, "KeepRunningUntilFailure"), "Sequence")
    round_.append(_element(look, ex))
    choice = ET.SubElement(round_, "Fallback")
    seen = ET.SubElement(choice, "Sequence")
    seen.append(_element(check, ex))
    confirming = ET.SubElement(seen, "Fallback")
    confirming.append(_element(confirm, ex))
    ET.SubElement(ET.SubElement(confirming, "ForceFailure"), "Script", {"code": f"{lost}:=true"})
    seen.append(_element(check, ex))
    ET.SubElement(seen, "Script", {"code": f"{met}:=true"})
    fixing = ET.SubElement(choice, "Sequence")
    ET.SubElement(fixing, "ScriptCondition", {"code": f"{lost}==false"})
    limit = {"time_limit": scalar_text(a["time_limit"])} if a.get("time_limit") is not None else {}
    ET.SubElement(fixing, "achieve_time_left", {"state": braced(state), **limit})
    tried = ET.SubElement(fixing, "Fallback")
    done = ET.SubElement(tried, "Sequence")
    done.append(_element(fix, ex))
    ET.SubElement(done, "achieve_fixed", {"state": braced(state)})
    failed = ET.SubElement(tried, "Sequence")
    counts = {"state": braced(state), "attempts": str(a["attempts"]), "target": braced(a["target"])}
    ET.SubElement(failed, "achieve_failed", counts)
    ET.SubElement(failed, "ForceSuccess").append(_element(set_down, ex))  # its failure: the next look decides
    ET.SubElement(round_, "ScriptCondition", {"code": f"{met}==false"})
    ET.SubElement(stop, "ScriptCondition", {"code": f"{met}==true"})
    return outer


def _parallel(node: NodeSpec) -> dict:
    """BT.CPP's Parallel: each tick, every child not yet finished is ticked in order, and the node
    decides as soon as a threshold is reached (armbt's parallel does the same)."""
    a, n = node.args, len(node.children)
    success = a.get("success")
    if success is None and a["policy"] == "all" and not a["memory"]:
        raise InterchangeError(
            f"{node.loc}: a parallel with memory: false ticks again the children that succeeded; "
            "BehaviorTree.CPP's Parallel does not (write memory: true to export it)"
        )
    if success is None:
        s, f = (-1, 1) if a["policy"] == "all" else (1, 1)
    else:
        s, f = success, n - success + 1
    return {"success_count": str(s), "failure_count": str(f)}


def _element(node: NodeSpec, ex: _Export) -> ET.Element:
    element = _written(node, ex)
    ex.nodes[id(element)] = node
    if node.kind == "repeat_until_failure":
        ex.nodes[id(element[0])] = node
    return element


def _written(node: NodeSpec, ex: _Export) -> ET.Element:
    kind, a, params = node.kind, node.args, ex.params
    if kind == "include":
        return _subtree(node, ex)
    if kind == "skill":
        return _skill(node, ex)
    if kind in CUSTOM_LOOPS:
        return _loop(node, ex)
    if kind == "achieve":
        return _achieve(node, ex)
    if kind == "unchecked":
        raise InterchangeError(
            f"{node.loc}: '{node.name}' is a skill of a module not imported: its ports are unknown "
            "(give --skills or trust the tree's imports to export it)"
        )
    attrs: dict[str, str] = {}
    children = list(node.children)
    where = str(node.loc)
    if kind == "sequence":
        tag = "Sequence" if a["memory"] else "ReactiveSequence"
    elif kind == "selector":
        tag = "Fallback" if a["memory"] else "ReactiveFallback"
    elif kind == "parallel":
        tag, attrs = "Parallel", _parallel(node)
    elif kind == "retry":
        tag, attrs = "RetryUntilSuccessful", {"num_attempts": _count(a["attempts"], where)}
    elif kind == "repeat":
        tag, attrs = "Repeat", {"num_cycles": _count(a["count"], where)}
    elif kind == "repeat_until_failure":
        outer = ET.Element("ForceSuccess", _named(node, {}))
        ET.SubElement(outer, "KeepRunningUntilFailure").append(_element(children[0], ex))
        return outer
    elif kind == "timeout":
        tag, attrs = "Timeout", {"msec": _msec(a["seconds"], params, where, "timeout")}
    elif kind in ("wait", "delay"):
        tag, attrs = (
            ("Delay", {"delay_msec": _msec(a["seconds"], params, where, "delay")})
            if children
            else ("Sleep", {"msec": _msec(a["seconds"], params, where, "wait")})
        )
    elif kind in _SIMPLE:
        tag = _SIMPLE[kind]
    elif kind == "once":
        tag, attrs = "RunOnce", {"then_skip": "false"}
    elif kind == "if":
        tag = "IfThenElse"
    elif kind == "switch":
        tag, attrs, children = _switch(node, children)
    else:
        raise InterchangeError(f"{node.loc}: '{kind}' has no BehaviorTree.CPP form")
    element = ET.Element(tag, _named(node, attrs))
    for child in children:
        element.append(ET.Element("AlwaysFailure", {"name": NO_CASE}) if child is None else _element(child, ex))
    return element


def _switch(node: NodeSpec, children: list) -> tuple:
    labels = node.args["labels"]
    cases = [lb for lb in labels if lb is not None]
    if len(cases) > 6:
        raise InterchangeError(
            f"{node.loc}: BehaviorTree.CPP's Switch takes at most 6 cases, this one has {len(cases)}"
        )
    default = children[len(cases)] if None in labels else None  # None: BT.CPP needs one -- fail as armbt does
    children = children[: len(cases)]
    if len(cases) == 1:  # there is no Switch1: a second case no value matches
        cases, children = cases + [NO_CASE], children + [None]
    attrs = {"variable": braced(node.args["key"]), **{f"case_{i + 1}": c for i, c in enumerate(cases)}}
    return f"Switch{len(cases)}", attrs, children + [default]


def _named(node: NodeSpec, attrs: dict, always: bool = False) -> dict:
    if always or (node.name != node.label and node.kind != "include"):
        return {"name": node.name, **attrs}
    return attrs


def _model(registry: Registry, used: dict, controls: str, kinds: set = frozenset()) -> ET.Element:
    """Every skill of ``registry`` and every skill the tree uses (one declared by a module not imported
    too) with its ports."""
    model = ET.Element("TreeNodesModel")
    for name, info in sorted({**dict(registry.items()), **used}.items()):
        kind = "Condition" if getattr(info.cls, "condition", False) else "Action"
        node = ET.SubElement(model, kind, {"ID": name})
        for p in info.params.values():
            try:
                port = {"name": port_name(p.name, info.params, name)}
            except InterchangeError:  # no port BT.CPP takes: a tree that uses it is refused where it does
                continue
            if p.type in _TYPES:
                port["type"] = _TYPES[p.type]
            if not p.required and p.default is not None:
                if p.type == "key" and isinstance(p.default, str):
                    port["default"] = braced(p.default)
                else:
                    try:
                        port["default"] = port_text(p.default, {}, name)
                    except InterchangeError:  # a default BT.CPP cannot hold (a field of an entry): not declared
                        pass
            direction = "output_port" if p.type == "key" and p.writes else "input_port"
            ET.SubElement(node, direction, port).text = p.doc + (f" [{p.unit}]" if p.unit else "")
        if info.doc:
            ET.SubElement(node, "description").text = info.doc
    if "achieve" in kinds and controls == "standard":
        types = {"state": None, "time_limit": "double", "attempts": "int", "target": None}
        for name, (kind, ports, doc) in ACHIEVE_LEAVES.items():
            leaf = ET.SubElement(model, kind, {"ID": name})
            for port in ports:
                direction = "inout_port" if port == "state" else "input_port"
                ET.SubElement(leaf, direction, {"name": port, **({"type": types[port]} if types[port] else {})})
            ET.SubElement(leaf, "description").text = doc
    if "achieve" in kinds and controls == "custom":
        control = ET.SubElement(model, "Control", {"ID": CUSTOM_ACHIEVE})
        for port, kind in (("attempts", "int"), ("time_limit", "double"), ("target", None)):
            ET.SubElement(control, "input_port", {"name": port, **({"type": kind} if kind else {})})
        ET.SubElement(control, "description").text = (
            "armbt achieve: children [look, check, confirm, fix]; look, check the goal; if it holds look "
            "again and check again (both: SUCCESS); else fix once and start again on the next tick"
        )
    if controls == "custom":
        for word, tag in CUSTOM_LOOPS.items():
            control = ET.SubElement(model, "Control", {"ID": tag})
            ET.SubElement(control, "description").text = (
                f"armbt {word}: children [condition, body]; loop {'while' if word == 'while' else 'until'} the "
                "condition succeeds (runs the body to completion each time); SUCCESS when it stops holding, "
                "FAILURE if the body fails"
            )
    return model


def _header(path: str | None, keep: tuple = HEADER) -> dict:
    """The tree file's own sections as written (``params`` with their declarations, ``goal``,
    ``inputs``, ``outputs``; ``doc``) as attributes of its ``<BehaviorTree>``."""
    if not path:
        return {}
    try:
        top = load_yaml(path, what="tree file")
    except YamlError:  # validated a moment ago: only a file changed since could get here
        return {}
    attrs = {}
    if isinstance(top, dict):
        if isinstance(top.get("doc"), str):
            attrs["_description"] = top["doc"]
        for section in keep:
            if top.get(section) is not None:
                attrs[f"_armbt_{section}"] = JSON + to_json(top[section])
    return attrs


def export_file(
    path: str, params: dict | None = None, registry: Registry | None = None, trust=None, controls: str = "standard"
) -> str:
    """Load (validate) ``path`` and export it; its params stay ``{name}`` where they are used. ``trust``:
    as for :func:`~armbt.bt.loader.load_tree` (default: import none of the tree's modules)."""
    spec = load_tree(path, params, registry, trust=trust)
    symbolic = {name: ParamRef(name) for name in spec.params if name not in (params or {})}
    tree = load_tree(path, {**(params or {}), **symbolic}, registry, trust=trust) if symbolic else spec
    return to_btcpp(tree, registry, spec.params, controls=controls)


def to_btcpp(
    tree: TreeSpec, registry: Registry | None = None, params: dict | None = None, controls: str = "standard"
) -> str:
    """The tree as BT.CPP v4 XML text (see the module docstring for the mapping); ``params``: the values
    the tree's params have (default: ``tree.params``); ``controls``: ``standard`` (only BT.CPP's own nodes)
    or ``custom`` (``While``/``Until`` as custom controls)."""
    root, _ = translate(tree, registry, params, controls)
    return text_of(root)


def text_of(root: ET.Element) -> str:
    ET.indent(root, space="  ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def translate(
    tree: TreeSpec, registry: Registry | None = None, params: dict | None = None, controls: str = "standard"
) -> tuple[ET.Element, _Export]:
    """The ``<root>`` element of :func:`to_btcpp` and what the translation collected (which element
    stands for which node: the ``.btlog`` writer numbers them)."""
    if controls not in CONTROLS:
        raise InterchangeError(f"controls must be one of {', '.join(CONTROLS)}, got {controls!r}")
    params = tree.params if params is None else params
    root = ET.Element("root", {"BTCPP_format": "4", "main_tree_to_execute": tree.name})
    attrs = {"ID": tree.name, **_header(tree.path)}
    if "_description" not in attrs and tree.doc:
        attrs["_description"] = tree.doc
    behaviour = ET.SubElement(root, "BehaviorTree", attrs)
    ex = _Export(params, controls)
    behaviour.append(_element(tree.root, ex))
    for element in ex.trees.values():
        root.append(element)
    used = {n.skill.name: n.skill for n in tree.root.walk() if n.kind == "skill"}
    kinds = {n.kind for n in tree.root.walk()}
    model = _model(registry or REGISTRY, used, controls, kinds)
    for tree_id, (ins, outs) in ex.ports.items():
        sub = ET.SubElement(model, "SubTree", {"ID": tree_id})
        for port in sorted(ins | outs):
            direction = "inout_port" if port in ins and port in outs else "input_port" if port in ins else "output_port"
            ET.SubElement(sub, direction, {"name": port})
    root.append(model)
    return root, ex

