"""armbt: behaviour-tree tasks for tabletop robot arms.

The package layout follows DESIGN.md: ``model`` (arm data), ``kinematics`` (FK/IK), ``planning``
(motion recipes and trajectories), ``bt`` (the YAML tree language), ``skills`` (tree leaves),
``drivers`` (sim and real backends), ``vision``, ``trace`` and ``cli``.
"""

__version__ = "0.1.0"
