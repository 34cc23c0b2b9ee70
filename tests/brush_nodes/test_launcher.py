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
    cfg = {"mode": mode, "use_sim_time": False, "threads": 2, "nodes": {
        "robot": {"kind": "robot_emulator", "parameters": {"rate": 200, "lookahead": 0.0},
                  "params_file": "robot.yaml"},
        "llts": {"kind": "llts_emulator",
                 "parameters": {"synthetic_arc_length": 0.001, "synthetic_line_length": 0.002,
                                "line_rate": 200.0, "repeat": True, "start_delay": 0.0}},
    }}
    path = tmp_path / "cell.yaml"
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


@pytest.mark.parametrize("name", ["twin_robot.yaml", "vision_llts.yaml"])
def test_example_launch_files_are_valid(name):
    from brush_nodes.launcher import load_launch_config

    cfg = load_launch_config(ROOT / "brush_nodes" / "launch" / name)
    assert len(cfg.nodes) == 2 and cfg.mode == "single"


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
