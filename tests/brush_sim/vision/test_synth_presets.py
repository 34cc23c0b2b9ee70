"""The failure-mode presets render what their parameters say (checked against geometry, not the detector)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from brush_sim.errors import UserError
from brush_sim.vision.synth import clamp_properties, contact_planes, render_scans
from brush_sim.vision.synth_presets import PRESETS, ScanGeometry, SynthPreset, get_preset

D_F = 1.1e-3
# one clamp on a flat, noiseless body: areas and profiles can be measured exactly
FLAT = SynthPreset(name="flat", clamp_height=50e-6, clamp_height_std=0.0, radius_std_rel=0.0,
                   out_of_round_rel=0.0, top_roughness=0.0, epoxy_roughness=0.0,
                   trend_tangential=0.0, trend_axial=0.0, dark_regions_per_m2=0.0, speed_wobble=0.0,
                   dropout_fraction=0.0, edge_dropout=0.0, noise=0.0, edge_width=2e-6)


def _render(preset, pattern, size=0.004):
    geom = ScanGeometry(width=size, line_length=size, left_offset=0.0, dx=5e-6, dy=5e-6,
                        arc_length=size)
    scans, _ = render_scans(np.asarray(pattern, float), preset, geom, halves=("left",), seed=0)
    h = scans[0].height
    return h - np.median(h[:5, :5]), 5e-6  # height above the epoxy [m], pixel [m]


def test_chipped_clamp_loses_the_circular_segment():
    depth = 0.4
    pre = replace(FLAT, chip_fraction=1.0, chip_depth_rel=depth)
    h, pix = _render(pre, [(0.002, 0.002)])
    props = clamp_properties(np.array([(0.002, 0.002)]), pre, seed=0, filament_diameter=D_F)
    d = props["chip_depth"][0]  # drawn in [0.3, 1] x chip_depth_rel
    assert 0.3 * depth <= d <= depth
    r = D_F / 2
    a = r * (1 - d)  # chord at distance a from the center
    segment = r * r * math.acos(a / r) - a * math.sqrt(r * r - a * a)
    area = float((h > 25e-6).sum()) * pix * pix
    assert area == pytest.approx(math.pi * r * r - segment, rel=0.03)


def test_elliptical_stub_keeps_its_area_and_has_the_drawn_axis_ratio():
    pre = replace(FLAT, ellipse_rel=0.4)
    h, pix = _render(pre, [(0.002, 0.002)])
    q = clamp_properties(np.array([(0.002, 0.002)]), pre, seed=0, filament_diameter=D_F)["axis_ratio"][0]
    assert 0.6 <= q <= 1.0
    mask = h > 25e-6
    assert mask.sum() * pix * pix == pytest.approx(math.pi * (D_F / 2) ** 2, rel=0.02)
    ys, xs = np.nonzero(mask)
    cov = np.cov(np.vstack([xs, ys]))
    ev = np.sort(np.linalg.eigvalsh(cov))
    assert math.sqrt(ev[0] / ev[1]) == pytest.approx(q, abs=0.02)  # b/a of a uniform ellipse


def test_pressed_neighbours_share_a_flat_face_with_a_seam():
    s = 0.8 * D_F
    pat = np.array([(0.002, 0.002 - s / 2), (0.002, 0.002 + s / 2)])
    props = clamp_properties(pat, FLAT, seed=0, filament_diameter=D_F)
    faces = contact_planes(props, 1.0)
    assert set(faces) == {0, 1}
    np.testing.assert_allclose(faces[0][0], [0.0, 1.0, s / 2], atol=1e-12)  # radical line, equal radii
    h, pix = _render(replace(FLAT, edge_width=15e-6), pat)
    row = h[int(round(0.002 / pix))]
    j = int(round(0.002 / pix))
    tops = max(row[j - 40], row[j + 40])
    assert row[j] < 0.5 * tops  # the seam between them is a groove, not one merged top
    # apart (1.1 d_f) they do not touch: no face
    far = clamp_properties(np.array([(0.002, 0.0), (0.002, 1.1 * D_F)]), FLAT, seed=0,
                           filament_diameter=D_F)
    assert contact_planes(far, 1.0) == {}


def test_tops_that_do_not_follow_the_trend_stay_flat():
    slope = 40e-6 / 1e-3  # epoxy rises 40 um per mm along v
    base = replace(FLAT, ripple_amplitude=0.0, clamp_height=60e-6, edge_width=5e-6)
    geom = ScanGeometry(width=0.004, line_length=0.004, left_offset=0.0, dx=5e-6, dy=5e-6,
                        arc_length=0.004)
    from brush_sim.vision import synth

    tops = {}
    for follow in (1.0, 0.0):
        pre = replace(base, top_follow=follow)
        props = clamp_properties(np.array([(0.002, 0.002)]), pre, seed=0, filament_diameter=D_F)
        fields = synth._BodyFields(pre, geom, 0)
        fields.curv = 0.0
        fields.trend = lambda u, v: np.broadcast_to((slope * v)[None, :], (len(u), len(v))).astype(np.float32)
        fields.trend_points = lambda u, v: slope * v
        h = synth.render_half(props, pre, geom, half="left", seed=0, fields=fields).height
        row = h[400]
        tops[follow] = row[330] - row[470]  # 0.35 mm either side of the center, on the top
    assert tops[1.0] == pytest.approx(-slope * 0.7e-3, abs=2e-6)  # rides on the epoxy's slope
    assert abs(tops[0.0]) < 2e-6  # flat cut top


def test_low_relief_preset_draws_log_uniform_reliefs():
    pre = get_preset("lowrelief")
    pat = np.column_stack([np.linspace(0, 0.3, 4000), np.full(4000, 0.01)])
    h = clamp_properties(pat, pre, seed=3, filament_diameter=D_F)["height"]
    assert h.min() >= 3e-6 and h.max() <= 100e-6
    assert np.median(h) == pytest.approx(math.sqrt(3e-6 * 100e-6), rel=0.1)  # log-uniform median
    assert np.mean(h < 10e-6) == pytest.approx(math.log(10 / 3) / math.log(100 / 3), abs=0.03)


def test_presets_are_documented_and_validated():
    from pathlib import Path

    doc = (Path(__file__).resolve().parents[3] / "docs" / "vision.md").read_text()
    for name in PRESETS:
        assert f"`{name}`" in doc, f"docs/vision.md does not describe preset {name}"
    with pytest.raises(UserError, match="relief_min"):
        SynthPreset(name="x", relief_min=0.0, relief_max=1e-5)
    with pytest.raises(UserError, match="top_follow"):
        SynthPreset(name="x", top_follow=2.0)
    with pytest.raises(UserError, match="unknown scan preset"):
        get_preset("nope")
