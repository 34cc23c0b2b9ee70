"""`brush-sim`: the offline (ROS-free) command line; one module per sub-command in
:mod:`brush_sim.commands`, discovered by :mod:`brush_sim.cli_base`."""

from __future__ import annotations

import argparse
import sys

from brush_sim import commands
from brush_sim.cli_base import build_parser as _build, run_main

__all__ = ["main", "build_parser"]


def build_parser() -> argparse.ArgumentParser:
    return _build(prog="brush-sim", description="Brush cell digital twin, offline tools (no ROS needed).",
                  package=commands)


def main(argv: list[str] | None = None) -> int:
    return run_main("brush-sim", build_parser, argv)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
