"""Heightmap .npz and clamp CSV round trips and validation."""

from __future__ import annotations

import numpy as np
import pytest

from brush_sim.errors import UserError
from brush_sim.vision.io import Clamps, Scan, load_clamps, load_scan, save_clamps, save_scan


def test_scan_round_trip_keeps_values_and_optional_keys(tmp_path):
    h = np.random.default_rng(0).normal(0, 1e-4, (7, 5)).astype(np.float32)
    h[2, 3] = np.nan
    scan = Scan(height=h, pitch=(1.05e-5, 5e-6), body_radius=0.05, axial_offset=-5e-4,
                filament_diameter=1.1e-3)
    back = load_scan(save_scan(tmp_path / "s.npz", scan))
    np.testing.assert_array_equal(back.height, h)  # NaN positions compare equal too
    assert back.pitch == (1.05e-5, 5e-6)
    assert (back.body_radius, back.axial_offset, back.filament_diameter) == (0.05, -5e-4, 1.1e-3)
    bare = load_scan(save_scan(tmp_path / "b.npz", Scan(height=h, pitch=(1e-5, 5e-6)), compress=True))
    assert bare.body_radius is None and bare.axial_offset is None and bare.circumference is None


def test_missing_pitch_and_bad_shapes_are_user_errors(tmp_path):
    np.savez(tmp_path / "nopitch.npz", height=np.zeros((4, 4), np.float32))
    with pytest.raises(UserError, match="pitch"):
        load_scan(tmp_path / "nopitch.npz")
    np.savez(tmp_path / "flat1d.npz", height=np.zeros(10, np.float32), pitch=[1e-5, 5e-6])
    with pytest.raises(UserError, match="2-D"):
        load_scan(tmp_path / "flat1d.npz")
    with pytest.raises(UserError, match="metres"):
        Scan(height=np.zeros((4, 4), np.float32), pitch=(10.0, 5.0))  # px or mm, not m
    with pytest.raises(UserError, match="positive"):
        Scan(height=np.zeros((4, 4), np.float32), pitch=(0.0, 5e-6))
    with pytest.raises(UserError, match="no such"):
        load_scan(tmp_path / "absent.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(UserError, match="not a zip archive"):
        load_scan(tmp_path / "junk.npz")


def test_clamp_csv_round_trip_and_header(tmp_path):
    c = Clamps(u=[0.001, 0.3], v=[0.002, 0.019], radius=[5.5e-4, 5.4e-4], metric=[0.9, 0.1])
    path = save_clamps(tmp_path / "c.csv", c)
    assert path.read_text().splitlines()[0] == "u_m,v_m,radius_m,metric"
    back = load_clamps(path)
    for key in ("u", "v", "radius", "metric"):
        np.testing.assert_allclose(getattr(back, key), getattr(c, key), rtol=1e-8)
    (tmp_path / "uv.csv").write_text("u_m,v_m\n0.1,0.2\n")
    uv = load_clamps(tmp_path / "uv.csv")
    assert len(uv) == 1 and np.isnan(uv.radius[0]) and uv.metric[0] == 1.0
    (tmp_path / "empty_fields.csv").write_text("u_m,v_m,radius_m,metric\n0.1,0.2,,\n0.3,0.4,5e-4,0.5\n")
    ef = load_clamps(tmp_path / "empty_fields.csv")
    assert len(ef) == 2 and np.isnan(ef.radius[0]) and np.isnan(ef.metric[0]) and ef.metric[1] == 0.5
    (tmp_path / "junk.csv").write_text("u_m,v_m\n0.1,abc\n")
    with pytest.raises(UserError):
        load_clamps(tmp_path / "junk.csv")
    (tmp_path / "bad.csv").write_text("x,y\n1,2\n")
    with pytest.raises(UserError, match="u_m,v_m"):
        load_clamps(tmp_path / "bad.csv")


def test_detected_csv_loads_as_measured_pattern(tmp_path):
    from brush_sim.tool.patterns import read_pattern_csv

    c = Clamps(u=[0.001, 0.2], v=[0.003, 0.015], radius=[5.5e-4, 5.5e-4], metric=[0.5, 0.4])
    pf = read_pattern_csv(save_clamps(tmp_path / "m.csv", c))
    np.testing.assert_allclose(pf.uv, c.uv)
