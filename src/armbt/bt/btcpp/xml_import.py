"""``armbt import FILE.xml``: BehaviorTree.CPP v4 XML (from ``armbt export`` or Groot2) -> a tree file's YAML.

:func:`from_btcpp` is the translation only (text in, text out); where the files go is the command's
business. It reads back everything :mod:`.export` writes -- the standard-node form of ``while``/``until``
and the custom ``While``/``Until``, ``repeat_until_failure``, switches without a case, values in
``{key}`` / ``json:`` form, the tree's ``_armbt_*`` sections -- so an import exported again is the same XML.
"""

from __future__ import annotations

import json
import re
import xml.etree.ElementTree as ET
from typing import Any

import yaml

from ..skill import REGISTRY, Registry
from ..xml_files import check_xml, subtree_file
from .export import ACHIEVE_LEAVES, CUSTOM_ACHIEVE, CUSTOM_LOOPS, HEADER, NO_CASE
from .values import BRACED, JSON, InterchangeError, from_port, param_name

_COMPOSITES = {
    "Sequence": ("sequence", True),
    "ReactiveSequence": ("sequence", False),
    "Fallback": ("selector", True),
    "ReactiveFallback": ("selector", False),
}
_DECORATORS = {"Inverter": "inverter", "ForceSuccess": "force_success", "ForceFailure": "force_failure"}
_LOOP_START = re.compile(r"^(armbt_(while|until)\d+_failed):=false$")
_ACHIEVE_START = re.compile(r"^(armbt_achieve\d+)_met:=false; (armbt_achieve\d+)_lost:=false$")


def _dump(doc: dict) -> str:
    return yaml.safe_dump(doc, sort_keys=False, default_flow_style=False, width=110, allow_unicode=True)


def _int(element: ET.Element, attr: str, where: str) -> Any:
    braced = BRACED.match(element.get(attr, ""))
    if braced:  # a port read from a blackboard entry: a tree param
        return "$" + braced.group(1)
    try:
        if len(element.get(attr, "")) > 18:
            raise ValueError("too long")
        return int(element.get(attr, ""))
    except ValueError:
        raise InterchangeError(
            f"{where}: <{element.tag}> needs an integer '{attr}', got {element.get(attr)!r}"
        ) from None


def _seconds(element: ET.Element, attr: str, where: str) -> Any:
    msec = _int(element, attr, where)
    return msec if isinstance(msec, str) else msec / 1000


class _Import:
    """One import: the registry, the XML's trees and SubTree models, and the subtree files written."""

    def __init__(self, root: ET.Element, registry: Registry, subtrees: dict | None):
        self.registry, self.subtrees = registry, subtrees
        self.trees = {t.get("ID"): t for t in root.findall("BehaviorTree")}
        model = root.find("TreeNodesModel")
        self.models = {m.get("ID"): m for m in (model.findall("SubTree") if model is not None else [])}
        self.files: dict[str, str] = {}  #: SubTree ID -> the plain file name it is written to
        #: leaves the file declares: name -> port -> (names a key, holds a string)
        self.leaves = {
            m.get("ID"): {
                p.get("name"): (p.tag == "output_port", p.get("type") == "std::string")
                for p in m
                if p.tag.endswith("_port")
            }
            for m in (model if model is not None else [])
            if m.tag in ("Action", "Condition") and m.get("ID") not in ACHIEVE_LEAVES
        }


def _header(tree: ET.Element, doc: dict, keep: tuple = HEADER) -> None:
    """The tree file's sections from its ``<BehaviorTree>``'s ``_description`` and ``_armbt_*``."""
    if tree.get("_description"):
        doc["doc"] = tree.get("_description")
    for section in keep:
        text = tree.get(f"_armbt_{section}")
        if text is None:
            continue
        if not text.startswith(JSON):
            raise InterchangeError(f"<BehaviorTree ID={tree.get('ID')!r}>: _armbt_{section} must be json:")
        try:
            doc[section] = json.loads(text[len(JSON):])
        except (json.JSONDecodeError, RecursionError) as error:
            why = getattr(error, "msg", "nested too deep")
            raise InterchangeError(f"<BehaviorTree ID={tree.get('ID')!r}>: _armbt_{section}: {why}") from None


def _include(element: ET.Element, ctx: _Import, here: str) -> dict:
    """``<SubTree ID=x port="{key}"/>`` -> ``include: {file: x.yaml, in: ..., out: ...}``, and ``x.yaml``
    (its ports from the SubTree's model entry) into ``ctx.subtrees``."""
    tree_id = element.get("ID", "")
    if ctx.subtrees is None:
        raise InterchangeError(
            f"{here}: a SubTree ('{tree_id}') becomes an include of its own file: "
            "import with -o OUT (its file is written beside OUT)"
        )
    if tree_id not in ctx.trees or tree_id not in ctx.models:
        raise InterchangeError(
            f"{here}: SubTree '{tree_id}' needs a <BehaviorTree ID=\"{tree_id}\"> and a "
            "<SubTree> entry in the TreeNodesModel declaring its ports"
        )
    model = ctx.models[tree_id]
    ins = [p.get("name") for p in model if p.tag in ("input_port", "inout_port")]
    outs = [p.get("name") for p in model if p.tag in ("output_port", "inout_port")]
    file = subtree_file(tree_id, ctx.files)  # an ID is not a path: "../x" is written as x.yaml, beside OUT
    if file not in ctx.subtrees:
        tree = ctx.trees[tree_id]
        if len(tree) != 1:
            raise InterchangeError(f"<BehaviorTree ID={tree_id!r}> must have exactly one child node")
        doc: dict[str, Any] = {"tree": tree_id}
        _header(tree, doc, keep=("inputs", "outputs"))
        doc.setdefault("inputs", ins) if ins else None
        doc.setdefault("outputs", outs) if outs else None
        ctx.subtrees[file] = None  # a SubTree that includes itself is refused by the loader as a cycle
        doc["root"] = _node(tree[0], ctx, tree_id)
        ctx.subtrees[file] = _dump(doc)
    body: dict[str, Any] = {"file": file}
    auto = element.get("_autoremap", "false") == "true"  # Groot2's: every port to the entry of its own name
    for side, ports in (("in", ins), ("out", outs)):
        mapped = {}
        for port in ports:
            text = element.get(port, "{" + port + "}" if auto else "")
            braced = BRACED.match("{" + port + "}" if text == "{=}" else text)
            if braced:
                mapped[port] = ("$" if side == "in" else "") + braced.group(1)
            elif text:
                raise InterchangeError(
                    f"{here}: SubTree '{tree_id}' port '{port}' is the constant {text!r}; an include maps ports to "
                    "keys only (give the subtree a param for a constant)"
                )
        if mapped:
            body[side] = mapped
    unknown = [k for k in element.attrib if k not in ("ID", "name", "_autoremap", *ins, *outs)]
    if unknown:
        raise InterchangeError(f"{here}: SubTree '{tree_id}' has no port '{unknown[0]}' in its model")
    name = element.get("name")
    return {"include": body, "name": name} if name else {"include": body}


def _loop(element: ET.Element, ctx: _Import, here: str) -> dict | None:
    """The standard-node form of ``while``/``until`` (see :func:`.export._loop`), or None if ``element``
    is not one."""
    kids = list(element)
    if element.tag != "Sequence" or len(kids) != 2 or kids[0].tag != "Script":
        return None
    start = _LOOP_START.match(kids[0].get("code", ""))
    stop = kids[1]
    if not start or stop.tag != "Fallback" or [k.tag for k in stop] != ["KeepRunningUntilFailure", "ScriptCondition"]:
        return None
    key, kind = start.groups()
    keep = list(stop[0])
    if stop[1].get("code") != f"{key}==false" or len(keep) != 1 or keep[0].tag != "Sequence" or len(keep[0]) != 2:
        return None
    condition, run = list(keep[0])
    if kind == "until":
        if condition.tag != "Inverter" or len(condition) != 1:
            return None
        condition = condition[0]
    parts = list(run)
    if run.tag != "Fallback" or len(parts) != 2 or parts[1].tag != "ForceFailure" or len(parts[1]) != 1:
        return None
    if parts[1][0].tag != "Script" or parts[1][0].get("code") != f"{key}:=true":
        return None
    body = {"condition": _node(condition, ctx, here), "child": _node(parts[0], ctx, here)}
    name = element.get("name")
    return {kind: body, "name": name} if name and name != kind else {kind: body}


def _shape(element: ET.Element) -> list:
    return [k.tag for k in element]


def _achieve(element: ET.Element, ctx: _Import, here: str) -> dict | None:
    """The standard-node form of ``achieve`` (see :func:`.export._achieve`), or None if ``element`` is not
    one: ``{achieve: {attempts, time_limit, target, look, check, confirm, child, set_down}}``."""
    kids = list(element)
    if element.tag != "Sequence" or _shape(element) != ["Script", "achieve_start", "Fallback"]:
        return None
    start = _ACHIEVE_START.match(kids[0].get("code", ""))
    if not start or start.group(1) != start.group(2):
        return None
    key = start.group(1)
    try:
        stop = kids[2]
        round_ = stop[0][0]
        look, choice, _ = list(round_)
        seen, fixing = list(choice)
        check, confirming, _, _ = list(seen)
        confirm = confirming[0]
        _, time_left, tried = list(fixing)
        fix, failed, set_down = tried[0][0], tried[1][0], tried[1][1][0]
    except (IndexError, ValueError):
        return None
    if _shape(stop) != ["KeepRunningUntilFailure", "ScriptCondition"] or stop[1].get("code") != f"{key}_met==true":
        return None
    if time_left.tag != "achieve_time_left" or failed.tag != "achieve_failed":
        return None
    body: dict[str, Any] = {"attempts": _int(failed, "attempts", here)}
    if time_left.get("time_limit") is not None:
        body["time_limit"] = from_port(time_left.get("time_limit"))
    target = BRACED.match(failed.get("target", ""))
    if target and target.group(1) != "target":
        body["target"] = target.group(1)
    for part, child in (("look", look), ("check", check), ("confirm", confirm), ("child", fix),
                        ("set_down", set_down)):
        body[part] = _node(child, ctx, here)
    name = element.get("name")
    return {"achieve": body, "name": name} if name and name != "achieve" else {"achieve": body}


def _node(element: ET.Element, ctx: _Import, where: str) -> Any:
    if element.tag in ("Action", "Condition", "Control", "Decorator") and element.get("ID"):
        # BT.CPP's explicit form <Action ID="pickup" .../> is <pickup .../>
        explicit = element
        element = ET.Element(explicit.get("ID"), {k: v for k, v in explicit.attrib.items() if k != "ID"})
        element.extend(list(explicit))
    tag, kids = element.tag, list(element)
    here = f"{where}/{tag}"
    name = element.get("name")

    def out(kind: str, body: Any) -> dict:
        return {kind: body, "name": name} if name else {kind: body}

    def child(i: int = 0) -> Any:
        if len(kids) <= i:
            raise InterchangeError(f"{here}: missing child {i + 1}")
        return _node(kids[i], ctx, here)

    if tag == "SubTree":
        return _include(element, ctx, here)
    loop = _loop(element, ctx, here) or _achieve(element, ctx, here)
    if loop is not None:
        return loop
    if tag == CUSTOM_ACHIEVE:
        body = {"attempts": _int(element, "attempts", here)}
        if element.get("time_limit") is not None:
            body["time_limit"] = from_port(element.get("time_limit"))
        target = BRACED.match(element.get("target", ""))
        if target and target.group(1) != "target":
            body["target"] = target.group(1)
        for i, part in enumerate(("look", "check", "confirm", "child", "set_down")):
            if i < len(kids):
                body[part] = child(i)
        return out("achieve", body)
    if tag in _COMPOSITES:
        kind, memory = _COMPOSITES[tag]
        children = [_node(k, ctx, here) for k in kids]
        return out(kind, children if memory else {"memory": False, "children": children})
    if tag == "Parallel":
        s, f, n = _int(element, "success_count", here), _int(element, "failure_count", here), len(kids)
        children = [_node(k, ctx, here) for k in kids]
        if (s, f) == (-1, 1):
            return out("parallel", children)
        if (s, f) == (1, 1):
            return out("parallel", {"policy": "one", "children": children})
        if 1 <= s <= n and f == n - s + 1:
            return out("parallel", {"success": s, "children": children})
        raise InterchangeError(f"{here}: success_count={s}, failure_count={f} over {n} children has no armbt form")
    if tag == "RetryUntilSuccessful":
        n = _int(element, "num_attempts", here)
        return out("retry", {"attempts": "forever" if isinstance(n, int) and n < 0 else n, "child": child()})
    if tag == "Repeat":
        n = _int(element, "num_cycles", here)
        return out("repeat", {"count": "forever" if isinstance(n, int) and n < 0 else n, "child": child()})
    if tag == "ForceSuccess" and len(kids) == 1 and kids[0].tag == "KeepRunningUntilFailure":
        return out("repeat_until_failure", _node(kids[0][0], ctx, here))
    if tag == "Timeout":
        return out("timeout", {"seconds": _seconds(element, "msec", here), "child": child()})
    if tag == "Delay":
        return out("delay", {"seconds": _seconds(element, "delay_msec", here), "child": child()})
    if tag == "Sleep":
        return out("wait", {"seconds": _seconds(element, "msec", here)})
    if tag in _DECORATORS:
        return out(_DECORATORS[tag], child())
    if tag == "RunOnce":
        if element.get("then_skip", "true") != "false":
            raise InterchangeError(f"{here}: RunOnce then_skip=true (SKIPPED afterwards) has no armbt form")
        return out("once", child())
    if tag in CUSTOM_LOOPS.values():
        return out(tag.lower(), {"condition": child(0), "child": child(1)})
    if tag == "IfThenElse":
        body = {"condition": child(0), "then": child(1)}
        if len(kids) > 2:
            body["else"] = child(2)
        return out("if", body)
    if re.match(r"^Switch[2-6]$", tag):
        return out("switch", _switch(element, kids, ctx, here))
    info = ctx.registry.get(tag)
    if info is None and tag not in ctx.leaves:
        raise InterchangeError(f"{here}: unknown node '{tag}' (not a BehaviorTree.CPP node armbt maps, nor a skill)")
    args = {}
    for k, v in element.attrib.items():
        if k == "name":
            continue
        if info is not None:  # a skill of this process: its own declaration
            k = param_name(k, info.params)
            param = info.params.get(k)
            key_param, string_param = param is not None and param.type == "key", param is not None and param.type in (
                "str",
                "choice",
            )
        else:  # declared by the file only (a skill of a module not imported here)
            key_param, string_param = ctx.leaves[tag].get(k, (False, False))
        args[k] = from_port(v, key_param=key_param, string_param=string_param)
    return out(tag, args)


def _switch(element: ET.Element, kids: list, ctx: _Import, here: str) -> dict:
    n = int(element.tag[-1])
    variable = BRACED.match(element.get("variable", ""))
    if not variable:
        raise InterchangeError(f"{here}: 'variable' must be a blackboard entry like {{mode}}")
    if len(kids) != n + 1:
        raise InterchangeError(f"{here}: <{element.tag}> needs {n + 1} children (the cases and a default)")
    cases = {element.get(f"case_{i + 1}", ""): _node(kids[i], ctx, here) for i in range(n) if not _filler(kids[i])}
    body = {"key": variable.group(1), "cases": cases}
    if not _filler(kids[n]):
        body["default"] = _node(kids[n], ctx, here)
    return body


def _filler(element: ET.Element) -> bool:
    """The AlwaysFailure the export puts where armbt's switch has no case or no default."""
    return element.tag == "AlwaysFailure" and element.get("name") == NO_CASE


def from_btcpp(text: str, registry: Registry | None = None, subtrees: dict | None = None) -> str:
    """BT.CPP v4 XML text -> the YAML text of an armbt tree file. Each ``<SubTree>`` becomes an include
    of a file of its own, whose YAML goes into ``subtrees`` (file name -> text; None: refused)."""
    registry = registry or REGISTRY
    check_xml(text)  # depth, size and DTD bounds before the recursive translation below
    try:
        root = ET.fromstring(text)
    except ET.ParseError as error:
        raise InterchangeError(f"not XML: {error}") from None
    if root.tag != "root" or root.get("BTCPP_format") != "4":
        raise InterchangeError('not a BehaviorTree.CPP v4 file (expected <root BTCPP_format="4">)')
    trees = root.findall("BehaviorTree")
    if not trees:
        raise InterchangeError("no <BehaviorTree> in the file")
    main = root.get("main_tree_to_execute")
    tree = next((t for t in trees if t.get("ID") == main), trees[0])
    if len(tree) != 1:
        raise InterchangeError(f"<BehaviorTree ID={tree.get('ID')!r}> must have exactly one child node")
    doc: dict[str, Any] = {"tree": tree.get("ID")}
    _header(tree, doc)
    doc["root"] = _node(tree[0], _Import(root, registry, subtrees), tree.get("ID"))
    return _dump(doc)
