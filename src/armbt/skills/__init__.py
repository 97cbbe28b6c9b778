"""The built-in leaves of armbt trees (registered in :data:`armbt.bt.REGISTRY` on import).

* motion: ``home``, ``sleep``, ``move_to``, ``open_gripper``, ``close_gripper``
* perception: ``calibrate``, ``detect``
* manipulation: ``pickup``, ``place``, ``unstack``
* logic: ``select_block``, ``plan_slot``, ``blocks_remaining``
* teach and repeat: ``replay`` (a recording from ``armbt teach``)

Blocks on the blackboard are plain dicts in the shape ``armbt scene --json`` prints:
``{"colour", "size", "position": [x, y, z_top], "yaw", "level"}`` (level 0 = on the board).
"""

from . import logic, manipulation, motion, perception, replay  # noqa: F401  (registration side effects)
