"""ROS 2 YAML launch files (the ``launch:`` format of ``ros2 launch``) -> the launcher's config.

The subset read here is the one a brush cell needs, spelled as launch_ros spells it, so the
same file works with ``ros2 launch brush_cell twin_robot.launch.yaml`` in a full ROS install::

    launch:
    - arg: {name: scene, default: seed1_round_brush, description: "scene file or name"}
    - arg: {name: mode, default: single}       # launcher settings: mode, threads, duration
    - let: {name: tool, value: "tool.filament_count=200"}
    - set_parameter: {name: use_sim_time, value: true}   # every node
    - node:
        pkg: brush_cell                # the only package here
        exec: twin                     # twin | vision | robot_emulator | llts_emulator | recorder
        name: twin
        namespace: /brush_cell         # default /brush_cell
        output: screen                 # accepted, ignored (every node prints to the terminal)
        param:
        - {name: scene, value: $(var scene)}
        - {from: $(dirname)/twin_params.yaml}     # a ROS 2 params file
        remap:
        - {from: dynamometer/wrench, to: /cell_1/wrench}
        ros_args: "--log-level warn"   # extra --ros-args of this node

Substitutions: ``$(var NAME)``, ``$(env NAME)`` / ``$(env NAME DEFAULT)``, ``$(dirname)``
(the launch file's folder) and ``$(filename)``. A value that is one substitution is read as
YAML after substitution (``$(var rate)`` with ``rate:=1e4`` is a float), as launch_ros does.
Command-line arguments ``NAME:=VALUE`` set ``arg`` values. The launcher's own settings are
args too (plain ``ros2 launch`` ignores them): ``mode`` (single | multi), ``threads``
(executor threads, single mode) and ``duration`` (wall seconds, 0 = until SIGINT).

Unknown entries, attributes, substitutions, executables and parameters are errors; every
problem of a file is reported at once, one per line.
"""

from __future__ import annotations

import os
import re
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import yaml

from brush_sim.errors import UserError

__all__ = ["PACKAGE", "EXECUTABLES", "SETTINGS", "is_launch_file", "parse_launch",
           "parse_cli_args"]

PACKAGE = "brush_cell"
"""The ament package name (package.xml) every ``node`` entry names as ``pkg``."""

EXECUTABLES = ("twin", "vision", "robot_emulator", "llts_emulator", "recorder")
"""Executables of the package (``ros2 run brush_cell <exec>``); each is a node kind of the launcher."""

SETTINGS: dict[str, Any] = {"mode": "single", "threads": 4, "duration": 0.0}
"""Launcher settings read from args of these names (defaults here)."""

_ENTRIES = {"arg": {"name", "default", "description", "choices"},
            "let": {"name", "value"},
            "set_parameter": {"name", "value"},
            "node": {"pkg", "exec", "name", "namespace", "param", "remap", "ros_args", "output"}}
_GLOBAL_PARAMS = ("use_sim_time",)
_SUB = re.compile(r"\$\(\s*([A-Za-z][\w-]*)((?:\s+[^()\s]+)*)\s*\)")


def is_launch_file(data: Any) -> bool:
    """True for a parsed YAML document in the ROS 2 launch format (a top-level ``launch`` list)."""
    return isinstance(data, Mapping) and "launch" in data


def parse_cli_args(items: list[str]) -> dict[str, str]:
    """``['scene:=x', 'rate:=1e4']`` -> ``{'scene': 'x', 'rate': '1e4'}``; anything else is refused."""
    out, bad = {}, []
    for item in items:
        name, sep, value = item.partition(":=")
        if not sep or not re.fullmatch(r"[A-Za-z_][\w.-]*", name):
            bad.append(item)
        else:
            out[name] = value
    if bad:
        raise UserError(f"launch arguments {bad}: expected NAME:=VALUE")
    return out


class _Problems(list):
    def add(self, where: str, what: str) -> None:
        self.append(f"{where}: {what}")


def _substitute(value: Any, vars_: Mapping[str, str], path: Path | None, where: str,
                problems: _Problems) -> Any:
    """Resolve substitutions in strings (recursively in lists); YAML-typed if the whole value was one."""
    if isinstance(value, list):
        return [_substitute(v, vars_, path, f"{where}[{i}]", problems) for i, v in enumerate(value)]
    if not isinstance(value, str) or "$(" not in value:
        return value

    def one(m: re.Match) -> str:
        kind, rest = m.group(1), m.group(2).split()
        if kind == "var" and len(rest) == 1:
            if rest[0] not in vars_:
                problems.add(where, f"$(var {rest[0]}): no arg or let of that name "
                                    f"(declared: {', '.join(sorted(vars_)) or 'none'})")
                return ""
            return str(vars_[rest[0]])
        if kind == "env" and len(rest) in (1, 2):
            got = os.environ.get(rest[0], rest[1] if len(rest) == 2 else None)
            if got is None:
                problems.add(where, f"$(env {rest[0]}): not set and no default given")
                return ""
            return got
        if kind in ("dirname", "filename") and not rest:
            if path is None:
                problems.add(where, f"$({kind}) needs a launch file")
                return ""
            return str(path.parent.resolve() if kind == "dirname" else path.resolve())
        problems.add(where, f"substitution {m.group(0)!r} is not supported; allowed: $(var NAME), "
                            "$(env NAME [DEFAULT]), $(dirname), $(filename)")
        return ""

    whole = _SUB.fullmatch(value.strip()) is not None
    text = _SUB.sub(one, value)
    if "$(" in text:
        problems.add(where, f"unbalanced or malformed substitution in {value!r}")
    if whole:
        try:
            return yaml.safe_load(text) if text != "" else ""
        except yaml.YAMLError:
            return text
    return text


def _check_keys(entry: Any, kind: str, where: str, problems: _Problems) -> dict:
    if not isinstance(entry, Mapping):
        problems.add(where, f"'{kind}' needs a mapping of attributes, got {entry!r}")
        return {}
    if unknown := sorted(set(entry) - _ENTRIES[kind]):
        problems.add(where, f"unknown attributes {unknown} of '{kind}'; allowed: {sorted(_ENTRIES[kind])}")
    return dict(entry)


def parse_launch(data: Mapping[str, Any], *, specs_of: Callable[[str], tuple],
                 path: Path | None = None, arguments: Mapping[str, str] | None = None) -> dict[str, Any]:
    """Check a ``launch:`` document and return the launcher's dict form::

        {mode, threads, duration, use_sim_time, nodes: {name: {kind, namespace, parameters,
         params_file: [...], remaps: [[from, to], ...], ros_args: [...]}}}

    ``arguments`` (``NAME: VALUE`` strings) set args; ``specs_of(exec)`` gives a node's ParamSpecs
    (``brush_nodes.launcher.node_specs``). Raises one :class:`UserError` listing every problem found.
    """
    where0 = str(path) if path is not None else "launch file"
    problems = _Problems()
    if unknown := sorted(set(data) - {"launch"}):
        problems.add(where0, f"unknown top-level keys {unknown}; a launch file has only 'launch:'")
    items = data.get("launch")
    if not isinstance(items, list) or not items:
        raise UserError(f"{where0}: 'launch' must be a non-empty list of entries "
                        "(arg, let, set_parameter, node)")
    cli = dict(arguments or {})
    vars_: dict[str, Any] = {}
    declared: set[str] = set()
    global_params: dict[str, Any] = {}
    nodes: dict[str, dict] = {}
    for i, item in enumerate(items):
        where = f"{where0}: launch[{i}]"
        if not isinstance(item, Mapping) or len(item) != 1:
            problems.add(where, f"expected one of {sorted(_ENTRIES)} as the single key, got {item!r}")
            continue
        (kind, entry), = item.items()
        if kind not in _ENTRIES:
            problems.add(where, f"unknown entry {kind!r}; allowed: {', '.join(sorted(_ENTRIES))} "
                                "(launch_ros entries such as include or group are not read here)")
            continue
        e = _check_keys(entry, kind, f"{where} ({kind})", problems)
        name = e.get("name")
        if kind in ("arg", "let", "set_parameter") and not isinstance(name, str):
            problems.add(f"{where} ({kind})", "needs a 'name'")
            continue
        if kind == "arg":
            declared.add(name)
            if name in cli:
                value = cli[name]
            elif "default" in e:
                value = _substitute(e["default"], vars_, path, f"{where} (arg {name})", problems)
            else:
                problems.add(f"{where} (arg {name})", f"no default: give it as {name}:=VALUE")
                continue
            choices = e.get("choices")
            if choices is not None and str(value) not in [str(c.get("value", c)) if isinstance(c, Mapping)
                                                          else str(c) for c in choices]:
                problems.add(f"{where} (arg {name})", f"value {value!r} is not one of the choices {choices}")
            vars_[name] = value
        elif kind == "let":
            vars_[name] = _substitute(e.get("value", ""), vars_, path, f"{where} (let {name})", problems)
        elif kind == "set_parameter":
            if name not in _GLOBAL_PARAMS:
                problems.add(f"{where} (set_parameter)", f"parameter {name!r} for every node is not "
                                                         f"supported; allowed: {', '.join(_GLOBAL_PARAMS)}")
                continue
            global_params[name] = _substitute(e.get("value"), vars_, path,
                                              f"{where} (set_parameter {name})", problems)
        else:
            _parse_node(e, where, vars_, path, problems, nodes, specs_of)
    for name in sorted(set(cli) - declared - set(SETTINGS)):
        problems.add(where0, f"argument {name}:=... is not declared by an 'arg' entry "
                             f"(declared: {', '.join(sorted(declared)) or 'none'})")
    settings = {}
    for key, default in SETTINGS.items():
        raw = cli.get(key, vars_.get(key, default))
        raw = yaml.safe_load(raw) if isinstance(raw, str) and key != "mode" else raw
        try:
            settings[key] = type(default)(raw)
        except (TypeError, ValueError):
            problems.add(where0, f"arg {key} = {raw!r}: expected {type(default).__name__}")
    if settings.get("mode", "single") not in ("single", "multi"):
        problems.add(where0, f"arg mode = {settings['mode']!r}: expected single or multi")
    if not nodes:
        problems.add(where0, "no 'node' entry")
    ust = global_params.get("use_sim_time", False)
    if not isinstance(ust, bool):
        problems.add(where0, f"set_parameter use_sim_time = {ust!r}: expected true or false")
    if problems:
        raise UserError(f"{len(problems)} problem(s) in {where0}:\n  " + "\n  ".join(problems))
    return {**settings, "use_sim_time": bool(ust), "nodes": nodes}


def _parse_node(e: dict, where: str, vars_: Mapping[str, Any], path: Path | None,
                problems: _Problems, nodes: dict[str, dict], specs_of: Callable[[str], tuple]) -> None:
    from brush_nodes.params import coerce

    sub = lambda v, w: _substitute(v, vars_, path, w, problems)  # noqa: E731
    pkg, exe = sub(e.get("pkg"), f"{where} (node pkg)"), sub(e.get("exec"), f"{where} (node exec)")
    name = sub(e.get("name", exe), f"{where} (node name)")
    w = f"{where} (node {name})"
    if pkg != PACKAGE:
        problems.add(w, f"pkg {pkg!r}: only {PACKAGE!r} nodes can be launched here")
    if exe not in EXECUTABLES:
        problems.add(w, f"exec {exe!r}: expected one of {', '.join(EXECUTABLES)}")
        return
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z_]\w*", name):
        problems.add(w, f"name {name!r}: expected a ROS node name (letters, digits, _)")
        return
    if name in nodes:
        problems.add(w, f"a node named {name!r} is launched twice")
    ns = sub(e.get("namespace"), f"{w} namespace")
    if ns is not None and (not isinstance(ns, str) or not re.fullmatch(r"(/[A-Za-z_]\w*)*|/", ns)):
        problems.add(w, f"namespace {ns!r}: expected '/' or '/name[/name...]'")
    params: dict[str, Any] = {}
    files: list[str] = []
    for j, p in enumerate(e.get("param") or []):
        pw = f"{w} param[{j}]"
        if isinstance(p, Mapping) and set(p) == {"from"}:
            f = Path(str(sub(p["from"], pw)))
            f = f if f.is_absolute() or path is None else path.parent / f
            if not f.is_file():
                problems.add(pw, f"params file {f} does not exist")
            else:
                files.append(str(f.resolve()))
        elif isinstance(p, Mapping) and set(p) == {"name", "value"}:
            params[str(p["name"])] = sub(p["value"], f"{pw} ({p['name']})")
        else:
            problems.add(pw, f"expected {{name, value}} or {{from: FILE}}, got {p!r}")
    try:
        params = coerce(specs_of(exe), params, where=w)
    except UserError as exc:
        problems.append(str(exc))
    remaps = []
    for j, r in enumerate(e.get("remap") or []):
        if isinstance(r, Mapping) and set(r) == {"from", "to"}:
            remaps.append([str(sub(r["from"], f"{w} remap[{j}]")), str(sub(r["to"], f"{w} remap[{j}]"))])
        else:
            problems.add(f"{w} remap[{j}]", f"expected {{from, to}}, got {r!r}")
    ros_args = sub(e.get("ros_args", ""), f"{w} ros_args")
    ros_args = [a for a in str(ros_args or "").split() if a != "--ros-args"]
    output = e.get("output", "screen")
    if output not in ("screen", "log", "both"):
        problems.add(w, f"output {output!r}: expected screen, log or both")
    nodes[name] = {"kind": exe, "namespace": ns, "parameters": params, "params_file": files,
                   "remaps": remaps, "ros_args": ros_args}
