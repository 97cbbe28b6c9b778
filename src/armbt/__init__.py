"""armbt: behaviour-tree tasks for tabletop robot arms.

The package layout follows DESIGN.md: ``model`` (arm data), ``kinematics`` (FK/IK), ``planning``
(motion recipes and trajectories), ``bt`` (the YAML tree language), ``skills`` (tree leaves),
``drivers`` (sim and real backends), ``vision``, ``trace`` and ``cli``.
"""

__version__ = "0.1.0"

from .bt.skill import REGISTRY as _REGISTRY  # noqa: E402  (after __version__, which the CLI reads)
from .skills import register as _register_skills  # noqa: E402

# the built-in leaves, registered once by the package that holds both the tree language and the skills
_register_skills(_REGISTRY)
