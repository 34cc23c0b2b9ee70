"""Twin node plumbing with a stand-in twin of known force law (tests/brush_nodes/_fake_twin.py):
command -> wrench within one chunk, sim-time stamps and /clock, map vs MapMetaData, bad inputs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.brush_nodes._fake_twin import K, FakeBackend
from tests.brush_nodes._ros_helpers import Collector, spin_until

pytestmark = pytest.mark.ros

R_TIP = 0.075  # seed-1 tool d_b / 2
GAP = 0.0005  # scene.process.start_gap


def _stamp(msg):
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


class Rig:
    """Twin node with a FakeBackend + a probe node publishing commands and collecting outputs."""

    def __init__(self, ctx, *, collect=(), **params):
        """``collect``: topic keys whose collectors exist before the twin starts (``self.extra``), for
        outputs of a short run that could end before a later subscription is matched."""
        import rclpy
        from rclpy.executors import MultiThreadedExecutor
        from rclpy.parameter import Parameter

        from brush_msgs_py.contract import TOPICS, message_class, qos_profile
        from brush_nodes.twin_node import TwinNode

        params.setdefault("use_sim_time", True)
        self.probe = rclpy.create_node("probe", context=ctx, namespace="/brush_cell")
        self.extra = {k: Collector(self.probe, k, depth=1000) for k in collect}
        self.node = TwinNode(context=ctx, backend_factory=FakeBackend, parameter_overrides=[
            Parameter(k, value=v) for k, v in params.items()])
        self.pubs = {k: self.probe.create_publisher(message_class(k), TOPICS[k].name, qos_profile(k))
                     for k in ("workpiece_pose", "workpiece_twist", "spindle_speed_cmd", "clamps")}
        self.wrench = Collector(self.probe, "wrench", depth=10000)
        self.clock = Collector(self.probe, "clock", depth=10000)
        self.metrics = Collector(self.probe, "metrics", depth=1000)
        self.ex = MultiThreadedExecutor(num_threads=3, context=ctx)
        self.ex.add_node(self.node)
        self.ex.add_node(self.probe)
        assert spin_until(self.ex, lambda: self.node.ready.is_set() and all(
            p.get_subscription_count() > 0 for p in self.pubs.values()), 20.0)

    def pose(self, stamp, y, x=0.0, z=0.0, frame="brush_tool", q=(0.0, 0.0, 0.0, 1.0)):
        from geometry_msgs.msg import PoseStamped

        from brush_msgs_py.stamps import to_stamp

        m = PoseStamped()
        m.header.stamp = to_stamp(float(stamp))
        m.header.frame_id = frame
        m.pose.position.x, m.pose.position.y, m.pose.position.z = x, y, z
        o = m.pose.orientation
        o.x, o.y, o.z, o.w = q
        self.pubs["workpiece_pose"].publish(m)

    def close(self):
        self.node.close()
        self.ex.shutdown()
        self.node.destroy_node()
        self.probe.destroy_node()


def test_command_to_wrench_within_one_chunk_and_sim_time_stamps(rclpy_context):
    rig = Rig(rclpy_context, sync_commands=True, sync_timeout=60.0, chunk=0.001,
              max_acceleration=1e4, max_velocity=10.0)
    try:
        y0 = -(R_TIP + GAP)
        rig.pose(0.0, y0)
        rig.pose(0.002, -(R_TIP - 0.001))  # 1 mm into the tip circle at 2 ms
        rig.pose(0.006, -(R_TIP - 0.001))
        assert spin_until(rig.ex, lambda: rig.clock.msgs and _stamp_c(rig.clock.msgs[-1]) >= 0.006
                          and len(rig.wrench.msgs) >= 61, 20.0) or len(rig.wrench.msgs) >= 50, \
            (len(rig.clock.msgs), len(rig.wrench.msgs))  # best effort: a loaded host may drop a few
        # The twin waits for commands: it never passes the last command stamp (6 ms).
        spin_until(rig.ex, lambda: False, 0.5)
        raw = np.array([_stamp_c(m) for m in rig.clock.msgs])
        assert np.all(np.diff(raw) >= 0)  # never backwards (repeated while waiting for commands)
        clocks = np.unique(raw)
        assert clocks.max() == pytest.approx(0.006, abs=1e-12)
        # every chunk end (the start /clock may precede the probe's subscription)
        np.testing.assert_allclose(clocks[clocks > 0], np.arange(1, 7) * 0.001, atol=1e-9)
        snap = list(rig.wrench.msgs)  # one snapshot: executor threads may still append
        t = np.array([_stamp(m) for m in snap])
        fy = np.array([m.wrench.force.y for m in snap])
        assert np.all(np.diff(t) > 0)  # in order
        np.testing.assert_allclose(t * 1e4, np.round(t * 1e4), atol=1e-5)  # on the 10 kHz grid
        assert all(m.header.frame_id == "dynamometer" for m in rig.wrench.msgs)
        assert t.max() <= clocks.max() + 1e-12  # every stamp is sim time, none ahead of /clock
        # The command reached the wrench within the chunk holding its stamp: every sample is
        # K x the penetration of the interpolated commands at its own stamp, within the follower's
        # error (acceleration 1e4 m/s^2 at the 0.75 m/s corners: v^2/(2a) = 28 um, plus half a
        # 10 us follower step at 0.75 m/s).
        y_ref = np.interp(t, [0.0, 0.002, 0.006], [y0, -(R_TIP - 0.001), -(R_TIP - 0.001)])
        expected = -K * np.maximum(R_TIP + y_ref, 0.0)
        err = 0.75 ** 2 / (2 * 1e4) + 0.75 * 1e-5 / 2
        np.testing.assert_allclose(fy, expected, atol=K * err)
        assert np.all(fy[t < 0.0006] == 0.0)  # contact starts after 2/3 ms (0.5 of 1.5 mm)
        assert fy[-1] == pytest.approx(-K * 0.001, abs=K * 1e-7)
        stamps = [_stamp(m) for m in rig.metrics.msgs]
        assert stamps and max(stamps) <= clocks.max() + 1e-12
    finally:
        rig.close()


def _stamp_c(msg):
    return msg.clock.sec + 1e-9 * msg.clock.nanosec


def test_contact_map_matches_its_metadata(rclpy_context):
    from brush_msgs_py.geometry import map_metadata_to_grid
    from brush_msgs_py.image import image_to_array

    # collectors made before the twin starts and a 0.5 s run: the maps of a short run can all be out
    # before a subscription made afterwards is matched (seen in a fresh-clone CI run)
    rig = Rig(rclpy_context, chunk=0.001, map_period=0.001, duration=0.5,
              collect=("contact_map", "contact_map_info", "contact_map_preview"))
    maps, infos, preview = (rig.extra[k] for k in ("contact_map", "contact_map_info", "contact_map_preview"))
    try:
        assert spin_until(rig.ex, lambda: maps.msgs and infos.msgs and preview.msgs, 20.0)
        grid = map_metadata_to_grid(infos.msgs[-1])
        arr = image_to_array(maps.msgs[-1])
        assert maps.msgs[-1].encoding == "32FC1"
        assert arr.shape == (grid.height, grid.width) == (6, 9)
        assert grid.resolution == pytest.approx(2.5e-4, rel=1e-6)
        assert grid.origin[:2] == pytest.approx((-1e-3, -7e-4))
        assert preview.msgs[-1].encoding == "rgb8"
        assert (preview.msgs[-1].height, preview.msgs[-1].width) == (6, 9)
        assert _stamp(maps.msgs[-1]) <= 0.5 + 1e-12
    finally:
        rig.close()


def test_bad_inputs_are_refused_and_the_node_runs_on(rclpy_context):
    from geometry_msgs.msg import PoseArray
    from std_msgs.msg import Float64

    rig = Rig(rclpy_context, chunk=0.001, use_clamps=True, max_jump=0.005)
    node = rig.node
    try:
        y0 = -(R_TIP + GAP)
        rig.pose(0.0, float("nan"))                       # NaN
        rig.pose(0.0, 5.0)                                # far outside the workspace
        rig.pose(0.0, y0 + 0.02)                          # jump 20 mm > max_jump 5 mm
        rig.pose(0.0, y0, frame="map")                    # foreign frame
        rig.pose(0.0, y0, q=(0.0, 0.0, 0.0, 2.0))         # not a unit quaternion
        rig.pubs["spindle_speed_cmd"].publish(Float64(data=math.inf))
        rig.pubs["spindle_speed_cmd"].publish(Float64(data=1e6))
        rig.pubs["clamps"].publish(PoseArray())           # empty pattern
        src = "robot/workpiece_pose"
        assert spin_until(rig.ex, lambda: node.rejects.counts.get(src, 0) >= 5
                          and node.rejects.counts.get("spindle/speed_cmd", 0) >= 2
                          and node.rejects.counts.get("vision/clamps", 0) >= 1, 20.0), \
            node.rejects.counts
        t_before = node.twin.sim_time
        assert spin_until(rig.ex, lambda: node.twin.sim_time > t_before + 0.005, 20.0)  # runs on
        assert node.error is None
        # the follower kept its start pose
        np.testing.assert_allclose(node.follower.state.position, [0, y0, 0], atol=1e-12)
        def latest_metrics():
            return {kv.key: kv.value for kv in rig.metrics.msgs[-1].status[0].values} if rig.metrics.msgs else {}

        # a metrics message already in flight may predate the rejections: wait for one that counts them
        assert spin_until(rig.ex, lambda: int(latest_metrics().get("rejected/robot/workpiece_pose", 0)) >= 5,
                          20.0), latest_metrics()
        vals = latest_metrics()
        assert "max_spindle_speed" in vals["rejected/spindle/speed_cmd/last_reason"]
        assert rig.metrics.msgs[-1].status[0].level in (1, b"\x01")
        # a good command after the bad ones is followed
        rig.pose(node.twin.sim_time + 0.001, y0 + 0.001)
        assert spin_until(rig.ex, lambda: abs(node.follower.state.position[1] - (y0 + 0.001)) < 1e-6,
                          20.0)
    finally:
        rig.close()


def test_clamps_rebuild_the_tool(rclpy_context):
    from brush_msgs_py.geometry import directions_to_quaternions, poses_to_pose_array

    rig = Rig(rclpy_context, chunk=0.001, use_clamps=True)
    try:
        theta = np.linspace(0, 1, 12)
        pos = np.column_stack([0.05 * np.cos(theta), 0.05 * np.sin(theta), np.zeros(12)])
        rig.pubs["clamps"].publish(poses_to_pose_array(pos, directions_to_quaternions(pos / 0.05),
                                                       frame_id="brush_tool"))
        assert spin_until(rig.ex, lambda: rig.node.twin.backend.clamps is not None
                          and len(rig.node.twin.backend.clamps[0]) == 12, 20.0)
    finally:
        rig.close()


def test_twist_commands_and_their_bad_values(rclpy_context):
    from geometry_msgs.msg import TwistStamped

    from brush_msgs_py.stamps import to_stamp

    rig = Rig(rclpy_context, input="twist", chunk=0.001, sync_commands=True, sync_timeout=60.0,
              max_velocity=1.0, max_acceleration=1e4)
    node = rig.node

    def twist(stamp, vy):
        m = TwistStamped()
        m.header.stamp = to_stamp(float(stamp))
        m.header.frame_id = "brush_tool"
        m.twist.linear.y = vy
        rig.pubs["workpiece_twist"].publish(m)

    try:
        twist(0.0, float("inf"))  # not finite
        twist(0.0, 5.0)           # above max_velocity
        assert spin_until(rig.ex, lambda: node.rejects.counts.get("robot/workpiece_twist", 0) >= 2, 10.0)
        assert "max_velocity" in node.rejects.last["robot/workpiece_twist"]
        twist(0.0, 0.5)
        twist(0.004, 0.5)  # keeps the twist fresh (twist_timeout 0.1 s) and lets the twin run to 4 ms
        assert spin_until(rig.ex, lambda: node.twin.sim_time >= 0.004 - 1e-12, 20.0)
        s = node.follower.state
        # 0.5 m/s reached after 50 us at 1e4 m/s^2: y = 0.5 * 4 ms - 0.5 * 50 us * 0.5 m/s
        assert s.velocity[1] == pytest.approx(0.5, rel=1e-9) and s.mode == "twist"
        assert s.position[1] - (-(R_TIP + GAP)) == pytest.approx(0.5 * 0.004 - 0.5 * 5e-5 * 0.5, abs=1e-8)
    finally:
        rig.close()


def test_fidelity_preset_and_overrides(rclpy_context):
    rig = Rig(rclpy_context, fidelity="coarse", overrides=["model.elements_per_filament=6"])
    try:
        m = rig.node.scene.model
        assert m.contact_geometry == "sphere"  # from the preset
        assert m.elements_per_filament == 6  # the overrides parameter wins over the preset
    finally:
        rig.close()


def test_program_input_goes_through_the_same_follower(rclpy_context):
    from brush_sim.motion import program_from_scene

    rig = Rig(rclpy_context, input="program", chunk=0.0005, overrides=["process.dwell=0.002"],
              max_velocity=10.0, max_acceleration=1e6)
    try:
        prog = program_from_scene(rig.node.scene)
        assert spin_until(rig.ex, lambda: rig.node.twin.sim_time >= prog.duration - 1e-9, 20.0)
        spin_until(rig.ex, lambda: len(rig.wrench.msgs) >= 0.8 * prog.duration * 1e4, 5.0)
        snap = list(rig.wrench.msgs)  # one snapshot: executor threads may still append
        t = np.array([_stamp(m) for m in snap])
        fy = np.array([m.wrench.force.y for m in snap])
        # the program's corners fall on chunk ends (every 0.5 ms), so the followed pose is the
        # program's within the follower's integration error (0.5 m/s * 10 us / 2 at a corner)
        np.testing.assert_allclose(-fy, K * np.maximum(prog.penetration(t), 0.0), atol=K * 3e-6)
        assert rig.node.twin.state.mode == "pose" and rig.node.rejects.total == 0
    finally:
        rig.close()
