"""Sensors (docs/physics.md section 6) on a static contact with known force, against hand computations."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.brush_sim.dem._contact_harness import Bodies, sensors, settings

R, H = 0.55e-3, 1.25e-3


def test_static_contact_feeds_wrench_map_area_and_tip_forces():
    from brush_sim.dem.contacts import WorkpieceContacts
    from brush_sim.dem.sensors import MapGrid, contact_metrics
    from brush_sim.dem.workpieces import Workpiece

    delta, k, dt, rate = 2e-6, 4e6, 1e-7, 1e5  # 100 steps per wrench sample
    grid = MapGrid.covering(x_range=(-0.005, 0.005), z_range=(-0.005, 0.005), pitch=0.25e-3)
    # one vertical tip element (tip down; its cap ends at the segment end, x + H) at a non-node point,
    # one far away (no contact)
    b = Bodies(x=[(0.00033, H - delta, -0.00071), (0.0, 0.01, 0.0)], directions=[(0, -1, 0), (0, -1, 0)], tips=True)
    wpc = Workpiece(kind="plate", size=(0.02, 0.02), thickness=0.01)
    sens = sensors(2, dt=dt, grid=grid, total_contact_area=True, tip_forces=True, rate=rate)
    sens.pose = wpc.pose
    ev = WorkpieceContacts(b.model, settings(friction=False, k_workpiece=k), wpc, sens)
    sens.set_window(True)
    steps = 300
    for _ in range(steps):
        b.forces([ev, sens], dt)
    # positions are float32: the 2 um overlap is quantized to ~1e-10 m, so F_n is known to ~1e-4
    fn = k * delta
    t, f, tq = sens.read_series()
    assert len(t) == 3 and t == pytest.approx([1e-5, 2e-5, 3e-5])
    # force on the workpiece: -F_n along the plate normal (y), dynamometer frame = workpiece axes
    assert f == pytest.approx(np.tile([0.0, -fn, 0.0], (3, 1)), abs=2e-4 * fn)
    # torque about the dynamometer origin (0, 0, 0 here): r x F with r = contact point (x, 0, z)
    c = np.array([0.00033, 0.0, -0.00071])
    assert tq[0] == pytest.approx(np.cross(c, [0.0, -fn, 0.0]), rel=3e-4)
    # bilinear node sharing conserves the force; mean over the window = F_n
    fmap = sens.force_map_mean()
    assert fmap.sum() == pytest.approx(-f[0, 1], rel=1e-5)
    assert np.count_nonzero(fmap) == 4
    m = contact_metrics(fmap, grid.node_area)
    assert m["contact_area"] == pytest.approx(4 * grid.node_area)
    assert m["pressure_max"] == pytest.approx(fmap.max() / grid.node_area)
    assert m["pressure_mean"] == pytest.approx(-f[0, 1] / 4 / grid.node_area, rel=1e-5)
    # total contact area: one patch pi (2 r delta - delta^2) per sample step (3 samples)
    assert sens.total_contact_area() == pytest.approx(3 * math.pi * (2 * R * delta - delta**2), rel=2e-4)
    tips = sens.tip_forces()
    assert tips[0, 0] == pytest.approx(-f[0, 1], rel=1e-5) and tips[1, 0] == 0.0


def test_sensors_nobody_asked_for_allocate_nothing():
    s = sensors(100, grid=None)
    a = s.arrays
    assert a.force_map.shape == (1, 1) and a.cf_map.shape == (1, 1) and a.tip_force.shape == (1,)
    assert a.map_on == 0 and a.cf_on == 0 and a.tip_on == 0 and a.area_on == 0 and a.slip_on == 0
    assert s.force_map_mean() is None and s.total_contact_area() is None and s.tip_forces() is None
