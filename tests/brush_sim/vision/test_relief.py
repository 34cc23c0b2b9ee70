"""The relief detector's steps and its gain on the failure-mode presets (small cropped scans)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from brush_sim.vision.evaluate import match_clamps
from brush_sim.vision.pipeline import DetectConfig, detect_scan
from brush_sim.vision.relief import ReliefConfig, epoxy_surface, lower_side_sigma

from .conftest import make_patch


def test_lower_side_sigma_ignores_the_high_side():
    rng = np.random.default_rng(0)
    epoxy = rng.normal(5e-6, 2e-6, 60_000)
    clamps = rng.uniform(10e-6, 100e-6, 40_000)  # 40 % of the pixels, all above
    mode, sigma = lower_side_sigma(np.concatenate([epoxy, clamps]))
    assert mode == pytest.approx(5e-6, abs=0.3e-6) and sigma == pytest.approx(2e-6, rel=0.1)


def test_epoxy_surface_follows_a_curved_body_not_the_clamps():
    """Analytic image: a 60 um sinusoidal trend (8 d_f wavelength) with discs of 5 and 80 um on it."""
    d_px = 20.0
    yy, xx = np.mgrid[0:400, 0:300].astype(np.float64)
    trend = 60e-6 * np.sin(2 * math.pi * yy / (8 * d_px)) + 20e-6 * np.cos(2 * math.pi * xx / (11 * d_px))
    rng = np.random.default_rng(1)
    discs = np.zeros_like(trend)
    centers = [(30 + 34 * i + 8 * (j % 2), 30 + 30 * j) for i in range(10) for j in range(8)]
    heights = []
    for k, (cy, cx) in enumerate(centers):
        h = 5e-6 if k % 3 == 0 else 80e-6
        heights.append(h)
        discs = np.maximum(discs, h * ((yy - cy) ** 2 + (xx - cx) ** 2 <= 10.0 ** 2))
    img = (trend + discs + rng.normal(0, 0.5e-6, trend.shape)).astype(np.float32)
    surface, mask, sigma = epoxy_surface(img, d_px, ReliefConfig())
    epoxy = discs == 0
    inside = (xx > 30) & (xx < 270) & (yy > 30) & (yy < 370)  # 1.5 d_f from the image's borders
    err = (surface - trend)[epoxy & inside]
    assert float(np.sqrt(np.mean(err ** 2))) < 2e-6  # follows the crests (60 um) within 2 um
    relief = img - surface
    low = [relief[int(cy), int(cx)] for (cy, cx), h in zip(centers, heights) if h == 5e-6
           and inside[int(cy), int(cx)]]
    assert np.median(low) > 3.5e-6  # the 5 um clamps keep most of their relief
    assert sigma < 2e-6


@pytest.mark.parametrize("preset", ["lowrelief", "touching"])
def test_relief_detector_beats_the_global_gate(preset):
    scans, truth, geom = make_patch(preset, seed=22, arc=0.02)
    roi_u, roi_v = (1.1e-3 + geom.u_start_left, geom.u_start_left + geom.arc_length - 1.1e-3), (1.1e-3, 0.0069)
    res = {}
    for method in ("phase", "relief"):
        rep = detect_scan(scans[0], DetectConfig(filament_diameter=1.1e-3, method=method,
                                                 expect_full_revolution=False))
        res[method] = match_clamps(rep.clamps, truth, tolerance=0.275e-3, roi_u=roi_u, roi_v=roi_v)
    assert res["relief"].true_positives > 50
    assert res["relief"].precision >= 0.95, res["relief"].summary()
    assert res["relief"].recall >= res["phase"].recall + 0.08, (res["relief"].summary(),
                                                                res["phase"].summary())


def test_border_discs_need_the_same_evidence(easy_patch):
    """The scan's first row and last column cut through clamps: no false clamps on those borders
    (a cut disc is either not reported or reported within the tolerance of its true center)."""
    from scipy.spatial import cKDTree

    from brush_sim.vision.io import Scan

    scans, truth, geom = easy_patch
    scan = scans[0]
    d_f = 1.1e-3
    tu = truth.u[(truth.u > 2 * d_f) & (truth.v > d_f) & (truth.v < 0.006)]
    tv = truth.v[(truth.v > 0.004) & (truth.v < 0.007)]
    r0 = int(round(tu.min() / scan.pitch[0]))  # first row through a center (truth u: scan frame)
    c1 = int(round(tv.max() / scan.pitch[1]))  # last column through a center
    cut = Scan(height=scan.height[r0:, :c1].copy(), pitch=scan.pitch, source="cut")
    t_uv = np.column_stack([truth.u - r0 * scan.pitch[0], truth.v])
    tree = cKDTree(t_uv)
    for method in ("phase", "relief"):
        rep = detect_scan(cut, DetectConfig(filament_diameter=d_f, method=method,
                                            expect_full_revolution=False))
        c = rep.clamps
        border = (c.u < 0.5 * d_f) | (c.v > c1 * scan.pitch[1] - 0.5 * d_f)
        dist, _ = tree.query(c.uv[border])
        assert (dist < 0.25 * d_f).all(), (method, c.uv[border][dist >= 0.25 * d_f])


def test_ring_of_taller_neighbours_is_measured_from_the_epoxy_surface():
    """Analytic relief: a 6 um clamp ringed by six 60 um neighbours 0.85 d_f away, no epoxy
    samples on its ring: its contrast is its height over the surface (relief 0), not below
    its neighbours' tops."""
    from brush_sim.vision.relief import candidate_evidence

    d_px = 20.0
    yy, xx = np.mgrid[0:200, 0:200].astype(np.float64)
    relief = 6e-6 * ((yy - 100) ** 2 + (xx - 100) ** 2 <= 10.0 ** 2)
    for k in range(6):
        a = k * math.pi / 3
        cy, cx = 100 + 0.85 * d_px * math.sin(a), 100 + 0.85 * d_px * math.cos(a)
        relief = np.maximum(relief, 60e-6 * ((yy - cy) ** 2 + (xx - cx) ** 2 <= 10.0 ** 2))
    relief = relief.astype(np.float32)
    epoxy = np.zeros(relief.shape, bool)  # the neighbours cover the whole ring
    circle = np.array([[100.0, 100.0, 10.0]])
    off = candidate_evidence(relief, circle, 0.5e-6, epoxy=epoxy)
    on = candidate_evidence(relief, circle, 0.5e-6, epoxy=epoxy, surface_floor=True)
    assert off.contrast[0] < 0
    assert on.contrast[0] == pytest.approx(6e-6, abs=0.5e-6)


def test_seam_depth_shows_the_groove_between_pressed_clamps():
    """`touching` patch: between two pressed clamps (centers < 0.85 d_f apart) the scan at full
    resolution dips by a third of the lower top; across one clamp (two points 0.65 d_f apart
    through its center) it does not."""
    import warnings

    from brush_sim.vision.pipeline import DetectConfig
    from brush_sim.vision.relief import prepare_relief, seam_depth
    from scipy.spatial import cKDTree

    d_f = 1.1e-3
    scans, truth, _ = make_patch("touching", seed=3, arc=0.008)
    cfg = DetectConfig(filament_diameter=d_f, expect_full_revolution=False)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        work = prepare_relief(scans[0].height, scans[0].pitch, d_f, cfg.relief, cfg.preprocess,
                              expect_full=False)
    py, px = work.pixel
    d_px = d_f / px
    xy = np.column_stack([(truth.v - work.origin[1]) / px, (truth.u - work.origin[0]) / py])
    h, w = work.relief.shape
    inside = (xy[:, 0] > d_px) & (xy[:, 0] < w - d_px) & (xy[:, 1] > d_px) & (xy[:, 1] < h - d_px)
    pairs = cKDTree(xy).query_pairs(0.85 * d_px, output_type="ndarray")
    pairs = pairs[inside[pairs[:, 0]] & inside[pairs[:, 1]]]
    assert len(pairs) >= 10
    depth, top = seam_depth(work, xy[pairs[:, 0]], xy[pairs[:, 1]])
    single = xy[inside][:40]
    dv = np.array([0.325 * d_px, 0.0])
    depth1, top1 = seam_depth(work, single - dv, single + dv)
    pressed, one = top > 20e-6, top1 > 20e-6  # tops on data (the seam rule needs 30 sigmas)
    assert pressed.sum() >= 10 and one.sum() >= 20
    assert np.median(depth[pressed] / top[pressed]) > 0.25
    assert np.median(depth1[one] / top1[one]) < 0.12


def test_noise_floor_bench_counts_fewer_maxima_at_higher_thresholds(capsys):
    """`brush-sim bench vision --noise-floor` on one small clamp-free render: a contrast sigma
    of a few tenths of a um, and noise maxima and ideal recall both falling with the threshold."""
    import re

    from brush_sim.cli import main

    rc = main(["bench", "vision", "--noise-floor", "--presets", "lowrelief", "--diameters", "1.1",
               "--arc", "0.012", "--seed", "3", "--no-write"])
    assert rc == 0
    rows = [r for r in capsys.readouterr().out.splitlines() if r.startswith("| lowrelief |")]
    assert len(rows) >= 5
    cells = [[c.strip() for c in r.strip("|").split("|")] for r in rows]
    sigma = float(cells[0][2])
    fp = [float(c[4]) for c in cells]
    rec = [float(re.sub("%", "", c[7])) for c in cells]
    assert 0.05 < sigma < 1.5
    assert all(a >= b for a, b in zip(fp, fp[1:])) and fp[0] > fp[-1]
    assert all(a >= b for a, b in zip(rec, rec[1:]))


def _discs_image(shape, circles, heights):
    yy, xx = np.mgrid[0:shape[0], 0:shape[1]].astype(np.float64)
    img = np.zeros(shape)
    for (cx, cy, r), h in zip(circles, heights):
        img = np.maximum(img, h * ((yy - cy) ** 2 + (xx - cx) ** 2 <= r * r))
    return img


def test_clamp_model_renders_tops_and_skirts_as_the_relief_shows_them():
    """Analytic relief: blurred discs of 80 and 20 um; the model of the same circles matches
    their tops and, outside the rims, most of their skirts (the pixel discs drawn in the relief
    and the model's anti-aliased ones differ by a pixel's area along the rim)."""
    import cv2

    from brush_sim.vision.relief import clamp_model

    circles = np.array([[50.0, 50.0, 10.0], [72.0, 55.0, 10.0], [40.0, 80.0, 9.5]])
    relief = cv2.GaussianBlur(_discs_image((120, 120), circles, [80e-6, 80e-6, 20e-6]).astype(np.float32),
                              (0, 0), 1.5)
    model = clamp_model(relief, circles, 1.5)
    for (cx, cy, _), h in zip(circles, [80e-6, 80e-6, 20e-6]):
        assert model[int(cy), int(cx)] == pytest.approx(h, rel=0.02)
    yy, xx = np.mgrid[0:120, 0:120]
    dist = np.min([np.hypot(xx - cx, yy - cy) - r for cx, cy, r in circles], axis=0)
    skirt = (dist > 2.5) & (dist < 6)
    assert relief[skirt].mean() > 0.5e-6  # there is a skirt to model
    assert np.abs(relief - model)[skirt].mean() < 0.25 * relief[skirt].mean()
    assert np.abs(relief - model)[skirt].max() < 0.3 * relief[skirt].max()
    assert np.abs(model[dist > 8]).max() < 0.05e-6


def test_residual_pass_finds_a_low_clamp_beside_tall_ones_and_nothing_on_bare_epoxy():
    """A 4 um clamp 1.0 d_f from three 80 um ones (found), white noise 0.3 um: found on the
    residual near its center; without it, nothing is found."""
    import cv2
    from types import SimpleNamespace

    from brush_sim.vision.relief import ReliefConfig, residual_pass

    d_px = 20.0
    low = (100.0, 100.0, 10.0)
    tall = np.array([[100.0 + d_px * math.cos(a), 100.0 + d_px * math.sin(a), 10.0]
                     for a in (0.3, 2.4, 4.3)])
    rc = ReliefConfig()
    rng = np.random.default_rng(3)
    for with_low in (True, False):
        circles = np.vstack([tall, [low]]) if with_low else tall
        heights = [80e-6] * 3 + ([4e-6] if with_low else [])
        raw = _discs_image((200, 200), circles, heights) + rng.normal(0, 0.3e-6, (200, 200))
        relief = cv2.GaussianBlur(raw.astype(np.float32), (0, 0), rc.smooth_px)
        work = SimpleNamespace(relief=relief, nodata=np.zeros(relief.shape, bool), sigma_px=0.3e-6)
        out, _ = residual_pass(work, tall, d_px, rc)
        if with_low:
            assert len(out) == 1, out
            assert math.hypot(out[0, 0] - low[0], out[0, 1] - low[1]) < 0.15 * d_px
        else:
            assert len(out) == 0, out


def test_disc_profile_counts_the_rim_sectors_of_a_disc_not_of_a_slope():
    """A 5 um disc shows its rim step in all 6 sectors; a plane sloping 5 um per d_f through the
    same place has no disc profile (centre and outside level) and a step on one side at most."""
    from brush_sim.vision.relief import _disc_profile

    d_px = 20.0
    disc = _discs_image((100, 100), [(50.0, 50.0, 10.0)], [5e-6]).astype(np.float32)
    xx = np.mgrid[0:100, 0:100][1].astype(np.float32)
    slope = (5e-6 * (xx - 50) / d_px).astype(np.float32)
    one = np.ones((100, 100), np.float32)
    at = (np.array([50.0]), np.array([50.0]), np.array([10.0]))
    centre, ring, outside, sectors = _disc_profile(disc, one, *at)
    assert sectors[0] == 6 and centre[0] - outside[0] == pytest.approx(5e-6, rel=0.05)
    centre, ring, outside, sectors = _disc_profile(slope, one, *at)
    assert abs(centre[0] - outside[0]) < 0.2e-6 and sectors[0] <= 3
