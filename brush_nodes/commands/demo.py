"""`brush-cell demo`: LLTS emulator -> vision -> clamps -> twin <- robot emulator, recorded (see brush_nodes.demo)."""

from __future__ import annotations

import argparse

__all__ = ["register"]


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "demo", help="run the whole cell on an embedded default (about 1 min on 2 CPU cores, docs/nodes.md)",
        description="LLTS emulator -> vision node -> clamps -> twin node (reduced tool on CPU, the "
                    "scene's full tool with --device cuda) driven by the robot emulator, every topic "
                    "recorded to an MCAP bag; then a wall-time phase (the realtime twin on the wall "
                    "clock, the robot emulator plunging in real time); prints a summary and writes plots.")
    p.add_argument("--device", default="cpu", help="Warp device: cpu (default), cuda, cuda:N")
    p.add_argument("--out", default="out/demo", help="output directory (bag, plots, summary.json)")
    p.add_argument("--no-record", action="store_true", help="do not write a bag")
    p.add_argument("--patch-arc", type=float, default=None,
                   help="scanned arc of the body patch = the reduced tool on CPU [m] (default 0.012)")
    p.add_argument("--elements", type=int, default=None, help="elements per filament (default 8)")
    p.add_argument("--chunk", type=float, default=None, help="twin chunk [s sim] (default 2e-4)")
    p.add_argument("--timeout", type=float, default=None, help="wall-time limit [s] (default 900)")
    p.add_argument("--override", action="append", default=[], metavar="A.B=V",
                   help="extra scene override (repeatable)")
    p.add_argument("--no-wall-phase", action="store_true",
                   help="skip the wall-time phase (the realtime twin on the wall clock) after the sim-time chain")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from brush_nodes.demo import DemoConfig, run_demo, with_overrides

    cfg = with_overrides(DemoConfig(), out=Path(args.out), device=args.device,
                         record=not args.no_record, patch_arc=args.patch_arc,
                         elements_per_filament=args.elements, chunk=args.chunk,
                         timeout=args.timeout, extra_overrides=tuple(args.override) or None,
                         wall_phase=False if args.no_wall_phase else None)
    run_demo(cfg)
    return 0
