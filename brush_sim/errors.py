"""Exceptions shared across brush_sim.

``UserError`` marks a problem with the user's input (a scene value, a file, an option): the CLIs
print its message without a traceback and exit with 2. ``ParameterError`` is a ``UserError`` about
one named core parameter; the core names it as the library does (``max_time``, ``device``,
``sector_deg``) and each front end shows its own name for it (the CLI flag ``--max-time``, the
ROS parameter ``max_time``). ``Failure`` marks a command that ran but could not do what it was
asked (a bag with nothing readable, nothing to play): exit 1, one line.
"""

from __future__ import annotations

__all__ = ["UserError", "ParameterError", "UnstableTimeStepError", "Failure"]


class UserError(Exception):
    """Bad input from the user; the message says what, where, and what is allowed."""


class ParameterError(UserError):
    """A bad value of the core parameter ``parameter``; ``message`` follows the parameter's name."""

    def __init__(self, parameter: str, message: str) -> None:
        self.parameter = parameter
        self.message = message
        super().__init__(f"{parameter} {message}")

    def renamed(self, name: str) -> str:
        """The message with the parameter shown as ``name`` (a flag, a ROS parameter)."""
        return f"{name} {self.message}"


class UnstableTimeStepError(UserError):
    """A requested time step is above the computed stability limit."""


class Failure(Exception):
    """A command ran but failed at what it was asked to do (not bad input); CLIs exit 1."""
