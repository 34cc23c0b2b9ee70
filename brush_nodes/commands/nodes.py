"""`brush-cell node KIND [--ros-args ...]` runs one node; `brush-cell nodes` lists them."""

from __future__ import annotations

import argparse

from brush_nodes.commands.launch import add_ros_args, parse_rest

__all__ = ["register"]


def register(subparsers: argparse._SubParsersAction) -> None:
    from brush_nodes.launcher import NODE_KINDS

    own = argparse.ArgumentParser(prog="brush-cell node KIND", add_help=False)
    p = subparsers.add_parser("node", help="run one brush node (same as its console script)",
                              description="Run one node in this process until SIGINT/SIGTERM.")
    p.add_argument("kind", choices=sorted(NODE_KINDS), help="node kind")
    add_ros_args(p, own)
    p.set_defaults(func=_run_node)
    q = subparsers.add_parser("nodes", help="list the nodes and their parameters")
    q.add_argument("kind", nargs="?", default=None, help="only this node kind")
    q.add_argument("--markdown", action="store_true", help="markdown tables (docs/nodes.md)")
    q.set_defaults(func=_list)


def _run_node(args: argparse.Namespace) -> int:
    import importlib

    from brush_nodes.launcher import NODE_KINDS

    from brush_nodes.node_common import node_help, wants_help

    module = importlib.import_module(NODE_KINDS[args.kind].split(":", 1)[0])
    if wants_help(list(args.rest or [])):
        print(node_help(module, f"brush-cell node {args.kind}"))
        return 0
    _, ros = parse_rest(args)
    return int(module.main(["brush-cell"] + ros) or 0)


def _list(args: argparse.Namespace) -> int:
    from brush_nodes.launcher import NODE_KINDS, node_specs
    from brush_nodes.params import describe_specs
    from brush_sim.errors import UserError

    kinds = [args.kind] if args.kind else list(NODE_KINDS)
    for kind in kinds:
        if kind not in NODE_KINDS:
            raise UserError(f"unknown node kind {kind!r}; known: {', '.join(NODE_KINDS)}")
        try:
            specs = node_specs(kind)
        except UserError as exc:
            print(f"## {kind}: not available ({exc})\n")
            continue
        if args.markdown:
            _markdown(kind, specs)
            continue
        print(f"## {kind} ({NODE_KINDS[kind]})")
        for name, typ, default, text in describe_specs(specs):
            print(f"  {name:22s} {typ:12s} {default:28s} {text}")
        print()
    return 0


def _markdown(kind: str, specs: tuple) -> None:
    print(f"#### `{kind}` parameters\n")
    print("| name | type | default | description |\n| --- | --- | --- | --- |")
    for s in specs:
        d = f"{s.default:g}" if isinstance(s.default, float) else repr(s.default)
        typ = s.kind.__name__ if s.kind is not list else f"list[{s.element.__name__}]"
        ro = " Start-up only." if s.read_only else ""
        text = s.text().replace("|", "/")
        print(f"| `{s.name}` | {typ} | `{d}` | {text}.{ro} |")
    print()
