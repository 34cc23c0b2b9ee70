"""Exceptions shared across brush_sim.

``UserError`` marks a problem with the user's input (a scene value, a file, an
option): the CLIs print its message without a traceback and exit with 2.
"""

from __future__ import annotations

__all__ = ["UserError", "UnstableTimeStepError"]


class UserError(Exception):
    """Bad input from the user; the message says what, where, and what is allowed."""


class UnstableTimeStepError(UserError):
    """A requested time step is above the computed stability limit."""
