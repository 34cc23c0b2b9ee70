"""Round- and cup-brush layouts in the brush_tool frame, checked against hand geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest

from brush_sim.errors import UserError
from brush_sim.tool import cup_brush_clamps, root_overlaps, round_brush_clamps

R, B = 0.05, 0.02


def test_round_brush_positions_on_the_hub_and_radial():
    c = 2 * math.pi * R
    uv = np.array([[0.0, 0.0], [c / 4, B], [c / 2, B / 2], [c - 1e-9, 0.005]])
    pos, d = round_brush_clamps(hub_radius=R, width=B, uv=uv)
    np.testing.assert_allclose(pos[0], [R, 0.0, -B / 2], atol=1e-15)      # u = 0 on +x, v = 0 at -b/2
    np.testing.assert_allclose(pos[1], [0.0, R, B / 2], atol=1e-15)       # a quarter turn: +y
    np.testing.assert_allclose(pos[2], [-R, 0.0, 0.0], atol=1e-15)        # mid-plane at v = b/2
    np.testing.assert_allclose(pos[3], [R, -1e-9, -0.005], atol=1e-15)    # the seam closes
    np.testing.assert_allclose(np.hypot(pos[:, 0], pos[:, 1]), R, rtol=1e-12)
    np.testing.assert_allclose(d, pos * [1, 1, 0] / R, atol=1e-12)        # radial unit vectors


def test_round_brush_measured_angles():
    uv = np.array([[0.0, 0.01], [0.0, 0.01]])
    angles = np.array([[math.radians(10), 0.0], [0.0, math.radians(-5)]])
    _, d = round_brush_clamps(hub_radius=R, width=B, uv=uv, angles=angles)
    # at theta = 0: e_r = +x, e_theta = +y, e_z = +z
    np.testing.assert_allclose(d[0], [math.cos(math.radians(10)), math.sin(math.radians(10)), 0], atol=1e-12)
    np.testing.assert_allclose(d[1], [math.cos(math.radians(5)), 0, -math.sin(math.radians(5))], atol=1e-12)
    with pytest.raises(UserError, match="shape"):
        round_brush_clamps(hub_radius=R, width=B, uv=uv, angles=angles[:1])


def test_cup_brush_seed2():
    circles = [{"diameter": 5.34e-3, "count": 12, "phase": 0.0},
               {"diameter": 6.23e-3, "count": 24, "phase": math.pi / 24}]
    pos, d = cup_brush_clamps(circles=circles, mount_angle=math.radians(10))
    assert pos.shape == (36, 3) and d.shape == (36, 3)
    rad = np.hypot(pos[:, 0], pos[:, 1])
    np.testing.assert_allclose(rad[:12], 2.67e-3, rtol=1e-12)
    np.testing.assert_allclose(rad[12:], 3.115e-3, rtol=1e-12)
    np.testing.assert_allclose(pos[:, 2], 0.0)
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0, rtol=1e-12)
    # 10 deg from -z, leaning outward along the rod's own radial direction
    np.testing.assert_allclose(np.degrees(np.arccos(-d[:, 2])), 10.0, rtol=1e-9)
    radial = pos[:, :2] / rad[:, None]
    np.testing.assert_allclose(d[:, :2], math.sin(math.radians(10)) * radial, atol=1e-12)
    # tufts: outer rods at +-7.5 deg around each inner rod
    ang = np.degrees(np.arctan2(pos[:, 1], pos[:, 0])) % 360
    assert ang[12] == pytest.approx(7.5) and ang[13] == pytest.approx(22.5)
    # published geometry overlaps at the root: outer neighbours 2 r sin(pi/24) = 0.813 mm < 0.89 mm
    ov = root_overlaps(pos, 0.89e-3)
    outer_gap = 2 * 3.115e-3 * math.sin(math.pi / 24)
    assert ov.count > 0
    outer_pairs = ov.pairs[(ov.pairs >= 12).all(axis=1)]
    assert len(outer_pairs) == 24
    np.testing.assert_allclose(ov.distance[(ov.pairs >= 12).all(axis=1)], outer_gap, rtol=1e-9)
    assert ov.max_depth == pytest.approx(0.89e-3 - ov.distance.min())


def test_cup_brush_accepts_scene_circles_and_refuses_bad_ones():
    from brush_sim.scene import load_scene

    tool = load_scene("seed2_cup_brush").tool
    pos, _ = cup_brush_clamps(circles=tool.circles, mount_angle=tool.mount_angle)
    assert len(pos) == tool.filament_count == 36
    with pytest.raises(UserError, match="count"):
        cup_brush_clamps(circles=[{"diameter": 1e-3, "count": 0}], mount_angle=0.1)
    with pytest.raises(UserError, match="mount_angle"):
        cup_brush_clamps(circles=circles_one(), mount_angle=2.0)


def circles_one():
    return [{"diameter": 1e-3, "count": 3}]


def test_same_frame_as_the_vision_pipeline():
    """A measured CSV placed by the vision pipeline and by the tool layout lands on the same points."""
    from brush_sim.tool import generate
    from brush_sim.vision.geometry import clamps_to_body
    from brush_sim.vision.io import Clamps

    c = 2 * math.pi * R
    uv = generate("random", count=200, circumference=c, width=B, seed=3, min_distance=1e-3)
    pos, d = round_brush_clamps(hub_radius=R, width=B, uv=uv)
    n = len(uv)
    vpos, vdir = clamps_to_body(Clamps(u=uv[:, 0], v=uv[:, 1], radius=np.zeros(n), metric=np.ones(n)),
                                body_radius=R, width=B)
    np.testing.assert_allclose(pos, vpos, atol=1e-15)
    np.testing.assert_allclose(d, vdir, atol=1e-15)
