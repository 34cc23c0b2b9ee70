"""`brush-cell launch FILE.launch.yaml [NAME:=VALUE ...] [--mode single|multi] [--duration S]
[--ros-args ...]`."""

from __future__ import annotations

import argparse

__all__ = ["register", "split_ros_args", "add_ros_args"]


def split_ros_args(argv: list[str]) -> tuple[list[str], list[str]]:
    """(own arguments, ['--ros-args', ...]) of a command line."""
    if "--ros-args" in argv:
        i = argv.index("--ros-args")
        return argv[:i], argv[i:]
    return argv, []


def add_ros_args(parser: argparse.ArgumentParser, own: argparse.ArgumentParser) -> None:
    """Let ``parser`` take a trailing ``--ros-args ...``; options before it are parsed by ``own``."""
    parser.add_argument("rest", nargs=argparse.REMAINDER,
                        help="options above, then optionally --ros-args ... for rclpy")
    parser.set_defaults(_own_parser=own)


def parse_rest(args: argparse.Namespace) -> tuple[argparse.Namespace, list[str]]:
    """Parse the options that REMAINDER swallowed; returns (options, ros_args)."""
    own, ros = split_ros_args(list(args.rest or []))
    opts = args._own_parser.parse_args(own)
    return opts, ros


def _options(*, arguments: bool = False) -> argparse.ArgumentParser:
    o = argparse.ArgumentParser(prog="brush-cell launch CONFIG", add_help=False)
    o.add_argument("--mode", choices=("single", "multi"), default=None,
                   help="override the file's mode: one process with a MultiThreadedExecutor, "
                        "or one process per node")
    o.add_argument("--duration", type=float, default=None,
                   help="stop after this many wall seconds (default: the file's, 0 = until SIGINT)")
    if arguments:  # only where the trailing options are parsed (after CONFIG)
        o.add_argument("launch_arguments", nargs="*", default=[], metavar="NAME:=VALUE",
                       help="values of the file's arg entries (as ros2 launch takes them)")
    return o


def register(subparsers: argparse._SubParsersAction) -> None:
    own = _options()
    p = subparsers.add_parser(
        "launch", help="start the nodes of a launch file (one process or one per node)",
        parents=[own], conflict_handler="resolve",
        description="Start brush nodes from a ROS 2 YAML launch file (launch: arg / node entries, "
                    "see docs/nodes.md); NAME:=VALUE set its args. Everything after --ros-args "
                    "reaches every node (remaps, -p, --params-file).")
    p.add_argument("config", help="launch file (ROS 2 YAML launch format)")
    add_ros_args(p, _options(arguments=True))
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from brush_nodes.launch_file import parse_cli_args
    from brush_nodes.launcher import launch

    opts, ros = parse_rest(args)
    mode = opts.mode or args.mode
    duration = opts.duration if opts.duration is not None else args.duration
    arguments = parse_cli_args(list(opts.launch_arguments))
    return launch(args.config, mode=mode, duration=duration, ros_args=ros, arguments=arguments)
