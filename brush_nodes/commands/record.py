"""`brush-cell record`: record topics into an MCAP bag (rosbag2 Jazzy layout)."""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import signal
import sys
import time
from pathlib import Path

from brush_msgs_py.contract import NAMESPACE
from brush_sim.outputs import output_file

__all__ = ["register", "run"]


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "record", help="record topics into an MCAP bag (rosbag2 layout)",
        description="Record topics (raw CDR, any installed type) into BAG/BAG_0.mcap + "
                    "metadata.yaml. SIGINT/SIGTERM finish the file; a hard kill loses at most "
                    "the open chunk (<= --max-chunk-interval of data).")
    p.add_argument("topics", nargs="*", metavar="TOPIC",
                   help="topic names ('/x'), or contract keys ('wrench') under --namespace")
    p.add_argument("-a", "--all", action="store_true", help="record every topic")
    p.add_argument("-e", "--regex", help="record topics whose full name matches this regex")
    p.add_argument("--exclude", nargs="+", default=[], metavar="TOPIC", help="topics to leave out")
    p.add_argument("-x", "--exclude-regex", help="leave out topics matching this regex")
    p.add_argument("--include-hidden", action="store_true", help="also topics with a '/_' part")
    p.add_argument("-o", "--output", type=Path,
                   help="bag directory (default rosbag2_YYYY_MM_DD-HH_MM_SS)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing bag directory")
    p.add_argument("--tf-scene", default="seed1_round_brush", metavar="SCENE",
                   help="scene whose plate thickness the bag's /tf_static uses, where tf2_msgs is not "
                        "installed (docs/ros.md, Frames); '' = write no transforms")
    p.add_argument("--namespace", default=NAMESPACE, help="namespace of contract keys")
    p.add_argument("--compression", choices=["zstd", "lz4", "none"], default="zstd",
                   help="chunk compression: zstd (mcap's level 3, default), lz4 (faster, larger), none")
    p.add_argument("--chunk-size", default="1M", help="chunk size, e.g. 768k, 1M (default 1M)")
    p.add_argument("--max-chunk-interval", type=float, default=0.5,
                   help="close a chunk after this many seconds [s] (default 0.5)")
    p.add_argument("--split-size", help="start a new file after this size, e.g. 1G")
    p.add_argument("--split-duration", type=float, help="start a new file after this many s")
    p.add_argument("--duration", type=float, help="stop after this many seconds [s]")
    p.add_argument("--depth", type=int, default=10_000,
                   help="history depth per subscription [messages] (default 10000)")
    p.add_argument("--max-queue", default="1G", help="backlog before drops (default 1G)")
    p.add_argument("--use-sim-time", action="store_true", help="log times from /clock")
    p.add_argument("--stats-json", type=Path, help="write the per-topic counts here at the end")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import rclpy

    from brush_msgs_py.bag.writer import WriterOptions
    from brush_nodes.commands._common import init_rclpy, parse_size, resolve_topic
    from brush_nodes.recorder import Recorder, RecorderConfig

    if args.stats_json:  # found now, not after the recording
        output_file(args.stats_json, what="--stats-json")
    output = args.output or Path(_dt.datetime.now().strftime("rosbag2_%Y_%m_%d-%H_%M_%S"))
    writer = WriterOptions(compression=args.compression,
                           chunk_size=parse_size(args.chunk_size),
                           max_chunk_interval=args.max_chunk_interval,
                           split_size=parse_size(args.split_size) if args.split_size else None,
                           split_duration=args.split_duration)
    config = RecorderConfig(
        output=output, topics=tuple(resolve_topic(t, args.namespace) for t in args.topics),
        regex=args.regex, all_topics=args.all,
        exclude=tuple(resolve_topic(t, args.namespace) for t in args.exclude),
        exclude_regex=args.exclude_regex, include_hidden=args.include_hidden, depth=args.depth,
        max_queue_bytes=parse_size(args.max_queue), use_sim_time=args.use_sim_time,
        overwrite=args.overwrite, writer=writer, tf_scene=args.tf_scene)
    stop = {"signal": None}

    def on_signal(signum: int, _frame: object) -> None:
        stop["signal"] = signal.Signals(signum).name

    ctx = init_rclpy()
    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        rec = Recorder(config, context=ctx)
        print(f"recording into {output}/ (Ctrl-C to stop)", file=sys.stderr, flush=True)
        rec.spin(until=lambda: stop["signal"] is not None, duration=args.duration)
        stats = rec.stop()
        report = rec.report()
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        if ctx.ok():
            rclpy.shutdown(context=ctx)
    report["cpu_s"] = time.process_time()  # all threads of this process, start-up included
    if args.stats_json:
        args.stats_json.write_text(json.dumps(report, indent=2))
    _print_report(output, stats, report, stop["signal"])
    return 1 if report["error"] else 0


def _print_report(output: Path, stats: dict, report: dict, signame: str | None) -> None:
    why = f" ({signame})" if signame else ""
    print(f"stopped{why}; bag {output}/: {report['bytes'] / 1e6:.2f} MB", file=sys.stderr)
    width = max([len(n) for n in stats] + [5])
    print(f"{'topic':<{width}}  received  written  dropped (queue/lost/gaps/failed)",
          file=sys.stderr)
    for name, s in sorted(stats.items()):
        print(f"{name:<{width}}  {s.received:8d}  {s.written:7d}  {s.dropped:7d} "
              f"({s.queue}/{s.lost}/{s.gaps}/{s.failed})", file=sys.stderr)
    for name, why in report["skipped"].items():
        print(f"skipped {name}: {why}", file=sys.stderr)
    if report["error"]:
        print(f"error: {report['error']}", file=sys.stderr)
