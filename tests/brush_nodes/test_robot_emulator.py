"""Robot emulator: commands follow /clock in sim time and match the program (hand-computed poses)."""

from __future__ import annotations

import numpy as np
import pytest

from tests.brush_nodes._ros_helpers import Collector, spin_until

pytestmark = pytest.mark.ros


def _run(ctx, overrides, clock_times):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from rosgraph_msgs.msg import Clock

    from brush_msgs_py.contract import TOPICS, message_class, qos_profile
    from brush_msgs_py.stamps import to_stamp
    from brush_nodes.robot_emulator import RobotEmulator

    emu = RobotEmulator(context=ctx, parameter_overrides=[Parameter("use_sim_time", value=True)]
                        + [Parameter(k, value=v) for k, v in overrides.items()])
    probe = rclpy.create_node("probe", context=ctx, namespace="/brush_cell")
    clock = probe.create_publisher(message_class("clock"), TOPICS["clock"].name, qos_profile("clock"))
    poses = Collector(probe, "workpiece_pose", depth=1000)
    twists = Collector(probe, "workpiece_twist", depth=1000)
    spindle = Collector(probe, "spindle_speed_cmd", depth=100)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(emu)
    ex.add_node(probe)
    try:
        assert spin_until(ex, lambda: clock.get_subscription_count() > 0
                          and emu.count_subscribers(TOPICS["workpiece_pose"].name) > 0, 10.0)
        for t in clock_times:
            clock.publish(Clock(clock=to_stamp(float(t))))
            target = emu._k
            spin_until(ex, lambda: emu._k > target, 2.0)
        key = "twist" if overrides.get("command") == "twist" else "pose"
        want = emu._k
        got = twists if key == "twist" else poses
        spin_until(ex, lambda: len(got.msgs) >= want and spindle.msgs, 5.0)
        return emu, poses.msgs, twists.msgs, spindle.msgs
    finally:
        ex.shutdown()
        emu.destroy_node()
        probe.destroy_node()


def test_pose_commands_in_sim_time(rclpy_context):
    emu, poses, _, spindle = _run(rclpy_context, {"rate": 1000.0, "lookahead": 0.002},
                                  [0.0, 0.001, 0.0025])
    # Clock at 2.5 ms + 2 ms lookahead -> stamps 0, 1, ..., 4 ms (5 commands).
    stamps = [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in poses]
    np.testing.assert_allclose(stamps, [0.0, 0.001, 0.002, 0.003, 0.004], atol=1e-12)
    y = [m.pose.position.y for m in poses]
    # Seed-1 scene: surface starts at d_b/2 + gap = 75.5 mm from the axis, approaches at 0.5 m/s
    # to 74 mm (a_e 1 mm) reached at 3 ms.
    np.testing.assert_allclose(y, [-0.0755, -0.0750, -0.0745, -0.0740, -0.0740], atol=1e-12)
    assert all(m.header.frame_id == "brush_tool" for m in poses)
    assert poses[0].pose.orientation.w == 1.0
    assert spindle[0].data == pytest.approx(10.0 / 0.075)  # v_b / (d_b / 2)


def test_twist_commands_and_start_time(rclpy_context):
    _, _, twists, _ = _run(rclpy_context, {"command": "twist", "rate": 500.0, "lookahead": 0.0,
                                           "start_time": 0.002}, [0.0, 0.004, 0.006])
    stamps = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in twists])
    np.testing.assert_allclose(stamps, [0.002, 0.004, 0.006], atol=1e-12)
    vy = [m.twist.linear.y for m in twists]
    # program time 0, 2, 4 ms: approach (0.5 m/s) until 3 ms, then dwell (0).
    np.testing.assert_allclose(vy, [0.5, 0.5, 0.0], atol=1e-12)


def test_wall_clock_controller_stamps_in_wall_time(rclpy_context):
    import time

    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from brush_nodes.robot_emulator import RobotEmulator
    from brush_sim.motion import program_from_scene
    from brush_sim.scene import load_scene

    emu = RobotEmulator(context=rclpy_context, parameter_overrides=[
        Parameter("use_sim_time", value=False), Parameter("rate", value=1000.0),
        Parameter("lookahead", value=0.0), Parameter("wall_rate", value=200.0)])
    probe = rclpy.create_node("probe", context=rclpy_context, namespace="/brush_cell")
    ex = SingleThreadedExecutor(context=rclpy_context)
    ex.add_node(emu)
    ex.add_node(probe)
    try:
        spin_until(ex, lambda: False, 0.2)
        assert emu.sent == 0 and emu.origin_ns == 0  # nobody listens: the program waits
        t_sub = time.time()
        poses = Collector(probe, "workpiece_pose", depth=1000)
        assert spin_until(ex, lambda: len(poses.msgs) >= 50, 10.0)
        t_end = time.time()
        stamps = np.array([m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in poses.msgs])
        assert t_sub - 0.01 <= emu.origin_ns * 1e-9 <= t_end  # program time 0 when someone listens
        np.testing.assert_array_equal(np.diff(stamps), 1_000_000)  # 1 kHz, integer ns
        assert stamps[0] == emu.origin_ns and stamps[-1] * 1e-9 <= t_end + 1e-3  # never ahead
        prog = program_from_scene(load_scene("seed1_round_brush"))
        y = [m.pose.position.y for m in poses.msgs]
        np.testing.assert_allclose(y, prog.position((stamps - stamps[0]) * 1e-9)[:, 1], atol=1e-12)
    finally:
        ex.shutdown()
        emu.destroy_node()
        probe.destroy_node()
