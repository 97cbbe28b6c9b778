"""``achieve``: the goal-seeking loop -- look, compare the table with the tree's ``goal:``, fix one discrepancy,
look again, until the goal holds as seen, confirmed by a second look.

A tree declares its goal once (``goal: {event: event1}`` or ``goal: {layout: ...}``) and its body says how to
fix *one* discrepancy (pick the next block not in place and put it where the goal wants it). The loop does
the rest, whatever changed the table in between -- the tree's own fumble or a person moving a block::

    goal: {event: event1}
    root:
      sequence:
        - calibrate: {}
        - achieve:
            attempts: 3                     # failed fixes per block before the run gives up
            child: <fix one discrepancy>    # e.g. select_block misplaced -> pickup -> plan_slot -> place

Each round (children: look, check, confirm, fix, set_down):

1. **look** (``detect``) -- the block list the check and the fix plan from;
2. **check** (``goal_met`` on the tree's goal) -- SUCCESS: go to 3; FAILURE: go to 4;
3. **confirm** (a second look, by default ``detect`` again: free when the first was taken with the arm out of
   the view) and check again -- SUCCESS ends the loop with SUCCESS, else 4;
4. **fix** -- run the body once. Whatever it returns, the next round starts with a fresh look: a failure
   leads to a new plan from what is seen, never a blind retry of the old one (and that look parks the arm
   first, wherever the failure left it, so it hides nothing that came since);
5. **set down** (after a failed fix; by default ``set_down``: nothing to do unless the fingers still hold a
   block) -- a block the fix picked up and could not put where it belongs goes back on the table, so the
   next look sees it and no pickup opens the fingers over the board with it.

It ends with FAILURE, naming why, when one block's fixes failed ``attempts`` times (the block the body
chose -- its ``target`` -- or, when it wrote none, the node that failed), when ``3 x attempts`` fixes in a
row failed, or when the goal's time limit (the event's, or ``time_limit``) has passed with the goal unmet.
"""

from __future__ import annotations

import typing

import py_trees
from py_trees.common import Status

from .kinds import NodeKind, node_kind
from .nodes import end_tick
from .skill import Param, RunContext
from .source import Val
from .spec import NodeSpec

#: fixes in a row that may fail (any blocks) per allowed attempt of one block, before the loop gives up
IN_A_ROW = 3


def _label(value) -> str | None:
    """A block's name from a blackboard value (a block dict), for the per-block attempt count."""
    if isinstance(value, dict) and "colour" in value:  # by colour and size: a block moved is the same block
        return f"{value.get('colour')} {value.get('size')} block"
    return None


class Achieve(py_trees.composites.Composite):
    """Children [look, check, confirm, fix, set_down]; see the module docstring for what each tick does."""

    def __init__(self, name: str, children: list, context: RunContext, *, attempts: int = 3,
                 time_limit: float | None = None, target: str = "target", where: str = ""):
        super().__init__(name=name, children=children)
        self.context = context
        self.attempts = int(attempts)
        self.time_limit = time_limit
        self.target = target
        self.where = where
        self.started: float | None = None  # backend time of the first round (the time limit counts from it)

    def initialise(self) -> None:
        if hasattr(self.children[1], "records"):
            self.children[1].records = False
        self.phase = "look"
        self.failed: dict[str, int] = {}  # per block (or failing node): fixes that failed
        self.in_a_row = 0
        self.unmet = ""  # the check's last reason
        self.fix_tick = 0
        if self.started is None:
            self.started = self.context.clock.now()

    def _give_up(self, reason: str) -> Status:
        self.feedback_message = reason
        self.context.record_failure(self, reason)
        return Status.FAILURE

    def _after_fix(self, fix) -> Status | None:
        """Account for a finished fix; a FAILURE status when the loop gives up."""
        if fix.status == Status.SUCCESS:
            self.in_a_row = 0
            return None
        failures = self.context.failures
        last = failures[-1] if failures and failures[-1]["tick"] >= self.fix_tick else None
        key = _label(self.context.blackboard.get(self.target)) if self.target_written() else None
        if key is None:
            key = f"{last['node']} ({last['where']})" if last else fix.name
        self.failed[key] = self.failed.get(key, 0) + 1
        self.in_a_row += 1
        why = f": {last['reason']}" if last else ""
        if self.failed[key] >= self.attempts:
            return self._give_up(f"goal not met -- {self.failed[key]} attempts at the {key} failed (last{why})"
                                 f"{'; ' + self.unmet if self.unmet else ''}")
        if self.in_a_row >= IN_A_ROW * self.attempts:
            return self._give_up(f"goal not met -- {self.in_a_row} fixes in a row failed (last{why})"
                                 f"{'; ' + self.unmet if self.unmet else ''}")
        return None

    def target_written(self) -> bool:
        return self.context.blackboard.get(self.target) is not None

    def tick(self) -> typing.Iterator[py_trees.behaviour.Behaviour]:
        if self.status != Status.RUNNING:
            self.initialise()
        look, check, confirm, fix, set_down = self.children
        new_status = Status.RUNNING
        while new_status == Status.RUNNING:
            node = {"look": look, "check": check, "confirm": confirm, "recheck": check, "fix": fix,
                    "set_down": set_down}[self.phase]
            self.current_child = node
            if self.phase == "look" and node.status != Status.RUNNING:
                # after a failed fix the arm may be anywhere over the board (a grasp that closed on nothing,
                # say): the look parks, and sees what came where the arm stands
                for looking in node.iterate():
                    if hasattr(looking, "full_view"):
                        looking.full_view = fix.status == Status.FAILURE
            yield from node.tick()
            if node.status == Status.RUNNING:
                break
            if self.phase == "look":
                if node.status == Status.FAILURE:
                    new_status = self._give_up(f"goal not checked: the look failed ({node.feedback_message})")
                else:
                    self.phase = "check"
                    if hasattr(check, "after_failed_fix"):  # a drop in the block count may be the arm's doing
                        check.after_failed_fix = fix.status == Status.FAILURE
            elif self.phase in ("check", "recheck"):
                if node.status == Status.SUCCESS:
                    if self.phase == "recheck":
                        new_status = Status.SUCCESS
                        self.feedback_message = f"goal met, seen twice ({node.feedback_message})"
                    else:
                        self.phase = "confirm"
                    continue
                self.unmet = node.feedback_message
                now = self.context.clock.now()
                if self.time_limit is not None and now - self.started >= self.time_limit - 1e-9:
                    new_status = self._give_up(f"the time limit of {self.time_limit:g} s has passed with the goal "
                                               f"unmet ({self.unmet})")
                    continue
                self.phase = "fix"
                self.context.blackboard.pop(self.target, None)  # what the fix chooses now, not an earlier round's
                self.fix_tick = self.context.tick
            elif self.phase == "confirm":
                if node.status == Status.FAILURE:
                    new_status = self._give_up(f"goal not confirmed: the second look failed ({node.feedback_message})")
                else:
                    self.phase = "recheck"
            elif self.phase == "fix":
                verdict = self._after_fix(node)
                if verdict is not None:
                    new_status = verdict
                    continue
                if node.status == Status.FAILURE:
                    self.phase = "set_down"
                    continue
                self.phase = "look"
                # the next round on the next tick, asked for now (as a loop does)
                self.context.wake_at(self.context.clock.now())
                break
            elif self.phase == "set_down":  # its failure is its own record; the next look sees what it left
                self.phase = "look"
                # the next round on the next tick, asked for now (as a loop does)
                self.context.wake_at(self.context.clock.now())
                break
        yield from end_tick(self, new_status)


# ---------------------------------------------------------------------------------------------- loading
PARAMS = [
    Param("attempts", "int", default=3, range=(1, 100), doc="failed fixes of one block before FAILURE"),
    Param("time_limit", "float", unit="s", default=None, range=(0.0, None),
          doc="give up when this much backend time has passed with the goal unmet (default: the event's)"),
    Param("target", "key", default="target", doc="blackboard key the fix writes the block it works on to"),
]
#: the keys of ``achieve:`` besides its parameters: the fix (``child``) and the optional look/check/confirm/set_down
#: nodes
PARTS = ("look", "check", "confirm", "child", "set_down")


def checkable(goal: dict | None) -> bool:
    """Whether ``goal_met: {goal: ...}`` can check a tree's ``goal:`` as the camera sees the table: a layout goal
    (one part or ``all:``), or an event's with a goal layout. Else the tree gives ``achieve`` its ``check:``."""
    if not goal:
        return False
    if "event" not in goal:
        return True
    from .. import events

    return getattr(events.get(goal["event"]), "goal_layout", None) is not None


def goal_time_limit(goal: dict | None) -> float | None:
    """The event's time limit (s) of a ``goal: {event: ...}``, else None."""
    if not goal or "event" not in goal:
        return None
    from .. import events

    return events.get(goal["event"]).time_limit


def load(loader, body, name, loc, scope):
    """The loader's reading of ``achieve: {attempts, time_limit, target, look, check, confirm, child, set_down}``:
    its NodeSpec with children [look, check, confirm, child, set_down], or None after a problem. Without
    ``look``/``confirm`` they are ``detect: {}``; without ``check`` it is ``goal_met`` on the tree's goal; without
    ``set_down`` it is ``set_down: {}``."""
    schema = PARAMS
    if body is None or body.kind != "map" or "child" not in body.items:
        loader.problem(loc, "'achieve' takes {child: <node fixing one discrepancy>} (and attempts, look, check, "
                            "confirm, set_down, time_limit)")
        return None
    args = loader.args("achieve", schema, body, scope, skip=PARTS)
    if "check" not in body.items and not checkable(loader.goal):
        loader.problem(loc, "'achieve' checks the tree's goal: -- give the tree a goal (e.g. goal: {event: event1}) "
                            "or achieve a check: node")
        return None
    if args.get("time_limit") is None:
        args["time_limit"] = goal_time_limit(loader.goal)

    def val(value) -> Val:  # a plain value as the loader's located YAML value (at the achieve)
        if isinstance(value, dict):
            return Val("map", loc, items={k: val(v) for k, v in value.items()}, keys=dict.fromkeys(value, loc))
        if isinstance(value, (list, tuple)):
            return Val("seq", loc, items=[val(v) for v in value])
        return Val("scalar", loc, value=value)

    check = body.items.get("check") or val({"goal_met": {}})  # on the tree's goal, which the run's context holds
    children = [loader.node(body.items.get("look") or val({"detect": {}}), scope), loader.node(check, scope)]
    children += [loader.node(body.items.get("confirm") or val({"detect": {}}), scope),
                 loader.node(body.items["child"], scope),
                 loader.node(body.items.get("set_down") or val({"set_down": {}}), scope)]
    if any(c is None for c in children):
        return None
    entry = scope.key(args["target"])
    return NodeSpec("achieve", name or "achieve", loc, args, children,
                    keys={"target": entry} if entry != args["target"] else {})


@node_kind
class AchieveKind(NodeKind):
    """``achieve: {child, attempts, time_limit, target, look, check, confirm, set_down}``: seek the tree's goal."""

    word = "achieve"
    params = PARAMS
    description = "look, check the tree's goal, fix one discrepancy (child), look again, until the goal holds twice"

    def load(self, loader, written_as, body, name, loc, scope):
        return load(loader, body, name, loc, scope)

    def build(self, spec, kids, ctx, where):
        a = spec.args
        return Achieve(spec.name, kids, ctx, attempts=a["attempts"], time_limit=a["time_limit"],
                       target=spec.keys.get("target", a["target"]), where=where)

    def body_schema(self, node, args):
        schema = args(PARAMS, {"look": node, "check": node, "confirm": node, "child": node, "set_down": node})
        schema["required"] = ["child"]
        return schema
