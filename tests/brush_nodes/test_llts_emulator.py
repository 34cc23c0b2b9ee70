"""LLTS emulator: every row of a scan file becomes one PointCloud2 profile, as a driver sends it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.brush_nodes._ros_helpers import Collector, spin_until

pytestmark = pytest.mark.ros


def test_profiles_match_the_scan_rows(rclpy_context, tmp_path):
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    import rclpy
    from brush_msgs_py.pointcloud import pointcloud_to_arrays
    from brush_nodes.llts_emulator import LltsEmulator
    from brush_sim.vision.io import Scan, save_scan

    rng = np.random.default_rng(0)
    h = rng.normal(0, 1e-5, (30, 17)).astype(np.float32)
    h[3, 5] = np.nan  # a dropout
    dy, dx = 1e-5, 5e-6
    path = save_scan(tmp_path / "scan.npz", Scan(height=h, pitch=(dy, dx), body_radius=0.05))
    omega = 2 * 2 * math.pi / 60  # 2 rpm -> line rate R omega / dy = 1047 Hz
    llts = LltsEmulator(context=rclpy_context, parameter_overrides=[
        Parameter("scan", value=str(path)), Parameter("rotation_speed", value=omega),
        Parameter("rows_per_tick", value=5), Parameter("start_delay", value=0.2)])
    assert llts.line_rate == pytest.approx(0.05 * omega / dy)
    probe = rclpy.create_node("probe", context=rclpy_context, namespace="/brush_cell")
    got = Collector(probe, "llts_profile", depth=1000)
    ex = SingleThreadedExecutor(context=rclpy_context)
    ex.add_node(llts)
    ex.add_node(probe)
    try:
        assert spin_until(ex, lambda: llts.finished and len(got.msgs) >= 30, 20.0), len(got.msgs)
        assert len(got.msgs) == 30
        from brush_msgs_py.stamps import stamp_to_ns

        ns = np.array([stamp_to_ns(m.header.stamp) for m in got.msgs], dtype=np.int64)
        np.testing.assert_allclose(np.diff(ns), 1e9 / llts.line_rate, atol=1.0)  # ns
        for i, m in enumerate(got.msgs):
            f = pointcloud_to_arrays(m)
            assert m.height == 1 and m.width == 17 and m.header.frame_id == "llts"
            np.testing.assert_array_equal(f["z"], h[i])  # NaN where the sensor saw nothing
            np.testing.assert_allclose(f["x"], np.arange(17) * dx, rtol=1e-6)
            assert not np.any(f["y"])
        assert not got.msgs[3].is_dense and got.msgs[4].is_dense
    finally:
        ex.shutdown()
        llts.destroy_node()
        probe.destroy_node()


def test_synthetic_scan_puts_clamps_only_on_the_clamp_area():
    """The demo's patch (21 mm line over the 20 mm body): every true clamp's disc lies on the
    mantle between the brush faces, and beyond the faces the scan reads nothing."""
    from brush_nodes.llts_emulator import CLAMP_MARGIN_REL, synthetic_scan

    scan, truth = synthetic_scan(preset="easy", seed=0, arc_length=0.012, line_length=0.021, dx=1e-5)
    d_f = 1.1e-3
    v_body = truth.v + scan.axial_offset
    assert len(truth) > 100
    assert v_body.min() >= CLAMP_MARGIN_REL * d_f - 1e-9
    assert v_body.max() <= 0.020 - CLAMP_MARGIN_REL * d_f + 1e-9
    cols_body = scan.axial_offset + scan.pitch[1] * np.arange(scan.shape[1])
    assert np.isnan(scan.height[:, cols_body < -1e-5]).all()
    assert np.isnan(scan.height[:, cols_body > 0.020 + 1e-5]).all()
