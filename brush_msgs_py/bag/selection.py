"""Topic selection options shared by `brush-cell record` and `brush-cell play`."""

from __future__ import annotations

import re

from brush_sim.errors import UserError

__all__ = ["check_regexes"]


def check_regexes(command: str, options: dict[str, str | None]) -> None:
    """Raise `UserError` for the first option (e.g. ``{"--regex": "[", ...}``) whose pattern does
    not compile; ``None`` values are options not given."""
    for option, pattern in options.items():
        if pattern is None:
            continue
        try:
            re.compile(pattern)
        except re.error as exc:
            raise UserError(f"{command}: {option} {pattern!r} is not a valid regex: {exc}") from None
