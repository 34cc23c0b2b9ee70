"""Stitching point sets with a known offset, suppression, and 2D -> 3D on the body."""

from __future__ import annotations

import math

import numpy as np
import pytest

from brush_sim.errors import UserError
from brush_sim.vision.geometry import body_to_clamps, clamps_to_body
from brush_sim.vision.io import Clamps
from brush_sim.vision.stitch import find_offset, stitch_halves, suppress_close
from brush_sim.vision.synth import random_pattern

D_F = 1.1e-3


def _clamps(uv, metric=None):
    uv = np.asarray(uv, float)
    return Clamps(u=uv[:, 0], v=uv[:, 1], radius=np.full(len(uv), D_F / 2),
                  metric=np.ones(len(uv)) if metric is None else metric)


@pytest.mark.parametrize("periodic", [False, True])
def test_stitch_recovers_a_known_offset_and_removes_duplicates(periodic):
    rng = np.random.default_rng(7)
    c = 0.06
    body = random_pattern(count=500, circumference=c, width=0.02, min_distance=D_F, seed=3,
                          margin=0.6 * D_F)
    left_off, right_off = -0.0005, 0.0045          # scan column 0 on the body [m]
    du_true = 0.0137 if periodic else 0.0011       # right scan starts later on the body
    arc = c if periodic else 0.04
    def half(off, start):
        u = (body[:, 0] - start) % c
        sel = (body[:, 1] >= off) & (body[:, 1] < off + 0.016) & (u < arc)
        noise = rng.normal(0, 5e-6, (int(sel.sum()), 2))
        return _clamps(np.column_stack([u[sel], body[sel, 1] - off]) + noise), sel
    left, sel_l = half(left_off, 0.0)
    right, sel_r = half(right_off, du_true)
    circ = c if periodic else None
    du, dv, n = find_offset(left, right, filament_diameter=D_F, circumference=circ)
    assert abs(dv - (right_off - left_off)) < 5e-6 and abs((du - du_true + c / 2) % c - c / 2) < 5e-6
    assert n > 100
    st = stitch_halves(left, right, filament_diameter=D_F, left_width=0.016, circumference=circ)
    expect = int((sel_l | sel_r).sum()) if periodic else None
    if periodic:
        assert len(st.clamps) == expect  # every clamp once, none lost at the seam
    # no two merged clamps closer than the suppression distance
    p = st.clamps.uv
    d = np.hypot(*(p[:, None, :] - p[None, :, :]).transpose(2, 0, 1))
    np.fill_diagonal(d, 1.0)
    assert d.min() > 0.8 * D_F


def test_stitch_without_common_band_is_a_user_error():
    a = _clamps(random_pattern(count=40, circumference=0.02, width=0.008, min_distance=D_F, seed=1))
    b = _clamps(random_pattern(count=40, circumference=0.02, width=0.008, min_distance=D_F, seed=2))
    with pytest.raises(UserError, match="stitching"):
        stitch_halves(a, b, filament_diameter=D_F, left_width=0.008)


def test_suppression_keeps_the_higher_metric():
    c = _clamps([[0, 0], [0.5e-3, 0], [3e-3, 0], [0.3139, 0]], metric=np.array([0.2, 0.9, 0.5, 0.4]))
    kept = suppress_close(c, 0.8 * D_F)
    np.testing.assert_allclose(np.sort(kept.u), [0.5e-3, 3e-3, 0.3139])
    kept = suppress_close(c, 0.8 * D_F, circumference=0.314)  # 0.3139 is 0.1 mm before u = 0
    np.testing.assert_allclose(np.sort(kept.u), [0.5e-3, 3e-3])


def test_clamps_on_the_body_cylinder():
    r, w = 0.05, 0.02
    c = _clamps([[0, 0.01], [math.pi * r / 2, 0.0], [math.pi * r, 0.02]])
    pts, dirs = clamps_to_body(c, body_radius=r, width=w)
    np.testing.assert_allclose(pts, [[r, 0, 0], [0, r, -0.01], [-r, 0, 0.01]], atol=1e-12)
    np.testing.assert_allclose(dirs, [[1, 0, 0], [0, 1, 0], [-1, 0, 0]], atol=1e-12)
    u, v = body_to_clamps(pts, width=w)
    np.testing.assert_allclose(u, c.u, atol=1e-12)
    np.testing.assert_allclose(v, c.v, atol=1e-12)
    pts2, _ = clamps_to_body(c, body_radius=r, width=w, axial_offset=-5e-4)
    np.testing.assert_allclose(pts2[:, 2] - pts[:, 2], -5e-4)
    with pytest.raises(UserError):
        clamps_to_body(c, body_radius=0.0, width=w)


def _detected_halves(seed: int, *, line: float = 0.008, width: float = 0.012, du_true: float = 0.0007,
                     arc: float = 0.010, miss: float = 0.05, false: float = 0.03):
    """Two half scans' detections of one random body: lines of ``line`` over ``width`` (overlap
    2 line - width), clamps whose disc a line end cuts lost (the border rule), a share missed,
    some false ones, 10 um of center noise."""
    rng = np.random.default_rng(seed)
    c = arc + 0.004
    body = random_pattern(count=int(round(0.65e6 * c * width)), circumference=c, width=width,
                          min_distance=D_F, seed=seed, margin=0.55 * D_F)
    offsets = (-0.0005, width - line + 0.0005)

    def half(off, start):
        u = body[:, 0] - start
        sel = ((body[:, 1] >= off + 0.55 * D_F) & (body[:, 1] < off + line - 0.55 * D_F)
               & (u >= 0) & (u < arc) & (rng.uniform(size=len(body)) > miss))
        uv = np.column_stack([u[sel], body[sel, 1] - off]) + rng.normal(0, 10e-6, (int(sel.sum()), 2))
        n_false = int(false * len(uv))
        fake = np.column_stack([rng.uniform(0, arc, n_false), rng.uniform(0, line, n_false)])
        return _clamps(np.vstack([uv, fake]))

    return half(offsets[0], 0.0), half(offsets[1], du_true), offsets[1] - offsets[0], du_true


@pytest.mark.parametrize("seed", range(8))
def test_stitch_finds_the_offset_of_a_small_overlap(seed):
    """3 mm overlap of 8 mm lines (~20 clamps in it, those cut by the line ends lost)."""
    left, right, dv_true, du_true = _detected_halves(seed)
    du, dv, n = find_offset(left, right, filament_diameter=D_F, expected_v=dv_true)
    assert abs(du - du_true) < 10e-6 and abs(dv - dv_true) < 10e-6, (du, dv, n)
    assert n >= 7


@pytest.mark.parametrize("prior_error", [-3e-3, 2.5e-3, 4e-3])
def test_stitch_finds_an_offset_far_from_the_files_prior(prior_error):
    """The halves' axial offsets in the files are wrong by more than 2 mm: the search covers
    every axial shift that leaves an overlap, the prior only breaks ties."""
    left, right, dv_true, du_true = _detected_halves(11, line=0.016, width=0.020, arc=0.03)
    du, dv, n = find_offset(left, right, filament_diameter=D_F, expected_v=dv_true + prior_error)
    assert abs(du - du_true) < 10e-6 and abs(dv - dv_true) < 10e-6, (du, dv, n)
    st = stitch_halves(left, right, filament_diameter=D_F, left_width=0.016,
                       expected_v=dv_true + prior_error)
    assert st.overlap_fraction > 0.8
