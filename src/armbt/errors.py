"""Errors a user can cause, and the one rule about them.

Anything derived from :class:`ArmbtError` is the user's mistake or the world's state (a bad tree, an
unreachable target, a missing serial port), not a bug: the CLI prints its message on one line and exits
with ``exit_code`` -- never a traceback.
"""


class ArmbtError(Exception):
    """A problem the user can fix; printed as one line by the CLI."""

    exit_code = 1


class UsageError(ArmbtError):
    """The command line itself is wrong (exit code 2, like argparse)."""

    exit_code = 2


class DriverFault(ArmbtError):
    """A backend (sim or hardware) failed while running: the tree halts and the arm is made safe."""


class Unreachable(ArmbtError):
    """No inverse-kinematics candidate reaches a target within the joint limits."""

