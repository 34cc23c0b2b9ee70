"""The twin node at its default level, realtime (brush_sim.realtime), on the wall clock: ready in
seconds, paced by the wall clock, a pose command into the brush reaches the wrench. Runs where the
realtime level is installed."""

from __future__ import annotations

import time

import numpy as np
import pytest

from tests.brush_nodes._ros_helpers import Collector, spin_until

pytestmark = pytest.mark.ros
pytest.importorskip("brush_sim.realtime", reason="the realtime level is not installed")

R_TIP, GAP = 0.075, 0.0005


def test_default_level_realtime_on_the_wall_clock(rclpy_context):
    import rclpy
    from geometry_msgs.msg import PoseStamped
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter as P

    from brush_msgs_py.contract import TOPICS, message_class, qos_profile
    from brush_msgs_py.stamps import to_stamp
    from brush_nodes.twin_node import SPECS, TwinNode

    assert next(s for s in SPECS if s.name == "fidelity").default == "realtime"
    t0 = time.monotonic()
    node = TwinNode(context=rclpy_context, parameter_overrides=[
        P("use_sim_time", value=False), P("overrides", value=["tool.filament_count=200",
                                                              "outputs.wrench_sample_rate=1000"])])
    probe = rclpy.create_node("probe", context=rclpy_context, namespace="/brush_cell")
    pub = probe.create_publisher(message_class("workpiece_pose"), TOPICS["workpiece_pose"].name,
                                 qos_profile("workpiece_pose"))
    wrench = Collector(probe, "wrench", depth=10000)
    ex = SingleThreadedExecutor(context=rclpy_context)
    ex.add_node(node)
    ex.add_node(probe)
    try:
        assert spin_until(ex, lambda: node.ready.is_set() and pub.get_subscription_count() > 0, 60.0)
        assert node.error is None, node.error
        ready_s = time.monotonic() - t0
        assert ready_s < 60.0  # seconds, not the minutes of a DEM build on CPU
        y1 = -(R_TIP - 0.001)
        m = PoseStamped()
        m.header.frame_id = "brush_tool"
        m.pose.orientation.w = 1.0
        m.pose.position.y = y1
        m.header.stamp = to_stamp(time.time_ns())
        pub.publish(m)  # 1.5 mm at max_velocity 1 m/s: in contact within a few ms
        t_cmd = time.time()

        def stamps_forces():
            snap = list(wrench.msgs)  # one snapshot: executor threads may still append
            t = np.array([w.header.stamp.sec + 1e-9 * w.header.stamp.nanosec for w in snap])
            return t, -np.array([w.wrench.force.y for w in snap])

        # the first contact costs the model a moment (its tables); the twin catches up after it
        assert spin_until(ex, lambda: (lambda t, f: (f[t > t_cmd + 0.05] > 0).any())(*stamps_forces()), 30.0)
        t, fn = stamps_forces()
        assert t.min() > 1.7e9 and np.all(np.diff(t) > 0)  # wall-clock stamps, in order
        assert np.all(fn[t < t_cmd - 0.01] == 0.0)  # the plate starts 0.5 mm off the tips
        s0, w0 = node.twin.sim_time, time.monotonic()
        spin_until(ex, lambda: False, 2.0)
        assert node.twin.sim_time - s0 >= 0.5 * (time.monotonic() - w0)  # paced (a loaded machine may lag)
        assert node.twin.sim_time <= time.monotonic() - node._wall0 + 1e-9  # never ahead of the wall clock
        assert node.rejects.total == 0 and node.twin.metrics()["health_status"] in ("ok", "warn")
    finally:
        node.close()
        ex.shutdown()
        node.destroy_node()
        probe.destroy_node()
