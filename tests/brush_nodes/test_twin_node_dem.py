"""Twin node over the real DEM (brush_sim.twin.Twin) on a tiny scene: a pose command reaches the
wrench, stamps are sim time, the contact map matches its MapMetaData, a clamp pattern rebuilds."""

from __future__ import annotations

import numpy as np
import pytest

from tests.brush_nodes._ros_helpers import Collector, spin_until

pytestmark = pytest.mark.ros

TINY = ["tool.filament_count=200", "model.elements_per_filament=4",
        "model.contact_stiffness_factor=0.1", "process.brushing_velocity=30",
        "effects.inter_filament_contact=off", "model.node_pitch=0.0005",
        "outputs.wrench_sample_rate=20000"]
R_TIP, GAP = 0.075, 0.0005


def _stamp(m):
    return m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec


def test_twin_node_on_the_dem(rclpy_context):
    import rclpy
    from geometry_msgs.msg import PoseStamped
    from rclpy.executors import MultiThreadedExecutor
    from rclpy.parameter import Parameter as P

    from brush_msgs_py.contract import TOPICS, message_class, qos_profile
    from brush_msgs_py.geometry import map_metadata_to_grid
    from brush_msgs_py.image import image_to_array
    from brush_msgs_py.stamps import to_stamp
    from brush_nodes.twin_node import TwinNode
    from brush_sim.follower import MotionLimits, TargetFollower

    chunk, a_max, v_max = 2e-4, 1e5, 3.0
    node = TwinNode(context=rclpy_context, parameter_overrides=[
        P("use_sim_time", value=True), P("fidelity", value="scene"), P("overrides", value=TINY),
        P("chunk", value=chunk), P("sync_commands", value=True),
        P("sync_timeout", value=60.0), P("max_acceleration", value=a_max),
        P("max_velocity", value=v_max), P("map_period", value=chunk)])
    probe = rclpy.create_node("probe", context=rclpy_context, namespace="/brush_cell")
    pose_pub = probe.create_publisher(message_class("workpiece_pose"), TOPICS["workpiece_pose"].name,
                                      qos_profile("workpiece_pose"))
    wrench = Collector(probe, "wrench", depth=100000)
    clock = Collector(probe, "clock", depth=10000)
    maps = Collector(probe, "contact_map", depth=100)
    infos = Collector(probe, "contact_map_info")
    markers = Collector(probe, "filaments")
    ex = MultiThreadedExecutor(num_threads=3, context=rclpy_context)
    ex.add_node(node)
    ex.add_node(probe)

    def pose(stamp, y):
        m = PoseStamped()
        m.header.stamp = to_stamp(float(stamp))
        m.header.frame_id = "brush_tool"
        m.pose.position.y = y
        m.pose.orientation.w = 1.0
        pose_pub.publish(m)

    try:
        assert spin_until(ex, lambda: node.ready.is_set() and pose_pub.get_subscription_count() > 0, 120.0)
        assert node.error is None, node.error
        y0, y1, t_end = -(R_TIP + GAP), -(R_TIP - 0.001), 0.0012
        pose(0.0, y1)  # step command to 1 mm infeed: travelled within the limits
        pose(t_end, y1)
        dt = node.twin.time_step  # the twin runs whole steps: sim time is within dt/2 of a chunk end
        assert spin_until(ex, lambda: node.twin.sim_time >= t_end - dt or node.error, 120.0)
        assert node.error is None, node.error
        spin_until(ex, lambda: len(wrench.msgs) >= 22 and maps.msgs and infos.msgs, 5.0)
        got = list(wrench.msgs)  # one snapshot: executor threads may still append
        t = np.array([_stamp(m) for m in got])
        fn = -np.array([m.wrench.force.y for m in got])
        clocks = np.unique([c.clock.sec + 1e-9 * c.clock.nanosec for c in clock.msgs])
        assert np.all(np.diff(t) > 0) and t.max() <= clocks.max() + 1e-9 and clocks.max() < 1.0
        # the same follower offline says when the plate reaches the tip circle and full infeed
        ref = TargetFollower(position=[0, y0, 0], limits=MotionLimits(max_velocity=v_max,
                                                                      max_acceleration=a_max))
        ref.command_pose(0.0, [0, y1, 0])
        ts = np.arange(0, t_end + 1e-9, 1e-5)
        ys = np.array([ref.advance_to(x).position[1] for x in ts])
        t_touch = ts[np.argmax(ys > -R_TIP)]
        t_full = ts[np.argmax(ys >= y1 - 1e-7)]
        assert t_full < 0.6e-3  # 1.5 mm at 3 m/s after 30 us of acceleration
        assert np.all(fn[t < t_touch - 1e-5] == 0.0)  # no force before the tips can touch
        late = t > t_full + 2 * chunk  # one chunk later the command is in the wrench
        assert late.any() and fn[late].mean() > 0.05, fn[late].mean()
        # contact map vs its metadata
        grid = map_metadata_to_grid(infos.msgs[-1])
        arr = image_to_array(maps.msgs[-1])
        assert arr.shape == (grid.height, grid.width) and grid.resolution == pytest.approx(5e-4)
        assert arr.sum() > 0
        # filament markers (someone subscribes): every 10th filament, 4 segments each
        assert spin_until(ex, lambda: bool(markers.msgs), 5.0)
        m = markers.msgs[-1].markers[0]
        assert m.header.frame_id == "brush_tool" and len(m.points) == 20 * 4 * 2
        assert _stamp(m) < 0.01  # sim time (wall time would be ~1.8e9 s)
        # a clamp pattern rebuilds the tool; time carries over
        from brush_msgs_py.geometry import directions_to_quaternions, poses_to_pose_array

        node.set_parameters([P("use_clamps", value=True)])
        th = np.linspace(-2.0, -1.2, 8)
        d = np.column_stack([np.cos(th), np.sin(th), np.zeros(8)])
        clamps_pub = probe.create_publisher(message_class("clamps"), TOPICS["clamps"].name,
                                            qos_profile("clamps"))
        clamps_pub.publish(poses_to_pose_array(d * 0.05, directions_to_quaternions(d),
                                               frame_id="brush_tool"))
        pose(t_end + 0.001, y1)
        assert spin_until(ex, lambda: node.twin.filament_centerlines().shape[0] == 8, 60.0)
        assert node.twin.sim_time >= t_end - dt
    finally:
        node.close()
        ex.shutdown()
        node.destroy_node()
        probe.destroy_node()
