"""`brush-cell launch FILE.launch.yaml`: start brush nodes in one process or one process per node.

Launch files are ROS 2 YAML launch files (``launch:`` with ``arg``, ``let``, ``set_parameter``
and ``node`` entries; :mod:`brush_nodes.launch_file` reads them and says what is allowed), so
the shipped ``brush_nodes/launch/*.launch.yaml`` also work with ``ros2 launch brush_cell ...``.
They become the launcher's dict form, which code may also pass directly::

    {"mode": "single",            # single: one process, MultiThreadedExecutor; multi: a process per node
     "namespace": "/brush_cell",  # of every node without its own
     "use_sim_time": True, "threads": 4,
     "duration": 0,               # wall seconds to run; 0 = until SIGINT/SIGTERM
     "nodes": {"twin": {"kind": "twin",   # twin | vision | robot_emulator | llts_emulator | recorder | module:Class
                        "parameters": {"scene": "seed1_round_brush"},
                        "params_file": ["twin_params.yaml"], "ros_args": [],
                        "namespace": None, "remaps": [["from", "to"]]}}}

Parameters are checked against the node's declared specs before anything
starts. ``--ros-args`` given on the command line reach every node. SIGINT and
SIGTERM stop the executor (single) or are forwarded to every child (multi);
nodes are closed (worker threads joined) and rclpy is shut down.
"""

from __future__ import annotations

import importlib
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from brush_msgs_py.contract import NAMESPACE
from brush_nodes.spin import _StopOnSignal, spin_until_signal
from brush_sim.errors import UserError

__all__ = ["NODE_KINDS", "NodeEntry", "LaunchConfig", "load_launch_config", "node_class",
           "spin_until_signal", "launch", "launch_single", "launch_multi"]

NODE_KINDS: dict[str, str] = {
    "twin": "brush_nodes.twin_node:TwinNode",
    "vision": "brush_nodes.vision_node:VisionNode",
    "robot_emulator": "brush_nodes.robot_emulator:RobotEmulator",
    "llts_emulator": "brush_nodes.llts_emulator:LltsEmulator",
    "recorder": "brush_nodes.recorder:RecorderNode",
}
"""Node kind -> 'module:Class'. Every module also has ``SPECS`` (its parameters) and ``main``."""


@dataclass(frozen=True, kw_only=True)
class NodeEntry:
    """One node of a launch file."""

    name: str
    kind: str
    parameters: dict[str, Any] = field(default_factory=dict)
    params_files: tuple[str, ...] = ()
    ros_args: tuple[str, ...] = ()
    namespace: str | None = None  #: None: the config's namespace
    remaps: tuple[tuple[str, str], ...] = ()  #: (from, to) name remaps of this node

    def cli_args(self) -> list[str]:
        """This node's own ``--ros-args`` items (params files, remaps, extra arguments)."""
        out = [a for f in self.params_files for a in ("--params-file", f)]
        out += [a for src, dst in self.remaps for a in ("-r", f"{src}:={dst}")]
        return out + [a for a in self.ros_args if a != "--ros-args"]


@dataclass(frozen=True, kw_only=True)
class LaunchConfig:
    """A parsed launch file (see the module docstring)."""

    nodes: tuple[NodeEntry, ...]
    mode: str = "single"
    namespace: str = NAMESPACE
    use_sim_time: bool = True
    threads: int = 4
    duration: float = 0.0


def _target(kind: str) -> str:
    target = NODE_KINDS.get(kind, kind)
    if ":" not in target:
        raise UserError(f"node kind {kind!r}: expected one of {', '.join(NODE_KINDS)} or 'module:Class'")
    return target


def node_class(kind: str) -> type:
    """The node class of a kind (imports its module)."""
    module, cls = _target(kind).split(":", 1)
    try:
        return getattr(importlib.import_module(module), cls)
    except (ImportError, AttributeError) as exc:
        raise UserError(f"node kind {kind!r}: cannot import {module}:{cls} ({exc})") from None


def node_specs(kind: str) -> tuple:
    """The ParamSpec tuple of a node kind (``SPECS`` of its module; empty if it has none)."""
    module = _target(kind).split(":", 1)[0]
    try:
        return tuple(getattr(importlib.import_module(module), "SPECS", ()))
    except ImportError as exc:
        raise UserError(f"node kind {kind!r}: cannot import {module} ({exc})") from None


def load_launch_config(source: str | Path | dict, *, mode: str | None = None,
                       duration: float | None = None,
                       arguments: dict[str, str] | None = None) -> LaunchConfig:
    """Parse and check a launch file (ROS 2 YAML launch format, :mod:`brush_nodes.launch_file`)
    or the launcher's dict form; ``mode``/``duration`` override the file's, ``arguments`` set its
    ``arg`` values."""
    from brush_nodes.launch_file import is_launch_file, parse_launch
    from brush_nodes.params import coerce

    base = Path(".")
    if isinstance(source, dict):
        data, where = source, "launch config"
    else:
        path = Path(source)
        if not path.is_file():
            raise UserError(f"launch file {path} does not exist")
        try:
            data = yaml.safe_load(path.read_text()) or {}
        except yaml.YAMLError as exc:
            from brush_sim.scene import yaml_problem

            raise UserError(f"launch file {path}: not valid YAML: {yaml_problem(exc)}") from None
        base, where = path.parent, str(path)
        if not is_launch_file(data):
            raise UserError(f"{where}: not a ROS 2 launch file: expected a top-level 'launch:' list "
                            "of arg / node entries (docs/nodes.md, Launcher)")
    if is_launch_file(data):
        data = parse_launch(data, specs_of=node_specs, arguments=arguments,
                            path=None if isinstance(source, dict) else Path(source))
    elif arguments:
        raise UserError(f"{where}: launch arguments {sorted(arguments)} need a launch file with args")
    if not isinstance(data, dict):
        raise UserError(f"{where}: expected a mapping with 'nodes'")
    known = {"mode", "namespace", "use_sim_time", "threads", "duration", "nodes"}
    if unknown := set(data) - known:
        raise UserError(f"{where}: unknown keys {sorted(unknown)}; allowed: {sorted(known)}")
    mode = mode or data.get("mode", "single")
    if mode not in ("single", "multi"):
        raise UserError(f"{where}: mode {mode!r}: expected single or multi")
    raw_nodes = data.get("nodes") or {}
    if not isinstance(raw_nodes, dict) or not raw_nodes:
        raise UserError(f"{where}: 'nodes' must map node names to {{kind, parameters}}")
    entries = []
    for name, spec in raw_nodes.items():
        spec = spec or {}
        if not isinstance(spec, dict) or "kind" not in spec:
            raise UserError(f"{where}: node {name!r} needs a 'kind'")
        bad = set(spec) - {"kind", "parameters", "params_file", "ros_args", "namespace", "remaps"}
        if bad:
            raise UserError(f"{where}: node {name!r}: unknown keys {sorted(bad)}")
        kind = str(spec["kind"])
        params = coerce(node_specs(kind), spec.get("parameters") or {},
                        where=f"{where}: node {name!r}")
        files = spec.get("params_file") or []
        files = [files] if isinstance(files, str) else list(files)
        resolved = []
        for f in files:
            fp = Path(f) if Path(f).is_absolute() else base / f
            if not fp.is_file():
                raise UserError(f"{where}: node {name!r}: params_file {fp} does not exist")
            resolved.append(str(fp.resolve()))
        entries.append(NodeEntry(name=str(name), kind=kind, parameters=params,
                                 params_files=tuple(resolved),
                                 ros_args=tuple(str(a) for a in spec.get("ros_args") or ()),
                                 namespace=spec.get("namespace"),
                                 remaps=tuple((str(a), str(b)) for a, b in spec.get("remaps") or ())))
    dur = float(data.get("duration", 0.0) if duration is None else duration)
    if not dur >= 0:
        raise UserError(f"{where}: duration {dur} s must be >= 0")
    return LaunchConfig(nodes=tuple(entries), mode=mode,
                        namespace=str(data.get("namespace", NAMESPACE)),
                        use_sim_time=bool(data.get("use_sim_time", True)),
                        threads=int(data.get("threads", 4)), duration=dur)


# ----------------------------------------------------------------------------- spinning
# spin_until_signal lives in brush_nodes.spin (node_common uses it too); re-exported here.


def _overrides(entry: NodeEntry, cfg: LaunchConfig) -> list:
    from rclpy.parameter import Parameter

    out = [Parameter("use_sim_time", value=cfg.use_sim_time)]
    if any(s.name == "autostart" for s in node_specs(entry.kind)):
        out.append(Parameter("autostart", value=False))  # brought up by bring_up_nodes, in order
    out += [Parameter(k, value=v) for k, v in entry.parameters.items() if k != "autostart"]
    return out


def bring_up_nodes(cfg: LaunchConfig, nodes: list[Any]) -> None:
    """Configure, then activate, the managed nodes of ``cfg`` (brush_nodes.lifecycle.bring_up),
    except those whose launch entry sets ``autostart: false`` (left unconfigured)."""
    from brush_nodes.lifecycle import bring_up

    keep_down = {e.name for e in cfg.nodes if e.parameters.get("autostart") is False}
    bring_up([n for n in nodes if n.get_name() not in keep_down])


def build_nodes(cfg: LaunchConfig, *, context: Any = None) -> list[Any]:
    """Instantiate every node of ``cfg`` in this process (rclpy must be initialised)."""
    nodes = []
    try:
        for e in cfg.nodes:
            cls = node_class(e.kind)
            own = e.cli_args()
            cli = ["--ros-args"] + own if own else None
            ns = cfg.namespace if e.namespace is None else e.namespace
            nodes.append(cls(name=e.name, namespace=ns, context=context,
                             parameter_overrides=_overrides(e, cfg), cli_args=cli))
    except BaseException:
        close_nodes(nodes)
        raise
    return nodes


def close_nodes(nodes: Iterable[Any]) -> None:
    """Close (stop worker threads) and destroy nodes, last started first."""
    for n in reversed(list(nodes)):
        close = getattr(n, "close", None)
        try:
            if close:
                close()
        finally:
            n.destroy_node()


def launch_single(cfg: LaunchConfig, *, ros_args: list[str] | None = None,
                  stop: threading.Event | None = None) -> int:
    """All nodes in this process on one MultiThreadedExecutor; returns the exit code."""
    import rclpy
    from rclpy.context import Context

    from brush_nodes.node_common import init_ros

    context = Context()
    init_ros(["brush-cell"] + list(ros_args or []), context=context)
    nodes: list[Any] = []
    try:
        nodes = build_nodes(cfg, context=context)
        bring_up_nodes(cfg, nodes)
        names = ", ".join(n.get_fully_qualified_name() for n in nodes)
        print(f"brush-cell launch: {len(nodes)} nodes in one process: {names}", flush=True)
        why = spin_until_signal(nodes, threads=cfg.threads, context=context,
                                duration=cfg.duration, stop=stop)
        print(f"brush-cell launch: stopping ({why})", flush=True)
        return 0
    finally:
        close_nodes(nodes)
        if context.ok():
            rclpy.shutdown(context=context)


def _child_command(entry: NodeEntry, cfg: LaunchConfig, params_file: str,
                   ros_args: list[str]) -> list[str]:
    module = _target(entry.kind).split(":", 1)[0]
    ns = cfg.namespace if entry.namespace is None else entry.namespace
    cmd = [sys.executable, "-m", module, "--ros-args", "-r", f"__node:={entry.name}",
           "-r", f"__ns:={ns or '/'}", "--params-file", params_file]
    cmd += entry.cli_args()
    cmd += [a for a in ros_args if a != "--ros-args"]
    return cmd


def launch_multi(cfg: LaunchConfig, *, ros_args: list[str] | None = None,
                 stop: threading.Event | None = None, grace: float = 10.0) -> int:
    """One child process per node (``python -m <module>``); signals are forwarded to the children.

    Returns 0 when stopped by a signal or the duration, else the first failing child's code.
    """
    stop = stop or threading.Event()
    children: list[tuple[NodeEntry, subprocess.Popen]] = []
    code = 0
    with tempfile.TemporaryDirectory(prefix="brush-launch-") as tmp:
        try:
            for e in cfg.nodes:
                pf = Path(tmp) / f"{e.name}.yaml"
                params = {"use_sim_time": cfg.use_sim_time, **e.parameters}
                pf.write_text(yaml.safe_dump({"/**": {"ros__parameters": params}}))
                cmd = _child_command(e, cfg, str(pf), list(ros_args or []))
                children.append((e, subprocess.Popen(cmd, env=os.environ.copy())))
            print(f"brush-cell launch: {len(children)} processes: "
                  + ", ".join(f"{e.name} (pid {p.pid})" for e, p in children), flush=True)
            t_end = time.monotonic() + cfg.duration if cfg.duration > 0 else None
            with _StopOnSignal(stop):
                while not stop.is_set():
                    if t_end is not None and time.monotonic() >= t_end:
                        break
                    dead = [(e, p) for e, p in children if p.poll() is not None]
                    if dead:
                        e, p = dead[0]
                        code = p.returncode or 0
                        print(f"brush-cell launch: node {e.name} exited with {p.returncode}; "
                              "stopping the others", file=sys.stderr, flush=True)
                        break
                    time.sleep(0.05)
        finally:
            code = _stop_children(children, grace) or code
    return code


def _stop_children(children: list[tuple[NodeEntry, subprocess.Popen]], grace: float) -> int:
    """SIGINT every live child, wait ``grace`` s, then SIGKILL; returns a non-zero code of a child
    that had to be killed (137) or 0."""
    for _, p in children:
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    deadline = time.monotonic() + grace
    code = 0
    for e, p in children:
        try:
            p.wait(timeout=max(deadline - time.monotonic(), 0.1))
        except subprocess.TimeoutExpired:
            print(f"brush-cell launch: node {e.name} (pid {p.pid}) ignored SIGINT; killing it",
                  file=sys.stderr, flush=True)
            p.kill()
            p.wait()
            code = 137
    return code


def launch(source: str | Path | dict, *, mode: str | None = None, duration: float | None = None,
           ros_args: list[str] | None = None, stop: threading.Event | None = None,
           arguments: dict[str, str] | None = None) -> int:
    """Load a launch file and run it in its mode; returns the exit code."""
    cfg = load_launch_config(source, mode=mode, duration=duration, arguments=arguments)
    if cfg.mode == "multi":
        return launch_multi(cfg, ros_args=ros_args, stop=stop)
    return launch_single(cfg, ros_args=ros_args, stop=stop)
