"""`brush-cell`: the ROS 2 command line (launch, nodes, record, play, bag); one module per
sub-command in :mod:`brush_nodes.commands`, discovered by :mod:`brush_sim.cli_base`."""

from __future__ import annotations

import argparse
import sys

from brush_nodes import commands
from brush_sim.cli_base import build_parser as _build, run_main

__all__ = ["main", "build_parser"]


def build_parser() -> argparse.ArgumentParser:
    return _build(prog="brush-cell", description="Brush cell ROS 2 side: nodes, launcher, MCAP record/play/inspect.",
                  package=commands)


def main(argv: list[str] | None = None) -> int:
    return run_main("brush-cell", build_parser, argv)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
