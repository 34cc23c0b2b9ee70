"""`brush-cell launch`: one-process and multi-process modes start, run and stop cleanly on a signal."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from brush_sim.errors import UserError
from tests.brush_nodes._ros_helpers import Collector, spin_until

ROOT = Path(__file__).resolve().parents[2]


def _config(tmp_path: Path, mode: str) -> Path:
    (tmp_path / "robot.yaml").write_text(yaml.safe_dump(
        {"/**": {"ros__parameters": {"wall_rate": 50.0}}}))
    cfg = {"launch": [
        {"arg": {"name": "mode", "default": mode}},
        {"arg": {"name": "threads", "default": "2"}},
        {"arg": {"name": "rate", "default": "200"}},
        {"set_parameter": {"name": "use_sim_time", "value": False}},
        {"node": {"pkg": "brush_cell", "exec": "robot_emulator", "name": "robot", "param": [
            {"name": "rate", "value": "$(var rate)"}, {"name": "lookahead", "value": 0.0},
            {"from": "$(dirname)/robot.yaml"}]}},
        {"node": {"pkg": "brush_cell", "exec": "llts_emulator", "name": "llts", "param": [
            {"name": k, "value": v} for k, v in {
                "synthetic_arc_length": 0.001, "synthetic_line_length": 0.002, "line_rate": 200.0,
                "repeat": True, "start_delay": 0.0}.items()]}},
    ]}
    path = tmp_path / "cell.launch.yaml"
    path.write_text(yaml.safe_dump(cfg))
    return path


def test_launch_config_errors(tmp_path):
    from brush_nodes.launcher import load_launch_config

    with pytest.raises(UserError, match="does not exist"):
        load_launch_config(tmp_path / "missing.yaml")
    with pytest.raises(UserError, match="unknown parameter 'rat'"):
        load_launch_config({"nodes": {"r": {"kind": "robot_emulator", "parameters": {"rat": 1}}}})
    with pytest.raises(UserError, match="rate = -1.0"):
        load_launch_config({"nodes": {"r": {"kind": "robot_emulator", "parameters": {"rate": -1}}}})
    with pytest.raises(UserError, match="mode 'both'"):
        load_launch_config({"mode": "both", "nodes": {"r": {"kind": "robot_emulator"}}})
    with pytest.raises(UserError, match="needs a 'kind'"):
        load_launch_config({"nodes": {"r": {}}})
    bad = tmp_path / "bad.yaml"
    bad.write_text("nodes: [\n")
    with pytest.raises(UserError, match="not valid YAML: .* at line 2, column 1$") as info:
        load_launch_config(bad)
    assert "\n" not in str(info.value)  # one line
    cfg = load_launch_config(_config(tmp_path, "single"), mode="multi", duration=2)
    assert cfg.mode == "multi" and cfg.duration == 2.0
    robot = next(n for n in cfg.nodes if n.name == "robot")
    assert robot.parameters == {"rate": 200.0, "lookahead": 0.0}  # int -> float
    assert robot.params_files[0].endswith("robot.yaml")


@pytest.mark.ros
@pytest.mark.parametrize("mode,sig", [("single", signal.SIGINT), ("multi", signal.SIGTERM)])
def test_launch_starts_and_stops_cleanly(rclpy_context, tmp_path, mode, sig):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    cfg = _config(tmp_path, mode)
    proc = subprocess.Popen([sys.executable, "-m", "brush_nodes.cli", "launch", str(cfg)],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    probe = rclpy.create_node("probe", context=rclpy_context, namespace="/brush_cell")
    poses = Collector(probe, "workpiece_pose", depth=100)
    profiles = Collector(probe, "llts_profile", depth=100)
    ex = SingleThreadedExecutor(context=rclpy_context)
    ex.add_node(probe)
    try:
        ok = spin_until(ex, lambda: len(poses.msgs) >= 3 and len(profiles.msgs) >= 3, 60.0)
        if not ok:
            proc.kill()
            pytest.fail(f"no traffic from the launched nodes:\n{proc.communicate()[0]}")
        proc.send_signal(sig)
        out, _ = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        ex.shutdown()
        probe.destroy_node()
    assert proc.returncode == 0, out
    if mode == "single":
        assert "2 nodes in one process" in out and "stopping (signal)" in out
    else:
        pids = [int(p) for p in re.findall(r"pid (\d+)", out)]
        assert len(pids) == 2, out
        time.sleep(0.2)
        for pid in pids:
            with pytest.raises(ProcessLookupError):
                os.kill(pid, 0)
    assert "Traceback" not in out, out


@pytest.mark.parametrize("name", ["twin_robot.launch.yaml", "vision_llts.launch.yaml"])
def test_example_launch_files_are_valid(name):
    from brush_nodes.launcher import load_launch_config

    cfg = load_launch_config(ROOT / "brush_nodes" / "launch" / name)
    assert len(cfg.nodes) == 2 and cfg.mode == "single"
    assert all(n.namespace == "/brush_cell" for n in cfg.nodes)


def test_launch_format_args_remaps_and_namespace(tmp_path):
    from brush_nodes.launcher import load_launch_config

    cfg = load_launch_config(ROOT / "brush_nodes" / "launch" / "twin_robot.launch.yaml",
                             arguments={"mode": "multi", "device": "cuda:1", "overrides": "[]"})
    twin = next(n for n in cfg.nodes if n.name == "twin")
    assert cfg.mode == "multi" and cfg.use_sim_time is True and cfg.threads == 4
    assert twin.parameters["device"] == "cuda:1" and twin.parameters["overrides"] == []
    assert twin.parameters["chunk"] == pytest.approx(2e-4)
    f = tmp_path / "r.launch.yaml"
    f.write_text(yaml.safe_dump({"launch": [
        {"arg": {"name": "ns", "default": "/cell_2"}},
        {"node": {"pkg": "brush_cell", "exec": "robot_emulator", "name": "robot",
                  "namespace": "$(var ns)", "remap": [{"from": "robot/workpiece_pose", "to": "/pose"}],
                  "ros_args": "--log-level warn"}}]}))
    cfg = load_launch_config(f)
    robot = cfg.nodes[0]
    assert robot.namespace == "/cell_2" and robot.remaps == (("robot/workpiece_pose", "/pose"),)
    assert robot.cli_args() == ["-r", "robot/workpiece_pose:=/pose", "--log-level", "warn"]
    assert cfg.use_sim_time is False  # the ROS default without set_parameter


def test_launch_format_reports_every_problem_at_once(tmp_path):
    from brush_nodes.launcher import load_launch_config

    f = tmp_path / "bad.launch.yaml"
    f.write_text(yaml.safe_dump({"launch": [
        {"arg": {"name": "rate", "default": "-5"}},
        {"include": {"file": "x.launch.yaml"}},
        {"node": {"pkg": "other_pkg", "exec": "robot_emulator", "name": "r1", "colour": "red"}},
        {"node": {"pkg": "brush_cell", "exec": "teleport", "name": "r2"}},
        {"node": {"pkg": "brush_cell", "exec": "robot_emulator", "name": "r3",
                  "param": [{"name": "rate", "value": "$(var rate)"}, {"name": "x", "value": "$(var nope)"}]}},
        {"node": {"pkg": "brush_cell", "exec": "vision", "name": "v",
                  "param": [{"name": "method", "value": "$(find-pkg-share brush_cell)"}]}},
    ]}))
    with pytest.raises(UserError) as info:
        load_launch_config(f, arguments={"undeclared": "1"})
    text = str(info.value)
    for needle in ("unknown entry 'include'", "unknown attributes ['colour']", "pkg 'other_pkg'",
                   "exec 'teleport'", "$(var nope): no arg", "rate = -5.0", "not supported",
                   "undeclared:=... is not declared"):
        assert needle in text, (needle, text)
    assert text.startswith("8 problem(s)") or "problem(s)" in text.splitlines()[0]
    old = tmp_path / "old.yaml"
    old.write_text(yaml.safe_dump({"nodes": {"r": {"kind": "robot_emulator"}}}))
    with pytest.raises(UserError, match="not a ROS 2 launch file"):
        load_launch_config(old)


def test_unparsable_ros_args_are_one_line_errors(tmp_path, capsys):
    from brush_nodes.launcher import LaunchConfig, launch_single
    from brush_nodes.node_common import run_node

    missing = tmp_path / "missing.yaml"
    built = []
    assert run_node(lambda: built.append(1), ["brush-twin", "--ros-args", "--params-file", str(missing)]) == 2
    err = capsys.readouterr().err
    assert "error: --ros-args: " in err and "Couldn't parse params file" in err and not built
    with pytest.raises(UserError, match="--ros-args: .*Couldn't parse params file"):
        launch_single(LaunchConfig(nodes=()), ros_args=["--ros-args", "--params-file", str(missing)])
