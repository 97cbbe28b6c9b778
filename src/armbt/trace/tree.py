"""The behaviour tree in a recording: nodes indexed and named once, laid out as a graph, one state lane
per node, a log line per status transition (:class:`TreeLanes`, a part of :class:`~armbt.trace.Tracer`)."""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from .style import BLOCK_COLORS, STATUS_COLORS, STATUSES

_SAFE = re.compile(r"[^A-Za-z0-9_\-]+")


def _segment(name: str) -> str:
    """One entity-path segment from a node name (readable, no escaping needed)."""
    seg = _SAFE.sub("_", str(name)).strip("_")
    return seg or "node"


_STATUS_NAMES: dict = {}


def _status_name(status: Any) -> str:
    # called for every node on every tick: py_trees' Status members are cached by identity
    name = _STATUS_NAMES.get(status)
    if name is None:
        value = getattr(status, "value", status)
        name = str(value) if value is not None else "INVALID"
        if len(_STATUS_NAMES) < 16:
            _STATUS_NAMES[status] = name
    return name


def _get(obj: Any, *names: str, default: Any = None) -> Any:
    """First present field among ``names`` of a dict or an object."""
    for name in names:
        if isinstance(obj, dict):
            if name in obj and obj[name] is not None:
                return obj[name]
        else:
            value = getattr(obj, name, None)
            if value is not None:
                return value
    return default


def color_u32(color: Any, default: int = 0xC0C0C0FF) -> int:
    """A colour name, 0xRRGGBBAA int, (r, g, b[, a]) 0-255 ints or 0-1 floats -> 0xRRGGBBAA."""
    if color is None:
        return default
    if isinstance(color, (int, np.integer)) and not isinstance(color, bool):
        return int(color) & 0xFFFFFFFF
    if isinstance(color, str):
        return BLOCK_COLORS.get(color.strip().lower(), default)
    try:
        c = [float(v) for v in color]
    except TypeError:
        return default
    if len(c) not in (3, 4):
        return default
    if all(v <= 1.0 for v in c):
        c = [v * 255.0 for v in c]
    if len(c) == 3:
        c.append(255.0)
    r, g, b, a = (int(round(min(max(v, 0.0), 255.0))) for v in c)
    return (r << 24) | (g << 16) | (b << 8) | a


def node_reason(node: Any) -> str:
    """Why a node ended as it did: armbt skills set ``failure_reason``; else ``reason``; else py_trees' feedback."""
    for attr in ("failure_reason", "reason", "feedback_message"):
        value = getattr(node, attr, None)
        if value:
            return str(value)
    return ""


def node_kind(node: Any) -> str:
    """Skill name of a leaf (``skill_name`` of armbt skills) or the class name."""
    return getattr(node, "skill_name", "") or type(node).__name__


@dataclass
class _Node:
    node: Any
    path: str  # the node's place in the tree, e.g. "root/pick/retry" (unique; graph node id)
    parent: int  # index of the parent node, -1 for the root
    depth: int
    kind: str
    where: str
    is_leaf: bool
    label: str = ""  # what a person reads: the name, made unique with the tree file's line
    lane: str = ""  # entity path of the node's state lane, e.g. "tree/nodes/07_pickup"
    loop_condition: str = ""  # "while"/"until" for a loop's condition node, "in" for a node below one


def index_tree(root: Any) -> list[_Node]:
    """Pre-order list of a py_trees tree with unique paths, labels and state-lane entity paths."""
    out: list[_Node] = []
    try:
        from ..bt.nodes import While
    except Exception:  # pragma: no cover - bt is part of the package
        While = ()

    def visit(node: Any, parent: int, parent_path: str, depth: int, used: set, condition: str) -> None:
        seg = _segment(node.name)
        base, k = seg, 2
        while seg in used:
            seg = f"{base}_{k}"
            k += 1
        used.add(seg)
        path = f"{parent_path}/{seg}" if parent_path else seg
        children = list(getattr(node, "children", []) or [])
        child = getattr(node, "decorated", None)
        if not children and child is not None:
            children = [child]
        out.append(_Node(node, path, parent, depth, node_kind(node), str(getattr(node, "where", "") or ""),
                         not children, loop_condition=condition))
        me = len(out) - 1
        sibling_names: set = set()
        loop = ("until" if getattr(node, "until", False) else "while") if While and isinstance(node, While) else ""
        for i, c in enumerate(children):
            visit(c, me, path, depth + 1, sibling_names, loop if loop and i == 0 else "in" if condition else "")

    visit(root, -1, "", 0, set(), "")
    _name_nodes(out)
    return out


def _base_label(n: _Node) -> str:
    name = str(getattr(n.node, "name", "") or n.path.rsplit("/", 1)[-1])
    return name if n.kind in (name, type(n.node).__name__) else f"{name} [{n.kind}]"


def _name_nodes(nodes: list[_Node]) -> None:
    """Labels and lanes. A name used once is its own label; a repeated one ("detect" x3) gets the
    line of the tree file it comes from ("detect L26"), else its index. Lanes are flat entities
    numbered in tree order, so the state view lists them top-down like the file and each lane's
    title fits ("/tree/nodes/07_pickup" rather than the node's nested path)."""
    bases = [_base_label(n) for n in nodes]
    counts: dict[str, int] = {}
    for b in bases:
        counts[b] = counts.get(b, 0) + 1
    labels = []
    for i, (n, b) in enumerate(zip(nodes, bases)):
        line = n.where.rsplit(":", 2)[-2] if n.where.count(":") >= 2 else ""
        labels.append(b if counts[b] == 1 else f"{b} L{line}" if line.isdigit() else f"{b} #{i}")
    seen: dict[str, int] = {}
    for i, label in enumerate(labels):  # two nodes on one line (rare): keep labels unique anyway
        if labels.count(label) > 1:
            seen[label] = seen.get(label, 0) + 1
            labels[i] = f"{label} #{seen[label]}"
    width = len(str(max(len(nodes) - 1, 9)))
    for i, (n, label) in enumerate(zip(nodes, labels)):
        n.label = label
        n.lane = f"tree/nodes/{i:0{width}d}_{_segment(label)}"  # plain characters: the lane title is the path


def tree_layout(nodes: Sequence[_Node], dx: float = 115.0, dy: float = 34.0) -> np.ndarray:
    """(N, 2) positions for a tidy left-to-right drawing: depth along x, leaves evenly spaced down
    the view in tree order (as the file reads), each parent level with the middle of its children.
    Left to right because trees are wider than deep and the graph view is wider than tall: the
    drawing fills it at a larger scale, so the labels stay readable."""
    children: list[list[int]] = [[] for _ in nodes]
    for i, n in enumerate(nodes):
        if n.parent >= 0:
            children[n.parent].append(i)
    pos = np.zeros((len(nodes), 2))
    next_leaf = [0.0]

    def place(i: int) -> float:
        if not children[i]:
            y = next_leaf[0]
            next_leaf[0] += dy
        else:
            ys = [place(c) for c in children[i]]
            y = 0.5 * (ys[0] + ys[-1])
        pos[i] = (nodes[i].depth * dx, y)
        return y

    if nodes:
        place(0)
    return pos


class TreeLanes:
    """The :class:`~armbt.trace.Tracer`'s tree part: the graph, the lanes and the transition log."""

    def _index(self, root: Any) -> None:
        rr = self._rr
        self._nodes = index_tree(root)
        self._by_id = {id(n.node): i for i, n in enumerate(self._nodes)}
        self._last = [None] * len(self._nodes)
        self._graph_pos = tree_layout(self._nodes)
        cfg = rr.StateConfiguration(
            values=list(STATUSES),
            colors=np.array([STATUS_COLORS[s] for s in STATUSES], dtype=np.uint32),
        )
        for n in self._nodes:
            self.rec.log(n.lane, cfg, static=True)
        ids = [n.path for n in self._nodes]
        edges = [(self._nodes[n.parent].path, n.path) for n in self._nodes if n.parent >= 0]
        self.rec.log("tree/graph", rr.GraphEdges(edges, graph_type="directed"), static=True)
        # Only what never changes is static. The colours are logged on the timeline (the first
        # transitions, at the start tick, colour every node): a static colour column would shadow
        # every later one, and the graph would stay grey.
        self.rec.log("tree/graph", rr.GraphNodes(ids, positions=self._graph_pos,
                                                 labels=[n.label for n in self._nodes], show_labels=True),
                     static=True)

    def tree_snapshot(self, tick: int, robot_time: float, root: Any, *, halted: str | None = None) -> None:
        """Log node transitions only (no arm sample): e.g. after the runner halted the tree.

        ``halted``: why the run was cut short (a fault, Ctrl-C). Nodes that were RUNNING then and
        were reset by the halt are shown as ERROR with that reason, not as a quiet return to INVALID.
        """
        with self._lock:
            if self._closed or root is None:
                return
            if not self._nodes or root is not self._nodes[0].node:
                self._index(root)
            self._tree_transitions(int(tick), float(robot_time), halted=halted)

    def _tree_transitions(self, tick: int, robot_time: float, halted: str | None = None) -> str:
        rr = self._rr
        timed = False
        changed = False
        texts: list[tuple[str, str]] = []
        running_kind = ""
        nodes, last = self._nodes, self._last
        for i, n in enumerate(nodes):
            st = _status_name(n.node.status)
            if n.is_leaf and st == "RUNNING" and not running_kind:
                running_kind = n.kind
            prev = last[i]
            if halted is not None and prev == "RUNNING" and st == "INVALID":
                st = "ERROR"
            if st == prev:
                continue
            if not timed:
                self._set_time(tick, robot_time)
                timed = True
            last[i] = st
            changed = True
            self.rec.log(n.lane, rr.StateChange(state=st))
            if prev is None and st == "INVALID":
                continue  # the initial state of nodes not yet ticked: no log line
            texts.append(self._transition_line(n, prev or "INVALID", st, halted))
        if changed:
            self.rec.log("tree/graph", rr.GraphNodes.from_fields(colors=np.array(
                [STATUS_COLORS.get(s or "INVALID", STATUS_COLORS["INVALID"]) for s in last], dtype=np.uint32)))
        for text, level in texts:  # buffered: sent with the batch (one call), or at flush/close
            self._buf_text.append((int(tick), float(robot_time), text, level))
        return running_kind

    @staticmethod
    def _transition_line(n: _Node, prev: str, st: str, halted: str | None) -> tuple[str, str]:
        """The log line and level of one transition. A leaf's FAILURE is a WARN with its reason and
        place in the tree file, except within a loop's condition: there a FAILURE answers the loop's
        question (for ``while`` the loop ends as it should, for ``until`` it goes on)."""
        line = f"{n.label}: {prev} -> {st}"
        if st == "ERROR":
            return f"{line}: halted ({halted})" if halted else line, "WARN" if n.is_leaf else "INFO"
        if st == "FAILURE":
            reason = node_reason(n.node)
            if reason:
                line += f": {reason}"
            if n.where:
                line += f" ({n.where})"
            if n.loop_condition:
                ending = {"while": "the loop ends", "until": "the loop goes on"}.get(n.loop_condition)
                return f"{line}: {ending}" if ending else line, "INFO"
            return line, "WARN" if n.is_leaf else "INFO"
        if st in ("SUCCESS", "RUNNING"):
            return line, "INFO" if n.is_leaf else "DEBUG"
        return line, "DEBUG"
