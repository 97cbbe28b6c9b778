"""The built-in leaves of armbt trees: :data:`BUILTINS`, put into a registry by :func:`register`.

* motion: ``home``, ``sleep``, ``move_to``, ``open_gripper``, ``close_gripper``
* perception: ``calibrate``, ``detect``
* manipulation: ``pickup``, ``place``, ``unstack``
* logic: ``select_block``, ``plan_slot``, ``blocks_remaining``
* teach and repeat: ``replay`` (a recording from ``armbt teach``)

Blocks on the blackboard are plain dicts in the shape ``armbt scene --json`` prints:
``{"colour", "size", "position": [x, y, z_top], "yaw", "level"}`` (level 0 = on the board).
"""

from ..bt.skill import Registry
from . import logic, manipulation, motion, perception, replay

#: tree name -> skill class, every leaf armbt ships
BUILTINS = {
    "home": motion.Home,
    "sleep": motion.Sleep,
    "move_to": motion.MoveTo,
    "open_gripper": motion.OpenGripper,
    "close_gripper": motion.CloseGripper,
    "calibrate": perception.Calibrate,
    "detect": perception.Detect,
    "pickup": manipulation.Pickup,
    "place": manipulation.Place,
    "unstack": manipulation.Unstack,
    "select_block": logic.SelectBlock,
    "plan_slot": logic.PlanSlot,
    "blocks_remaining": logic.BlocksRemaining,
    "goal_met": logic.GoalMet,
    "replay": replay.Replay,
}


def register(registry: Registry) -> Registry:
    """Put the built-in leaves into ``registry`` (the ``armbt`` package does so for the default one)."""
    for name, cls in BUILTINS.items():
        registry.register(name, cls)
    return registry
