"""Twin node time bases with real rclpy (stand-in backend, tests/brush_nodes/_fake_twin.py): wall
clock pacing and wall stamps, commands on another time base refused without blocking later ones,
input the node only partly uses reported once and counted."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from tests.brush_nodes._ros_helpers import spin_until
from tests.brush_nodes.test_twin_node import GAP, R_TIP, Rig, _stamp

pytestmark = pytest.mark.ros


def _values(rig):
    return {kv.key: kv.value for kv in rig.metrics.msgs[-1].status[0].values} if rig.metrics.msgs else {}


def test_wall_clock_pacing_and_wall_stamps(rclpy_context):
    rig = Rig(rclpy_context, use_sim_time=False, chunk=0.002, metrics_period=0.1,
              overrides=["outputs.wrench_sample_rate=2000"])
    node = rig.node
    try:
        t_ready = node._wall0
        spin_until(rig.ex, lambda: False, 1.5)
        wall = time.monotonic() - t_ready
        # paced by the wall clock: the twin is never ahead of it and at most a few chunks behind (a
        # loaded 2-core CI machine can hold the worker back a few hundred ms)
        t_sim = node.twin.sim_time
        assert wall - 0.5 <= t_sim <= wall + 1e-9, (t_sim, wall)
        assert 0.7 <= node.rtf <= 1.01
        # every sample of the 2 kHz wrench up to t_sim goes out (publishing may trail the worker)
        assert spin_until(rig.ex, lambda: node.samples_published >= 2000 * t_sim - 1, 5.0), \
            (node.samples_published, t_sim)
        spin_until(rig.ex, lambda: len(rig.wrench.msgs) >= 300, 10.0)
        t = np.array([_stamp(m) for m in rig.wrench.msgs])
        now = time.time()
        assert len(t) >= 300
        assert np.all(np.diff(t) > 0) and t.min() > 1.7e9 and t.max() <= now + 1e-3  # wall time
        assert not rig.clock.msgs  # no /clock on the wall clock
        vals = _values(rig)
        assert vals["time_base"] == "wall" and int(vals["missed_deadlines"]) >= 0
        assert _stamp(rig.metrics.msgs[-1]) > 1.7e9
    finally:
        rig.close()


def test_wall_twin_refuses_sim_stamps_and_follows_wall_stamps(rclpy_context):
    rig = Rig(rclpy_context, use_sim_time=False, chunk=0.002, stamp_tolerance=2.0)
    node, src = rig.node, "robot/workpiece_pose"
    y0 = -(R_TIP + GAP)
    try:
        rig.pose(0.003, y0 + 0.001)                 # a sim-time stamp
        rig.pose(time.time() + 30.0, y0 + 0.001)    # wall, but 30 s ahead
        assert spin_until(rig.ex, lambda: node.rejects.counts.get(src, 0) >= 2, 10.0), node.rejects.counts
        rig.pose(time.time() + 0.05, y0 + 0.001)    # wall, now: followed
        assert spin_until(rig.ex, lambda: abs(node.twin.state.position[1] - (y0 + 0.001)) < 1e-6, 10.0)
        assert node.rejects.counts[src] == 2
        assert "ahead of" in node.rejects.last[src] and "stamp_tolerance 2 s" in node.rejects.last[src]
    finally:
        rig.close()


def test_sim_twin_refuses_a_wall_stamp_and_later_sim_commands_still_count(rclpy_context):
    rig = Rig(rclpy_context, sync_commands=True, sync_timeout=60.0, chunk=0.001)
    node, src = rig.node, "robot/workpiece_pose"
    y0 = -(R_TIP + GAP)
    try:
        rig.pose(time.time(), y0 + 0.001)  # a controller on the wall clock
        assert spin_until(rig.ex, lambda: node.rejects.counts.get(src, 0) == 1, 10.0)
        why = node.rejects.last[src]
        assert "wall-clock" in why and "the twin runs on sim time" in why and "\n" not in why
        rig.pose(0.0, y0)
        rig.pose(0.004, y0 + 0.001)  # never blocked by the refused one ("older than the last")
        assert spin_until(rig.ex, lambda: node.twin.sim_time >= 0.004 - 1e-9, 20.0)
        assert node.rejects.counts[src] == 1
        assert node.twin.state.position[1] == pytest.approx(y0 + 0.001, abs=1e-5)
    finally:
        rig.close()


def test_twist_while_pose_and_ignored_orientation_are_reported_once_and_counted(rclpy_context):
    from geometry_msgs.msg import TwistStamped

    from brush_msgs_py.stamps import to_stamp

    rig = Rig(rclpy_context, chunk=0.001, metrics_period=0.001)
    node = rig.node
    y0 = -(R_TIP + GAP)
    try:
        for _ in range(3):
            m = TwistStamped()
            m.header.stamp = to_stamp(0.0)
            m.header.frame_id = "brush_tool"
            m.twist.linear.y = 0.1
            rig.pubs["workpiece_twist"].publish(m)
        q = (math.sqrt(0.5), 0.0, 0.0, math.sqrt(0.5))  # the cup brush's orientation on a round brush
        rig.pose(0.001, y0 + 0.0005, q=q)
        rig.pose(0.002, y0 + 0.0005, q=q)
        assert spin_until(rig.ex, lambda: node.notices.counts.get("twist_while_pose", 0) == 3
                          and node.notices.counts.get("orientation", 0) == 2, 10.0), node.notices.counts
        assert "90 deg" in node.notices.last["orientation"]
        assert node.rejects.total == 0  # reported, not refused: the positions are followed
        assert spin_until(rig.ex, lambda: abs(node.twin.state.position[1] - (y0 + 0.0005)) < 1e-6, 10.0)
        assert spin_until(rig.ex, lambda: _values(rig).get("ignored/orientation") == "2"
                          and _values(rig).get("ignored/twist_while_pose") == "3", 10.0), _values(rig)
    finally:
        rig.close()


def test_time_base_refusal_across_processes(rclpy_context, tmp_path):
    """The twin as its own process (`python -m brush_nodes.twin_node`, a tiny DEM, sim time): a
    wall-stamped pose from this process is refused and counted, a sim-stamped one after it is
    followed (twin/metrics tells both)."""
    import signal
    import subprocess
    import sys
    from pathlib import Path

    from geometry_msgs.msg import PoseStamped
    from rclpy.executors import SingleThreadedExecutor

    import rclpy
    from brush_msgs_py.contract import TOPICS, message_class, qos_profile
    from brush_msgs_py.stamps import to_stamp
    from tests.brush_nodes._ros_helpers import Collector

    tiny = ("['tool.filament_count=24', 'model.elements_per_filament=4', "
            "'effects.inter_filament_contact=off', 'model.node_pitch=0.001']")
    proc = subprocess.Popen([sys.executable, "-m", "brush_nodes.twin_node", "--ros-args", "-p", "use_sim_time:=true",
                             "-p", "fidelity:=coarse", "-p", f"overrides:={tiny}", "-p", "metrics_period:=0.0002",
                             "-p", "chunk:=0.0002"], cwd=Path(__file__).resolve().parents[2],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    probe = rclpy.create_node("probe", context=rclpy_context, namespace="/brush_cell")
    pub = probe.create_publisher(message_class("workpiece_pose"), TOPICS["workpiece_pose"].name,
                                 qos_profile("workpiece_pose"))
    metrics = Collector(probe, "metrics", depth=1000)
    ex = SingleThreadedExecutor(context=rclpy_context)
    ex.add_node(probe)
    y0 = -(R_TIP + GAP)

    def pose(stamp, y):
        m = PoseStamped()
        m.header.stamp = to_stamp(stamp)
        m.header.frame_id = "brush_tool"
        m.pose.position.y = y
        m.pose.orientation.w = 1.0
        pub.publish(m)

    def values():
        return {kv.key: kv.value for kv in metrics.msgs[-1].status[0].values} if metrics.msgs else {}

    try:
        assert spin_until(ex, lambda: pub.get_subscription_count() > 0 and values().get("sim_time"), 120.0), \
            proc.stdout.read() if proc.poll() is not None else "no twin metrics"
        pose(time.time_ns(), y0 + 0.0005)  # a controller on the wall clock
        assert spin_until(ex, lambda: values().get("rejected/robot/workpiece_pose") == "1", 20.0), values()
        why = values()["rejected/robot/workpiece_pose/last_reason"]
        assert "wall-clock" in why and "the twin runs on sim time" in why
        t = float(values()["sim_time"])
        pose(int((t + 0.0004) * 1e9), y0 + 0.0005)  # sim time: followed despite the refused one
        assert spin_until(ex, lambda: values().get("workpiece_position_m", "").split()[1:2] == [f"{y0 + 0.0005:.9f}"],
                          60.0), values()
        assert values()["rejected/robot/workpiece_pose"] == "1" and values()["time_base"] == "sim"
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
        probe.destroy_node()
