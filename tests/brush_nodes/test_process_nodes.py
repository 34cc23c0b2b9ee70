"""Robot emulator -> twin node (stand-in twin with F = -K * penetration): the twin follows the
seed-1 and seed-2 programs through ROS, so every wrench sample equals K times the program's
penetration at its sim-time stamp."""

from __future__ import annotations

import numpy as np
import pytest

from tests.brush_nodes._fake_twin import K, FakeBackend
from tests.brush_nodes._ros_helpers import Collector, spin_until

pytestmark = pytest.mark.ros


def _run(ctx, scene, overrides, chunk, end, rate):
    import rclpy
    from rclpy.executors import MultiThreadedExecutor
    from rclpy.parameter import Parameter as P

    from brush_nodes.robot_emulator import RobotEmulator
    from brush_nodes.twin_node import TwinNode

    twin = TwinNode(context=ctx, backend_factory=FakeBackend, parameter_overrides=[
        P("use_sim_time", value=True), P("scene", value=scene), P("overrides", value=overrides), P("chunk", value=chunk),
        P("duration", value=end), P("sync_commands", value=True), P("sync_timeout", value=20.0),
        P("max_velocity", value=10.0), P("max_acceleration", value=1e6)])
    robot = RobotEmulator(context=ctx, parameter_overrides=[
        P("use_sim_time", value=True), P("scene", value=scene), P("overrides", value=overrides),
        P("rate", value=rate), P("lookahead", value=2 * chunk)])
    probe = rclpy.create_node("probe", context=ctx, namespace="/brush_cell")
    wrench = Collector(probe, "wrench", depth=100000)
    ex = MultiThreadedExecutor(num_threads=3, context=ctx)
    for n in (twin, robot, probe):
        ex.add_node(n)
    try:
        ok = spin_until(ex, lambda: twin.twin is not None and twin.twin.sim_time >= end - 1e-12, 60.0)
        assert ok, f"twin at {twin.twin.sim_time if twin.twin else None} s, rejects {twin.rejects.counts}"
        n_expected = int(round(end * twin.scene.outputs.wrench_sample_rate)) + 1
        spin_until(ex, lambda: len(wrench.msgs) >= n_expected, 5.0)
        snap = list(wrench.msgs)  # one snapshot: executor threads may still append
        t = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in snap])
        fy = np.array([m.wrench.force.y for m in snap])
        return twin, t, fy, n_expected
    finally:
        twin.close()
        ex.shutdown()
        for n in (twin, robot, probe):
            n.destroy_node()


def test_seed1_program_through_the_nodes(rclpy_context):
    from brush_sim.motion import program_from_scene
    from brush_sim.scene import load_scene

    scene = load_scene("seed1_round_brush", overrides=["process.dwell=0.004"])
    prog = program_from_scene(scene)
    twin, t, fy, n = _run(rclpy_context, "seed1_round_brush", ["process.dwell=0.004"], 0.0005,
                          prog.duration, 20000.0)
    assert twin.rejects.total == 0, twin.rejects.last
    assert len(t) == n and np.all(np.diff(t) > 0)
    pen = np.maximum(prog.penetration(t), 0.0)
    # commands at 20 kHz sample the program's corners exactly (every corner is a multiple of
    # 50 us), so the followed motion is the program within the follower's integration error:
    # a velocity step dv costs dv * step / 2 = 0.5 m/s * 10 us / 2 = 2.5 um at a corner
    np.testing.assert_allclose(-fy, K * pen, atol=K * 3e-6)
    dwell = (t > prog.dwell_window[0]) & (t <= prog.dwell_window[1])
    assert np.allclose(-fy[dwell], K * scene.process.infeed, atol=K * 2e-6)


def test_seed2_cup_path_through_the_nodes(rclpy_context):
    from brush_sim.motion import program_from_scene
    from brush_sim.scene import load_scene

    # seed 2's own 1 mm (the scene runs 2 um, docs/stability.md): the path's following is checked
    # against a depth well above the follower's um-scale integration error
    ov = ["outputs.wrench_sample_rate=1000", "process.dwell=0.01", "process.infeed=0.001"]
    prog = program_from_scene(load_scene("seed2_cup_brush", overrides=ov))
    end = prog.window("pass_1")[0] + 0.05  # down, dwell and the start of pass 1
    twin, t, fy, n = _run(rclpy_context, "seed2_cup_brush", ov, 0.005, end, 2000.0)
    assert twin.rejects.total == 0, twin.rejects.last
    assert len(t) == n
    pen = np.maximum(prog.penetration(t), 0.0)
    np.testing.assert_allclose(-fy, K * pen, atol=K * 3e-6)
    assert -fy[-1] == pytest.approx(K * 0.001, abs=K * 2e-6)  # 1 mm penetration during the pass
    # the plate moves -x in the tool frame during pass 1 at the line speed
    s = twin.last_state
    assert s.velocity[0] == pytest.approx(-0.15, rel=1e-6) and s.mode == "pose"
