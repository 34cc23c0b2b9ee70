"""Pre-processing steps against independent numpy references."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from brush_sim.errors import UserError
from brush_sim.vision.preprocess import (PreprocessConfig, garble, normalize, resize_equal_axes,
                                         trim_revolution, working_pixel)


def test_garble_is_the_cell_median_ignoring_nan():
    rng = np.random.default_rng(1)
    img = rng.normal(size=(9, 7)).astype(np.float32)
    img[0, 0] = np.nan
    g = garble(img, 3)
    assert g.shape == (3, 3)
    for i in range(3):
        for j in range(3):
            cell = img[3 * i:3 * i + 3, 3 * j:3 * j + 3]
            assert np.isclose(g[i, j], np.median(cell[np.isfinite(cell)]), atol=1e-6)


def test_resize_is_a_nan_aware_block_mean_for_integer_factors():
    rng = np.random.default_rng(2)
    h = rng.normal(size=(40, 60)).astype(np.float32)
    h[5, 7] = np.nan
    # pitch 10 x 5 um onto 20 um pixels: blocks of 2 rows x 4 cols
    img, frac, (py, px) = resize_equal_axes(h, (10e-6, 5e-6), 20e-6)
    assert img.shape == (20, 15) and np.isclose(py, 20e-6) and np.isclose(px, 20e-6)
    block = h[4:6, 4:8]
    assert np.isclose(img[2, 1], np.nanmean(block), atol=1e-5)
    assert np.isclose(frac[2, 1], 7 / 8)
    assert np.isclose(img[0, 0], h[0:2, 0:4].mean(), atol=1e-5)


def test_normalize_maps_the_seed_range():
    out = normalize(np.array([-0.3e-3, -0.2e-3, 0.0, 0.1e-3, 0.5e-3]), -0.2e-3, 0.2e-3)
    np.testing.assert_allclose(out, [0, 0, 0.5, 0.75, 1.0], atol=1e-6)
    with pytest.raises(UserError):
        normalize(np.zeros(3), 1e-4, -1e-4)


def test_trim_to_one_revolution_and_short_scans():
    h = np.zeros((1050, 4), np.float32)
    out, full = trim_revolution(h, 1e-4, 0.1)  # 1000 rows per revolution
    assert full and out.shape[0] == 1000
    with pytest.warns(UserWarning, match="less than one revolution"):
        out, full = trim_revolution(h[:500], 1e-4, 0.1)
    assert not full and out.shape[0] == 500
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert trim_revolution(h[:500], 1e-4, 0.1, expect_full=False)[1] is False


def test_working_pixel_rejects_pitch_too_coarse_for_the_clamps():
    cfg = PreprocessConfig()
    assert np.isclose(working_pixel(1.1e-3, (10.47e-6, 5e-6), cfg), 55e-6)
    with pytest.raises(UserError, match="samples wide"):
        working_pixel(1.1e-3, (0.5e-3, 5e-6), cfg)  # d_f spans 2.2 profiles
    with pytest.warns(UserWarning, match="coarser than the working pixel"):
        assert working_pixel(1.1e-3, (100e-6, 5e-6), cfg) == 100e-6


def test_block_sums_with_partial_blocks_match_a_loop():
    from brush_sim.vision.preprocess import _bin_sums

    rng = np.random.default_rng(0)
    h = rng.normal(size=(103, 47)).astype(np.float32)
    h[rng.uniform(size=h.shape) < 0.1] = np.nan
    s, n = _bin_sums(h, 5, 11, chunk_rows=20)  # several chunks, a partial last row and column
    assert s.shape == (21, 5)
    for i in range(21):
        for j in range(5):
            b = h[5 * i:5 * i + 5, 11 * j:11 * j + 11]
            assert np.isclose(s[i, j], np.nansum(b), atol=1e-4)
            assert np.isclose(n[i, j], np.isfinite(b).sum(), atol=1e-3)  # float32 mean x 55
