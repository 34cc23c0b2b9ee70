"""Clamp detection on small synthetic patches (real sensor pitch) against the renderer's truth."""

from __future__ import annotations

import math

import numpy as np
import pytest

from brush_sim.errors import UserError
from brush_sim.vision.chaccum import find_circles_phase
from brush_sim.vision.evaluate import match_clamps
from brush_sim.vision.io import Clamps, Scan
from brush_sim.vision.stitch import suppress_close
from brush_sim.vision.pipeline import DetectConfig, detect_clamps, detect_scan

from .conftest import D_F


def _roi(geom, d_f=D_F):
    return (d_f, geom.arc_length - d_f), (0.0, geom.line_length - d_f)


def test_phase_accumulator_finds_ideal_discs_to_sub_pixel():
    rng = np.random.default_rng(3)
    yy, xx = np.mgrid[0:260, 0:260]
    img = np.zeros((260, 260), np.uint8)
    truth = []
    for i in range(3):
        for j in range(3):
            cx, cy, r = 45 + 85 * j + rng.uniform(-.5, .5), 45 + 85 * i + rng.uniform(-.5, .5), rng.uniform(9, 12)
            img[np.hypot(xx - cx, yy - cy) < r] = 255
            truth.append((cx, cy, r))
    truth = np.array(truth)
    found = find_circles_phase(img, 8.0, 13.0)
    found = found[found[:, 3] > 0.3 * found[:, 3].max()]
    kept = suppress_close(Clamps(u=found[:, 1], v=found[:, 0], radius=found[:, 2], metric=found[:, 3]), 15.0)
    found = np.column_stack([kept.v, kept.u, kept.radius, kept.metric])
    d = np.hypot(found[:, None, 0] - truth[None, :, 0], found[:, None, 1] - truth[None, :, 1])
    assert len(found) == 9 and d.min(0).max() < 0.35  # px
    best = found[d.argmin(0)]
    assert np.abs(best[:, 2] - truth[:, 2]).max() < 0.8  # radius decoded from the phase, px


@pytest.mark.parametrize("method", ["phase", "opencv-gradient"])
def test_easy_patch_precision_recall(easy_patch, method):
    scans, truth, geom = easy_patch
    res = detect_scan(scans[0], DetectConfig(filament_diameter=D_F, method=method,
                                             expect_full_revolution=False))
    roi_u, roi_v = _roi(geom)
    m = match_clamps(res.clamps, truth, tolerance=0.25 * D_F, roi_u=roi_u, roi_v=roi_v)
    assert m.true_positives > 25
    assert m.precision >= 0.97 and m.recall >= 0.97, m.summary()
    if method == "phase":
        assert m.center_rms < 25e-6, m.summary()


def test_paper_halves_stitched(paper_halves):
    scans, truth, geom = paper_halves
    rep = detect_clamps(scans, DetectConfig(filament_diameter=D_F, expect_full_revolution=False))
    st = rep.stitch
    assert abs(st.offset_u - (geom.u_start_right - geom.u_start_left)) < 30e-6
    assert abs(st.offset_v - (geom.right_offset - geom.left_offset)) < 30e-6
    du = geom.u_start_right - geom.u_start_left
    m = match_clamps(rep.clamps, truth, tolerance=0.25 * D_F, roi_u=(du + D_F, geom.arc_length - D_F))
    assert m.true_positives > 45
    assert m.precision >= 0.97 and m.recall >= 0.97, m.summary()


def test_bad_scans_raise_or_warn(easy_patch):
    scan = easy_patch[0][0]
    cfg = DetectConfig(filament_diameter=D_F, expect_full_revolution=False)
    nan = Scan(height=np.full((300, 400), np.nan, np.float32), pitch=scan.pitch)
    with pytest.raises(UserError, match="all NaN"):
        detect_scan(nan, cfg)
    flat = Scan(height=np.full((300, 400), 1e-3, np.float32), pitch=scan.pitch)
    with pytest.raises(UserError, match="flat"):
        detect_scan(flat, cfg)
    coarse = Scan(height=scan.height[::60, ::60].copy(), pitch=(scan.pitch[0] * 60, scan.pitch[1] * 60))
    with pytest.raises(UserError, match="samples wide"):
        detect_scan(coarse, cfg)
    with pytest.raises(UserError, match="filament diameter unknown"):
        detect_scan(Scan(height=scan.height, pitch=scan.pitch), DetectConfig())
    with pytest.raises(UserError, match="metres"):
        detect_scan(scan, DetectConfig(filament_diameter=1.1))


def test_short_scan_gives_a_warning_and_a_partial_result(easy_patch):
    scan = easy_patch[0][0]  # 10 mm of a 314 mm mantle, body_radius in the file
    with pytest.warns(UserWarning, match="less than one revolution"):
        res = detect_scan(scan, DetectConfig(filament_diameter=D_F))
    assert not res.full_revolution and len(res.clamps) > 40


def test_mostly_missing_scan_warns_and_still_detects(easy_patch):
    scans, truth, geom = easy_patch
    h = scans[0].height.copy()
    h[:, : int(0.6 * h.shape[1])] = np.nan
    scan = Scan(height=h, pitch=scans[0].pitch)
    with pytest.warns(UserWarning, match="no data"):
        res = detect_scan(scan, DetectConfig(filament_diameter=D_F))
    v_cut = 0.6 * h.shape[1] * scan.pitch[1]
    m = match_clamps(res.clamps, truth, tolerance=0.25 * D_F, roi_u=_roi(geom)[0],
                     roi_v=(v_cut + D_F, geom.line_length - D_F))
    assert m.recall >= 0.95 and m.precision >= 0.95, m.summary()


def test_full_revolution_wraps_the_seam():
    """A narrow strip around a small body: clamps across the scan start are found once."""
    from brush_sim.vision.synth import random_pattern, render_scans
    from brush_sim.vision.synth_presets import ScanGeometry, get_preset

    r_body = 0.0025  # 15.7 mm around
    geom = ScanGeometry(body_radius=r_body, width=0.004, line_length=0.004, left_offset=0.0,
                        dy=10e-6, u_start_left=0.0, arc_length=2 * math.pi * r_body * 1.01)
    c = geom.circumference
    pat = random_pattern(count=14, circumference=c, width=0.004, min_distance=1.3 * D_F, seed=4,
                         margin=0.6 * D_F)
    pat[0] = (0.0002, 0.002)  # straddles the seam
    scans, truth = render_scans(pat, get_preset("easy"), geom, halves=("left",), seed=4)
    res = detect_clamps(scans, DetectConfig(filament_diameter=D_F))
    assert res.circumference == pytest.approx(c)
    m = match_clamps(res.clamps, truth, tolerance=0.25 * D_F, circumference=c)
    assert m.false_positives == 0 and m.false_negatives == 0, m.summary()
