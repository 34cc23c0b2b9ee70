"""Pieces every brush node shares: contract publishers, rejected-input log, diagnostics, main().

Topics are created with the contract's relative names (``TOPICS[key].name``) so
the node namespace (default ``/brush_cell``) and ``--ros-args -r`` remaps apply;
``/clock`` is absolute. QoS always comes from :func:`brush_msgs_py.contract.qos_profile`.
"""

from __future__ import annotations

import os
import sys
import threading
import time
from collections.abc import Callable
from typing import Any

from brush_msgs_py.contract import (NAMESPACE, TOPICS, message_class, qos_profile,
                                    qos_profile_for_class)

__all__ = ["node_kwargs", "make_publisher", "make_subscription", "RejectLog", "diagnostic_status",
           "run_node", "sim_seconds", "init_ros", "node_help", "wants_help"]


def node_kwargs(*, context: Any = None, namespace: str | None = None,
                parameter_overrides: list | None = None, cli_args: list[str] | None = None) -> dict:
    """Keyword arguments for ``Node.__init__`` with the brush defaults (namespace /brush_cell)."""
    kw: dict[str, Any] = {"namespace": NAMESPACE if namespace is None else namespace}
    if context is not None:
        kw["context"] = context
    if parameter_overrides:
        kw["parameter_overrides"] = list(parameter_overrides)
    if cli_args:
        kw["cli_args"] = list(cli_args)
    return kw


def _qos(key: str, depth: int | None) -> Any:
    return qos_profile(key) if depth is None else qos_profile_for_class(TOPICS[key].qos, depth=depth)


def make_publisher(node: Any, key: str, *, depth: int | None = None, **kwargs: Any) -> Any:
    """A publisher for contract topic ``key`` (type, relative name and QoS class from the
    contract; ``depth`` deepens the history for bursts)."""
    return node.create_publisher(message_class(key), TOPICS[key].name, _qos(key, depth), **kwargs)


def make_subscription(node: Any, key: str, callback: Callable, *, depth: int | None = None,
                      **kwargs: Any) -> Any:
    """A subscription to contract topic ``key`` (``depth`` deepens the local queue)."""
    return node.create_subscription(message_class(key), TOPICS[key].name, callback,
                                    _qos(key, depth), **kwargs)


def sim_seconds(stamp: Any) -> float:
    """Seconds [s] of a ``builtin_interfaces/Time`` (or rclpy Time)."""
    if hasattr(stamp, "nanoseconds"):
        return stamp.nanoseconds * 1e-9
    return float(stamp.sec) + 1e-9 * float(stamp.nanosec)


class RejectLog:
    """Counts refused inputs per source and warns at most once per ``period`` wall seconds each.

    ``reject(source, reason)`` logs a throttled warning; ``values()`` gives
    ``(key, value)`` pairs for a diagnostic entry (count and last reason per source);
    ``recent(window)`` the sources refused within the last ``window`` wall seconds (the
    diagnostics level recovers once a source stops being refused).
    Thread-safe: the twin's worker and the executor both report here.
    """

    def __init__(self, logger: Any, *, period: float = 2.0, clock: Callable[[], float] = time.monotonic):
        self._logger = logger
        self._period = period
        self._clock = clock
        self._lock = threading.Lock()
        self.counts: dict[str, int] = {}
        self.last: dict[str, str] = {}
        self.when: dict[str, float] = {}
        self._warned: dict[str, float] = {}

    def reject(self, source: str, reason: str) -> None:
        now = self._clock()
        with self._lock:
            self.counts[source] = self.counts.get(source, 0) + 1
            self.last[source] = reason
            self.when[source] = now
            due = now - self._warned.get(source, -1e9) >= self._period
            if due:
                self._warned[source] = now
            count = self.counts[source]
        if due:
            self._logger.warning(f"rejected {source} (#{count}): {reason}")

    @property
    def total(self) -> int:
        with self._lock:
            return sum(self.counts.values())

    def recent(self, window: float) -> dict[str, str]:
        """{source: last reason} of the sources refused within the last ``window`` wall seconds."""
        now = self._clock()
        with self._lock:
            return {s: self.last[s] for s, t in self.when.items() if now - t <= window}

    def clear(self) -> None:
        """Forget every count (lifecycle cleanup)."""
        with self._lock:
            self.counts.clear()
            self.last.clear()
            self.when.clear()

    def values(self) -> list[tuple[str, str]]:
        with self._lock:
            out = [("rejected_total", str(sum(self.counts.values())))]
            for source in sorted(self.counts):
                out.append((f"rejected/{source}", str(self.counts[source])))
                out.append((f"rejected/{source}/last_reason", self.last[source]))
            return out


def diagnostic_status(*, name: str, hardware_id: str, level: int, message: str,
                      values: list[tuple[str, Any]]) -> Any:
    """A ``diagnostic_msgs/DiagnosticStatus`` with string key/values."""
    from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

    st = DiagnosticStatus(name=name, hardware_id=hardware_id, message=message)
    st.level = bytes([level]) if isinstance(st.level, bytes) else level
    st.values = [KeyValue(key=str(k), value=str(v)) for k, v in values]
    return st


def init_ros(args: list[str] | None, *, context: Any = None) -> None:
    """``rclpy.init`` with rclpy's signal handlers off; ``--ros-args`` rcl cannot parse (a missing
    ``--params-file``, a bad remap) become a one-line `UserError` instead of rcl's RCLError."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from brush_sim.errors import UserError

    try:
        rclpy.init(args=args, context=context, signal_handler_options=SignalHandlerOptions.NO)
    except RuntimeError as exc:  # rclpy._rclpy_pybind11.RCLError
        what = str(exc).split(", at /")[0]  # drop rcl's C source locations
        raise UserError(f"--ros-args: {what}") from None


SHUTDOWN_GRACE_S = 6.0  #: a node process exits at most this long after SIGINT/SIGTERM (launcher grace: 10 s)


def _exit_if_shutdown_hangs(stop: threading.Event, grace: float) -> None:
    """Bound a node process's shutdown: once ``stop`` is set, exit hard after ``grace`` seconds.

    rclpy's executor/node teardown occasionally blocks when a callback races the destruction
    ("cannot use Destroyable because destruction was requested"); a node process must still end,
    saying so, rather than be SIGKILLed by its launcher. A daemon thread, so a normal exit is not delayed.
    """

    def watch() -> None:
        stop.wait()
        time.sleep(grace)
        print(f"warning: node shutdown did not finish within {grace:g} s after the stop request; "
              "exiting without waiting for rclpy teardown", file=sys.stderr, flush=True)
        os._exit(0)

    threading.Thread(target=watch, name="shutdown-watchdog", daemon=True).start()


def wants_help(argv: list[str]) -> bool:
    """True when ``-h``/``--help`` comes before ``--ros-args`` (argv without the program name)."""
    own = argv[:argv.index("--ros-args")] if "--ros-args" in argv else argv
    return any(a in ("-h", "--help") for a in own)


def node_help(module: Any, prog: str | None = None) -> str:
    """Help text of a node module: usage, the first paragraph of its doc, its parameters (``SPECS``)."""
    from brush_nodes.params import describe_specs

    name = getattr(module, "__spec__", None) and module.__spec__.name or module.__name__
    prog = prog or f"python -m {name}"
    doc = (module.__doc__ or "").strip().split("\n\n")[0]
    lines = [f"usage: {prog} [-h] [--ros-args [-p NAME:=VALUE] [-r FROM:=TO] [--params-file FILE] ...]",
             "", doc, "", "parameters (set with --ros-args -p NAME:=VALUE; see docs/nodes.md):"]
    for pname, typ, default, text in describe_specs(getattr(module, "SPECS", ())):
        lines.append(f"  {pname:22s} {typ:10s} {default:20s} {text}")
    lines += ["", "options:", "  -h, --help            show this help and exit",
              "  --ros-args ...        rclpy arguments: parameters, remaps (-r __ns:=/ns, "
              "-r __node:=name), --params-file, --log-level"]
    return "\n".join(lines)


def _main_module(factory: Callable[..., Any]) -> Any:
    import inspect

    return inspect.getmodule(factory) or sys.modules["__main__"]


def run_node(factory: Callable[..., Any], args: list[str] | None = None, *,
             threads: int = 2) -> int:
    """``main()`` of a node's console script: init, spin until SIGINT/SIGTERM, close, shutdown.

    ``factory(cli_args=...)`` builds the node; ``--ros-args`` in ``args`` (default
    sys.argv) reach rclpy. ``-h``/``--help`` prints the node's parameters (from the module of
    ``factory``) and returns 0; any other argument before ``--ros-args`` is refused (exit 2).
    Returns the exit code (2 for a refused parameter).
    """
    from brush_nodes.spin import spin_until_signal
    from brush_sim.errors import UserError

    import rclpy

    argv = list(sys.argv if args is None else args)
    prog = os.path.basename(argv[0]) if argv and not argv[0].endswith(".py") else None
    if wants_help(argv[1:]):
        print(node_help(_main_module(factory), prog))
        return 0
    own = argv[1:argv.index("--ros-args")] if "--ros-args" in argv else argv[1:]
    if own:
        print(f"error: unrecognized arguments {' '.join(own)}: a node takes -h/--help or "
              "--ros-args ... (parameters: --ros-args -p NAME:=VALUE)", file=sys.stderr)
        return 2
    try:
        init_ros(argv)
    except UserError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    node = None
    stop = threading.Event()
    _exit_if_shutdown_hangs(stop, SHUTDOWN_GRACE_S)
    try:
        node = factory()
        spin_until_signal([node], threads=threads, stop=stop)
        return 0
    except UserError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    finally:
        if node is not None:
            close = getattr(node, "close", None)
            if close:
                close()
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
