"""brush_sim.motion (programs vs hand-computed waypoints) and brush_sim.follower (follower vs
kinematic limits)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from brush_sim.errors import UserError
from brush_sim.follower import MotionLimits, TargetFollower, Workspace, workspace_from_scene
from brush_sim.motion import approach_dwell_retract, cup_path, program_from_scene


def seed1(**kw):
    args = dict(outer_diameter=0.150, infeed=0.001, feed_rate=0.5, dwell=0.114,
                spindle_speed=10.0 / 0.075, start_gap=0.0005)
    args.update(kw)
    return approach_dwell_retract(**args)


def test_seed1_waypoints_by_hand():
    p = seed1()
    # gap 0.5 mm + infeed 1 mm = 1.5 mm at 0.5 m/s = 3 ms; dwell 114 ms; retract 3 ms.
    assert p.duration == pytest.approx(0.120, abs=1e-12)
    assert p.dwell_window == pytest.approx((0.003, 0.117), abs=1e-12)
    np.testing.assert_allclose(p.position(0.0), [0, -0.0755, 0], atol=1e-12)
    np.testing.assert_allclose(p.position(0.0015), [0, -0.07475, 0], atol=1e-12)
    np.testing.assert_allclose(p.position(0.05), [0, -0.074, 0], atol=1e-12)
    np.testing.assert_allclose(p.velocity(0.001), [0, 0.5, 0], atol=1e-12)
    np.testing.assert_allclose(p.velocity(0.05), [0, 0, 0], atol=1e-12)
    np.testing.assert_allclose(p.velocity(0.118), [0, -0.5, 0], atol=1e-12)
    np.testing.assert_allclose(p.velocity(0.2), [0, 0, 0], atol=1e-12)
    assert p.penetration(0.05) == pytest.approx(0.001, abs=1e-12)
    assert p.penetration(0.0) == pytest.approx(-0.0005, abs=1e-12)
    assert [p.phase(t) for t in (0.001, 0.05, 0.118, 0.5)] == ["approach", "dwell", "retract", "after"]
    assert p.spindle_speed(0.05) == pytest.approx(133.3333333, rel=1e-9)


def test_seed1_vectorized_and_settle():
    p = seed1(settle_time=0.01)
    t = np.array([0.005, 0.0115, 0.02])
    pos = p.position(t)
    assert pos.shape == (3, 3)
    np.testing.assert_allclose(pos[:, 1], [-0.0755, -0.0755 + 0.5 * 0.0015, -0.074], atol=1e-12)
    assert p.dwell_window == pytest.approx((0.013, 0.127), abs=1e-12)
    ts, ps, vs = p.sample(1000.0)
    assert ts.size == int(p.duration * 1000) + 1 and ps.shape == vs.shape == (ts.size, 3)


def test_cup_path_by_hand():
    reach = 0.0089 * math.cos(math.radians(10))
    p = cup_path(tip_reach=reach, spindle_speed=31.4159, penetration=0.001, feed_rate=0.01,
                 lateral_speed=0.15, path_length=0.0515, pass_offsets=(-0.01, 0.0),
                 start_gap=0.0005, lift_speed=0.1, travel_speed=0.5)
    t_down = 0.0015 / 0.01  # 0.15 s
    t_pass = 0.0515 / 0.15
    t_lift = 0.0015 / 0.1
    t_travel = 0.01 / 0.5
    assert p.window("pass_1") == pytest.approx((t_down, t_down + t_pass), abs=1e-12)
    t2 = t_down + t_pass + t_lift + t_travel + t_down
    assert p.window("pass_2") == pytest.approx((t2, t2 + t_pass), abs=1e-12)
    assert p.duration == pytest.approx(t2 + t_pass + t_lift, abs=1e-12)
    # Mid pass 1: tool axis over plate x = 0 -> origin x = 0; plate surface 1 mm inside the tips.
    mid = t_down + 0.5 * t_pass
    np.testing.assert_allclose(p.position(mid), [0.0, -0.01, -(reach - 0.001)], atol=1e-12)
    # Tool moves +x over the plate in pass 1, so the plate moves -x in the tool frame.
    np.testing.assert_allclose(p.velocity(mid), [-0.15, 0, 0], atol=1e-12)
    np.testing.assert_allclose(p.velocity(0.05), [0, 0, 0.01], atol=1e-12)
    assert p.penetration(mid) == pytest.approx(0.001, abs=1e-12)
    np.testing.assert_allclose(p.velocity(t2 + 0.1), [0.15, 0, 0], atol=1e-12)
    assert p.dwell_window == p.window("pass_1")


def test_bad_program_values():
    with pytest.raises(UserError, match="feed_rate"):
        seed1(feed_rate=0.0)
    with pytest.raises(UserError, match="infeed"):
        seed1(infeed=0.08)
    with pytest.raises(UserError, match="dwell"):
        seed1(dwell=float("nan"))


def test_program_from_reference_scenes():
    from brush_sim import scene as scene_mod
    s1 = scene_mod.load_scene("seed1_round_brush")
    p1 = program_from_scene(s1)
    assert p1.dwell_window[1] - p1.dwell_window[0] == pytest.approx(s1.process.dwell)
    assert p1.penetration(np.mean(p1.dwell_window)) == pytest.approx(s1.process.infeed)
    s2 = scene_mod.load_scene("seed2_cup_brush")
    p2 = program_from_scene(s2)
    t0, t1 = p2.window("pass_1")
    assert (t1 - t0) * s2.process.lateral_speed == pytest.approx(s2.process.path_length)
    assert p2.penetration(0.5 * (t0 + t1)) == pytest.approx(s2.process.infeed)
    live = program_from_scene(s1, program="live")
    assert live.duration == 0.0 and live.penetration(0.0) == pytest.approx(-s1.process.start_gap)
    ws = workspace_from_scene(s1)
    assert ws.problem(p1.position(0.05)) is None
    assert ws.problem([0, -0.03, 0]) is not None  # inside the hub (R_h = 50 mm)
    with pytest.raises(UserError, match="cup"):
        program_from_scene(s1, program="cup_path")


def _follow(f, t_end, dt=1e-4):
    ts = np.arange(0.0, t_end + dt / 2, dt)
    pos, vel = [], []
    for t in ts:
        s = f.advance_to(t)
        pos.append(s.position)
        vel.append(s.velocity)
    return ts, np.array(pos), np.array(vel)


def test_follower_step_respects_limits_and_time_optimal():
    lim = MotionLimits(max_velocity=0.5, max_acceleration=20.0, max_jump=0.01)
    f = TargetFollower(position=[0, -0.08, 0], limits=lim)
    assert f.command_pose(0.0, [0, -0.075, 0]) is None
    ts, pos, vel = _follow(f, 0.06)
    speed = np.linalg.norm(vel, axis=1)
    assert speed.max() <= 0.5 + 1e-12
    accel = np.abs(np.diff(vel[:, 1])) / 1e-4
    assert accel.max() <= 20.0 * (1 + 1e-9)
    # Triangular time-optimal profile for 5 mm at a = 20 m/s^2 (v_peak 0.316 < 0.5): 2 sqrt(d/a).
    t_opt = 2 * math.sqrt(0.005 / 20.0)
    err = np.abs(pos[:, 1] + 0.075)
    t_reach = ts[np.argmax(err < 1e-5)]
    # The last 10 um of a time-optimal stop take sqrt(2 eps / a) = 1 ms; 2 samples of slack.
    t_eps = t_opt - math.sqrt(2 * 1e-5 / 20.0)
    assert t_eps - 2e-4 <= t_reach <= 1.25 * t_opt
    assert pos[:, 1].max() <= -0.075 + 1e-5  # overshoot below 10 um
    # Half-way (by time) the velocity is the peak sqrt(a d) within the step discretization.
    assert speed.max() == pytest.approx(math.sqrt(20.0 * 0.005), rel=0.03)


def test_follower_tracks_a_ramp_exactly_after_the_start():
    lim = MotionLimits(max_velocity=1.0, max_acceleration=200.0)
    f = TargetFollower(position=[0, -0.0755, 0], limits=lim)
    prog = seed1()
    for t in np.arange(0.0, prog.duration + 1e-9, 0.001):  # 1 kHz commands ahead of the follower
        assert f.command_pose(float(t), prog.position(t)) is None, t
    ts, pos, vel = _follow(f, 0.05)
    np.testing.assert_allclose(pos[-1], prog.position(0.05), atol=1e-7)
    # Acceleration limited start: 0.5 m/s reached after 2.5 ms, then the lag is made up.
    assert np.all(np.abs(np.diff(vel[:, 1])) / 1e-4 <= 200.0 * (1 + 1e-9))


def test_follower_refuses_bad_commands_and_keeps_state():
    ws = Workspace(lower=(-0.1, -0.1, -0.1), upper=(0.1, -0.05, 0.1))
    f = TargetFollower(position=[0, -0.08, 0], limits=MotionLimits(max_jump=0.005), workspace=ws)
    assert "non-finite" in f.command_pose(0.0, [0, float("nan"), 0])
    assert "non-finite" in f.command_pose(float("inf"), [0, -0.08, 0])
    assert "outside the workspace" in f.command_pose(0.0, [0, 5.0, 0])
    assert "jumps" in f.command_pose(0.0, [0, -0.07, 0])
    assert f.command_pose(0.01, [0, -0.078, 0]) is None
    assert "older" in f.command_pose(0.005, [0, -0.078, 0])
    assert "3 components" in f.command_pose(0.02, [1.0, 2.0])
    assert "max_velocity" in f.command_twist(0.0, [0, 5.0, 0])
    assert "not finite" in f.command_spindle_speed(float("nan"))
    assert "max_spindle_speed" in f.command_spindle_speed(1e6)
    s = f.advance_to(0.05)
    np.testing.assert_allclose(s.position, [0, -0.078, 0], atol=1e-6)


def test_follower_twist_timeout_workspace_and_spindle_ramp():
    ws = Workspace(lower=(-0.1, -0.1, -0.1), upper=(0.1, -0.05, 0.1))
    lim = MotionLimits(max_velocity=1.0, max_acceleration=100.0, twist_timeout=0.02,
                       max_spindle_acceleration=1000.0)
    f = TargetFollower(position=[0, -0.08, 0], limits=lim, workspace=ws)
    assert f.command_twist(0.0, [0.0, 0.5, 0.0]) is None
    assert f.command_spindle_speed(10.0) is None
    s = f.advance_to(0.005)
    # v = a t until 0.5 m/s at 5 ms; x = a t^2 / 2 = 1.25 mm.
    assert s.velocity[1] == pytest.approx(0.5, rel=1e-6)
    assert s.position[1] == pytest.approx(-0.08 + 0.00125, abs=1e-7)
    assert s.spindle_speed == pytest.approx(5.0, rel=1e-6)  # 1000 rad/s^2 * 5 ms
    s = f.advance_to(0.06)  # twist expired at 20 ms: decelerate to rest inside the box
    assert np.allclose(s.velocity, 0.0) and s.position[1] <= -0.05 + 1e-12
    assert f.command_twist(0.06, [0.0, 1.0, 0.0]) is None
    s = f.advance_to(0.1)
    assert s.position[1] == pytest.approx(-0.05) and s.velocity[1] == 0.0  # held at the boundary


def test_limits_validation():
    with pytest.raises(UserError, match="max_velocity"):
        MotionLimits(max_velocity=-1.0)
    with pytest.raises(UserError, match="gain"):
        MotionLimits(step=1e-3, gain=2000.0)


def test_follower_on_a_ramp_of_1khz_commands_stays_on_it():
    """Commands every 1 ms along a ramp the limits allow: after the start transient the follower is
    on the reference at every stamp (it follows each linear piece in one jump, within 1 nm)."""
    lim = MotionLimits(max_velocity=0.5, max_acceleration=1e3)
    f = TargetFollower(position=[0, -0.08, 0], limits=lim)
    v = 0.01  # [m/s], within the limits
    y = []
    for k in range(200):
        t = k * 1e-3
        assert f.command_pose(t, [0.0, -0.08 + v * t, 0.0]) is None
        y.append(f.advance_to(t).position[1])
    ref = -0.08 + v * np.arange(200) * 1e-3
    late = np.arange(200) > 20  # 20 ms: the braking feedback's transient after the start has decayed
    np.testing.assert_allclose(np.array(y)[late], ref[late], atol=1e-9)
    assert f.state.velocity[1] == pytest.approx(v, abs=1e-6)
