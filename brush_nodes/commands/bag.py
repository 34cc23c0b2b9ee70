"""`brush-cell bag info|check|recover BAG`: inspect, verify (with rosbags) and repair bags.

Exit codes (one line on stderr for each failure): 0 the bag is sound / the copy is written;
1 the bag has problems (damage, lost messages, metadata errors: info and check list them) or
nothing of it is readable (recover and copy then write nothing); 2 bad arguments (no such path,
not a .mcap file or a bag directory).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from brush_msgs_py.contract import NAMESPACE

__all__ = ["register"]


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("bag", help="inspect, check or recover MCAP bags",
                              description="Bag tools: info, check (independent rosbags reader), "
                                          "recover (rewrite what is readable of a damaged bag).")
    sub = p.add_subparsers(dest="bag_command", metavar="ACTION")
    info = sub.add_parser("info", help="topics, types, counts, duration, rates, size, problems")
    info.add_argument("bag", type=Path, help="bag directory or .mcap file")
    info.set_defaults(func=run_info)
    check = sub.add_parser("check", help="read every message with rosbags; report failures")
    check.add_argument("bag", type=Path, help="bag directory or .mcap file")
    check.set_defaults(func=run_check)
    rec = sub.add_parser("recover", help="rewrite the readable part of a damaged bag")
    rec.add_argument("bag", type=Path, help="damaged bag directory or .mcap file")
    rec.add_argument("-o", "--output", type=Path, help="new bag (default BAG_recovered)")
    rec.add_argument("--overwrite", action="store_true", help="replace an existing output")
    rec.set_defaults(func=run_recover)
    cp = sub.add_parser("copy", help="copy a bag, leaving out topics (e.g. to make a sample)")
    cp.add_argument("bag", type=Path, help="source bag directory or .mcap file")
    cp.add_argument("-o", "--output", type=Path, required=True, help="new bag directory")
    cp.add_argument("--exclude", nargs="+", default=[], metavar="TOPIC", help="topics to leave out")
    cp.add_argument("-x", "--exclude-regex", help="leave out topics matching this regex")
    cp.add_argument("--namespace", default=NAMESPACE, help="namespace of contract keys")
    cp.add_argument("--overwrite", action="store_true", help="replace an existing output")
    cp.set_defaults(func=run_copy)
    sample = sub.add_parser("sample", help="remake a sample bag of bags/ (see bags/README.md)")
    sample.add_argument("kind", choices=["llts"], help="llts: a synthetic LLTS scan")
    sample.add_argument("-o", "--output", type=Path, default=Path("bags/llts_scan"))
    sample.add_argument("--seed", type=int, default=0)
    sample.add_argument("--overwrite", action="store_true")
    sample.set_defaults(func=run_sample)
    p.set_defaults(func=lambda _a: (p.print_help(), 2)[1])


def run_sample(args: argparse.Namespace) -> int:
    from brush_nodes.bag_samples import make_llts_sample

    info = make_llts_sample(args.output, seed=args.seed, overwrite=args.overwrite)
    print(f"wrote {info['bag']}/ ({info['profiles']} profiles x {info['points']} points at "
          f"{info['line_rate_hz']:.1f} Hz, {info['bytes'] / 1e6:.2f} MB) and {info['truth']} "
          f"({info['clamps']} clamps)")
    return 0


def run_info(args: argparse.Namespace) -> int:
    from brush_msgs_py.bag.inspect import format_info
    from brush_msgs_py.bag.reader import BagReader

    summary = _readable_summary(BagReader(args.bag))
    print(format_info(summary))
    if summary.problems:
        print(f"problems: {args.bag} has {len(summary.problems)} problem(s), listed above"
              + (f"; {summary.lost_count} messages lost" if summary.lost_count else ""), file=sys.stderr)
        return 1
    return 0


def _readable_summary(reader):
    """The reader's summary; :class:`Failure` when no file of the bag is MCAP at all."""
    from brush_sim.errors import Failure

    summary = reader.summary()
    if not summary.readable:
        raise Failure(f"bag {reader.path}: nothing readable ({summary.problems[0]})")
    return summary


def run_check(args: argparse.Namespace) -> int:
    from brush_msgs_py.bag.inspect import check_bag
    from brush_msgs_py.bag.reader import BagReader

    _readable_summary(BagReader(args.bag))
    res = check_bag(args.bag)
    total = sum(res.read.values())
    for topic in sorted(res.read):
        pad = res.padded.get(topic, 0)
        note = (f" ({pad} with <= 8 trailing bytes, which rosbags calls a size mismatch)"
                if pad else "")
        print(f"  {topic}: {res.read[topic]} read, {res.failed.get(topic, 0)} failed{note}")
    for p in res.problems:
        print(f"problem: {p}")
    verdict = "OK" if res.ok else "PROBLEMS"
    print(f"{verdict}: rosbags read and deserialized {total} messages of {args.bag}")
    return 0 if res.ok else 1


def run_recover(args: argparse.Namespace) -> int:
    from brush_msgs_py.bag.inspect import recover_bag

    src = Path(args.bag)
    out = args.output or src.with_name(f"{src.stem if src.is_file() else src.name}_recovered")
    n, problems = recover_bag(src, out, overwrite=args.overwrite)
    for p in problems:
        print(f"damage: {p}", file=sys.stderr)
    print(f"recovered {n} messages into {out}/" + (f" ({len(problems)} damaged part(s) left out, "
                                                   "listed above)" if problems else ""))
    return 0


def run_copy(args: argparse.Namespace) -> int:
    import re

    from brush_msgs_py.bag.inspect import recover_bag
    from brush_nodes.commands._common import resolve_topic

    drop = {resolve_topic(t, args.namespace) for t in args.exclude}
    rx = re.compile(args.exclude_regex) if args.exclude_regex else None

    def keep(name: str) -> bool:
        return name not in drop and not (rx and rx.fullmatch(name))

    n, problems = recover_bag(args.bag, args.output, overwrite=args.overwrite, select=keep)
    for p in problems:
        print(f"damage: {p}", file=sys.stderr)
    print(f"copied {n} messages into {args.output}/")
    return 0
