"""`brush-cell view`: a live Foxglove view of the cell (WebSocket server, brush_nodes.view)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from brush_msgs_py.contract import NAMESPACE

__all__ = ["register", "run", "write_layouts"]

LAYOUT_DIR = Path(__file__).resolve().parents[1] / "layouts"
"""Where the shipped layouts live (brush_nodes/layouts/)."""


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "view", help="live Foxglove view: wrench plot, contact/pressure maps, filaments in 3D, metrics",
        description="Serve the cell's topics to Foxglove (open 'Foxglove WebSocket' at the printed "
                    "address; layout: brush_nodes/layouts/brush_cell_live.json). Listens on 127.0.0.1 "
                    "unless --host is given. Read-only: clients cannot publish, call services or "
                    "set parameters, except with --allow-client-publish (docs/ros.md).")
    p.add_argument("--host", default="127.0.0.1",
                   help="address to listen on (default 127.0.0.1; 0.0.0.0 exposes the view to the network)")
    p.add_argument("--port", type=int, default=8765, help="TCP port (default 8765; 0 = any free port)")
    p.add_argument("--scene", default="seed1_round_brush",
                   help="scene of the workpiece drawn in 3D (plate size, thickness, orientation)")
    p.add_argument("--namespace", default=NAMESPACE, help="namespace of the cell's topics")
    p.add_argument("--duration", type=float, default=0.0, help="stop after S wall seconds (0 = until SIGINT)")
    p.add_argument("--max-wrench-rate", type=float, default=1000.0, metavar="HZ",
                   help="wrench samples per wall second sent to the plot (1000; 0 = all)")
    p.add_argument("--max-map-rate", type=float, default=5.0, metavar="HZ",
                   help="map images per wall second (5; 0 = every map)")
    p.add_argument("--allow-client-publish", action="store_true",
                   help="let clients publish spindle speed commands (JSON {\"data\": rad/s} on "
                        "spindle/speed_cmd); nothing else")
    p.add_argument("--write-layouts", type=Path, metavar="DIR",
                   help="write the live and bag layouts (JSON) to DIR and exit")
    p.set_defaults(func=run)


def write_layouts(out: Path, namespace: str = NAMESPACE) -> list[Path]:
    """brush_cell_live.json and brush_cell_bag.json in ``out``."""
    from brush_nodes.view import layout

    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for kind in ("live", "bag"):
        path = out / f"brush_cell_{kind}.json"
        text = json.dumps(json.loads(layout(kind, namespace).to_json()), indent=1)
        path.write_text(text + "\n")
        paths.append(path)
    return paths


def run(args: argparse.Namespace) -> int:
    from brush_sim.errors import UserError

    if args.write_layouts is not None:
        for path in write_layouts(args.write_layouts, args.namespace):
            print(path)
        return 0
    if not 0 <= args.port <= 65535:
        raise UserError(f"view: --port {args.port}: expected 0..65535")
    if not (args.max_wrench_rate >= 0 and args.max_map_rate >= 0):
        raise UserError("view: --max-wrench-rate and --max-map-rate must be >= 0 Hz")
    if not args.duration >= 0:
        raise UserError(f"view: --duration {args.duration}: must be >= 0 s")
    import rclpy

    from brush_nodes.commands._common import init_rclpy
    from brush_nodes.spin import spin_until_signal
    from brush_nodes.view import SpindleCommandListener, ViewNode, serve
    from brush_sim.process import program_from_scene
    from brush_sim.scene import load_scene

    scene = load_scene(args.scene)
    wp = scene.workpiece
    ctx = init_rclpy()
    node = None
    server = None
    try:
        node = ViewNode(plate=(wp.size[0], wp.size[1], wp.thickness),
                        orientation=program_from_scene(scene).orientation_xyzw,
                        namespace=args.namespace, context=ctx, max_wrench_rate=args.max_wrench_rate,
                        max_map_rate=args.max_map_rate)
        listener = SpindleCommandListener(node) if args.allow_client_publish else None
        try:
            server = serve(host=args.host, port=args.port, listener=listener)
        except Exception as exc:  # address in use, bad host
            raise UserError(f"view: cannot listen on {args.host}:{args.port}: {exc}") from None
        mode = "client publishing of spindle/speed_cmd allowed" if listener else "read-only"
        print(f"brush-cell view: foxglove websocket on ws://{args.host}:{server.port} ({mode}); "
              f"layout {LAYOUT_DIR / 'brush_cell_live.json'}", flush=True)
        why = spin_until_signal([node], threads=2, context=ctx, duration=args.duration)
        print(f"brush-cell view: stopping ({why}); sent " + ", ".join(
            f"{k} {v}" for k, v in node.counts.items()), flush=True)
        return 0
    finally:
        if server is not None:
            server.stop()
        if node is not None:
            node.destroy_node()
        if ctx.ok():
            rclpy.shutdown(context=ctx)
