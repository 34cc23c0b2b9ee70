"""`brush-cell play BAG`: publish a bag's messages with their recorded timing.

Exit codes: 0 every selected message was published; 1 the bag is unreadable, nothing was
selected to play, or messages were lost to damage (what played is still published); 2 bad
arguments. Each failure ends with one line on stderr.
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from pathlib import Path

from brush_msgs_py.contract import NAMESPACE

__all__ = ["register", "run"]


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "play", help="play an MCAP bag (timing from log times, QoS from the bag)",
        description="Publish a bag's serialized messages with their recorded timing. "
                    "Space (in a terminal) or the ~/pause, ~/resume, ~/toggle_paused services "
                    "pause and resume.")
    p.add_argument("bag", type=Path, help="bag directory or .mcap file")
    p.add_argument("-r", "--rate", type=float, default=1.0, help="speed factor (default 1)")
    p.add_argument("-l", "--loop", action="store_true", help="play again and again")
    p.add_argument("--start-offset", type=float, default=0.0, help="skip this much bag time [s]")
    p.add_argument("--duration", type=float, help="play at most this much bag time [s]")
    p.add_argument("--topics", nargs="+", default=[], metavar="TOPIC", help="only these topics")
    p.add_argument("-e", "--regex", help="only topics whose name matches this regex")
    p.add_argument("--exclude", nargs="+", default=[], metavar="TOPIC", help="leave these out")
    p.add_argument("-x", "--exclude-regex", help="leave out topics matching this regex")
    p.add_argument("--remap", nargs="+", default=[], metavar="FROM:=TO", help="rename topics")
    p.add_argument("--clock", nargs="?", type=float, const=100.0, default=None, metavar="HZ",
                   help="publish /clock at HZ (default 100 Hz when given without a value)")
    p.add_argument("--start-paused", action="store_true", help="start paused")
    p.add_argument("--delay", type=float, default=0.5,
                   help="wait after creating publishers, for discovery [s] (default 0.5)")
    p.add_argument("--wait-for-subscribers", type=float, default=0.0, metavar="S",
                   help="then wait up to S seconds until every topic has a subscriber")
    p.add_argument("--namespace", default=NAMESPACE, help="namespace of contract keys")
    p.set_defaults(func=run)


def _remaps(items: list[str], namespace: str) -> tuple[tuple[str, str], ...]:
    from brush_nodes.commands._common import resolve_topic
    from brush_sim.errors import UserError

    out = []
    for item in items:
        if ":=" not in item:
            raise UserError(f"play: --remap {item!r}: expected FROM:=TO")
        a, b = item.split(":=", 1)
        out.append((resolve_topic(a, namespace), resolve_topic(b, namespace)))
    return tuple(out)


def _keyboard(player) -> None:
    """Space toggles pause while stdin is a terminal (cbreak mode, restored on exit)."""
    import termios
    import tty

    fd = sys.stdin.fileno()
    old = termios.tcgetattr(fd)
    try:
        tty.setcbreak(fd)
        while True:
            ch = sys.stdin.read(1)
            if not ch:
                return
            if ch == " ":
                player.toggle_paused()
                print("paused" if player.is_paused else "playing", file=sys.stderr, flush=True)
    except (OSError, ValueError):
        return
    finally:
        termios.tcsetattr(fd, termios.TCSADRAIN, old)


def run(args: argparse.Namespace) -> int:
    import rclpy

    from brush_nodes.commands._common import init_rclpy, resolve_topic
    from brush_nodes.player import Player, PlayerConfig

    config = PlayerConfig(
        bag=args.bag, rate=args.rate, loop=args.loop, start_offset=args.start_offset,
        duration=args.duration, topics=tuple(resolve_topic(t, args.namespace) for t in args.topics),
        regex=args.regex, exclude=tuple(resolve_topic(t, args.namespace) for t in args.exclude),
        exclude_regex=args.exclude_regex, remap=_remaps(args.remap, args.namespace),
        clock_hz=args.clock, start_paused=args.start_paused, delay=args.delay,
        wait_for_subscribers=args.wait_for_subscribers)
    ctx = init_rclpy()
    player = None

    def on_signal(_signum: int, _frame: object) -> None:
        if player is not None:
            player.stop()

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        player = Player(config, context=ctx)
        try:
            _check_playable(player, args.bag)
        except BaseException:
            player.close()  # its service thread must stop before rclpy shuts down
            raise
        for p in player.summary.problems:
            print(f"warning: {p}", file=sys.stderr)
        s = player.summary
        print(f"playing {args.bag}: {s.message_count} messages, {s.duration_s:.3f} s, "
              f"rate {args.rate}", file=sys.stderr, flush=True)
        if sys.stdin.isatty():
            threading.Thread(target=_keyboard, args=(player,), daemon=True).start()
        stats = player.play()
        player.close()
    finally:
        for sig, h in old.items():
            signal.signal(sig, h)
        if ctx.ok():
            rclpy.shutdown(context=ctx)
    for name, why in stats.skipped.items():
        print(f"skipped {name}: {why}", file=sys.stderr)
    for p in stats.problems[len(player.summary.problems):]:
        print(f"warning: {p}", file=sys.stderr)
    mean = stats.late_sum / stats.count * 1e3 if stats.count else 0.0
    print(f"published {stats.count} messages ({stats.loops} pass(es)); behind schedule: "
          f"mean {mean:.2f} ms, max {stats.late_max * 1e3:.2f} ms", file=sys.stderr)
    if stats.problems:
        lost = player.summary.lost_count
        print(f"failed: {args.bag} is damaged ({len(stats.problems)} problem(s) above"
              + (f", {lost} messages lost" if lost else "") + "); `brush-cell bag recover` rewrites "
              "what is readable", file=sys.stderr)
        return 1
    return 0


def _check_playable(player, bag: Path) -> None:
    """:class:`Failure` if the bag has nothing readable or nothing selected to publish."""
    from brush_sim.errors import Failure

    s = player.summary
    if not s.readable:
        raise Failure(f"bag {bag}: nothing readable ({s.problems[0]})")
    if not player.publishers:
        why = "; ".join(f"{n}: {w}" for n, w in player.stats.skipped.items()) or "no topic selected"
        raise Failure(f"bag {bag}: nothing to play ({why})")
    if sum(s.topics[n].message_count for n in player.publishers) == 0:
        raise Failure(f"bag {bag}: the selected topics hold no readable message")
