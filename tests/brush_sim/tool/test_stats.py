"""Pattern statistics against independent references: brute force, Poisson formulas, scipy."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import ks_2samp

from brush_sim.tool import generate, stats

from ._ref import brute_nn

C, W = 0.040, 0.008


def test_nn_distances_match_brute_force_with_seam():
    uv = generate("random", count=300, circumference=C, width=W, seed=4, min_distance=0.0)
    uv[0] = [1e-5, 4e-3]          # a pair that is close only through the seam
    uv[1] = [C - 1e-5, 4e-3]
    nn = stats.nn_distances(uv, circumference=C)
    np.testing.assert_allclose(nn, brute_nn(uv, C), rtol=1e-12)
    assert nn[0] == pytest.approx(2e-5, rel=1e-9)
    assert stats.min_distance(uv, circumference=C) == pytest.approx(2e-5, rel=1e-9)
    assert stats.density(uv, circumference=C, width=W) == pytest.approx(300 / (C * W))


def _mean_g_deviation(width: float, edge_correction: str) -> float:
    """Max over r <= 0.3 width of |mean G_hat - (1 - exp(-lambda pi r^2))|, 10 binomial patterns."""
    c, n = 0.5, 1000
    lam = n / (c * width)
    r = np.linspace(0.0, 0.3 * width, 60)   # estimators need r well below width / 2
    dev = [stats.g_function(generate("random", count=n, circumference=c, width=width, seed=s,
                                     min_distance=0.0), r, circumference=c, width=width,
                            edge_correction=edge_correction) - stats.poisson_g_function(lam, r)
           for s in range(10)]
    return float(np.abs(np.mean(dev, axis=0)).max())


def test_poisson_g_function_with_edge_correction():
    # A strip 4 mm wide at 0.5 points/mm^2: a third of the points lie within one mean NN distance
    # of an edge, so the raw ECDF is biased low (by ~0.05). The corrected estimators scatter by
    # sd ~0.01-0.02 per pattern near G = 0.5 (measured over 40 patterns); the mean of 10 by ~0.005,
    # the max over the r grid by about 3 of those: tolerance 0.03.
    for corr in ("hanisch", "border"):
        assert _mean_g_deviation(0.004, corr) < 0.03, corr
    assert _mean_g_deviation(0.004, "none") > 0.04  # the edge bias the correction removes


def test_pair_correlation_of_poisson_and_hard_core():
    c, w, n = 0.2, 0.01, 2000
    r_max = 4e-3
    gs = []
    for s in range(4):
        uv = generate("random", count=n, circumference=c, width=w, seed=s, min_distance=0.0)
        r, g = stats.pair_correlation(uv, circumference=c, width=w, r_max=r_max, bins=8)
        gs.append(g)
    g = np.mean(gs, axis=0)
    # pairs per bin >= ~1500 in the first bin: relative standard error <= 2.6 %, 4 sigma ~ 0.1
    np.testing.assert_allclose(g, 1.0, atol=0.1)
    assert abs(g[2:].mean() - 1.0) < 0.02  # the outer bins pooled: ~1e5 pairs, error < 0.5 %
    hc = generate("random", count=1200, circumference=c, width=w, seed=0, min_distance=1e-3)
    r, g = stats.pair_correlation(hc, circumference=c, width=w, r_max=r_max, bins=40)
    assert (g[r < 0.95e-3] == 0).all()      # nothing inside the hard core
    assert g[(r > 1e-3) & (r < 1.2e-3)].max() > 1.2   # RSA's contact peak


def test_ks_distance_matches_scipy():
    rng = np.random.default_rng(0)
    a, b = rng.normal(0, 1, 500), rng.normal(0.2, 1.1, 300)
    assert stats.ks_distance(a, b) == pytest.approx(ks_2samp(a, b).statistic, abs=1e-12)


def test_compare_separates_models_and_not_seeds():
    kw = dict(count=250, circumference=C, width=W)
    r1 = generate("random", seed=1, min_distance=8e-4, **kw)
    r2 = generate("random", seed=2, min_distance=8e-4, **kw)
    sq = generate("square", **kw)
    same = stats.compare(r1, r2, circumference=C, width=W)
    diff = stats.compare(r1, sq, circumference=C, width=W)
    # two samples of 250 from one distribution: KS 99 % quantile 1.63*sqrt(2/250) = 0.146
    assert same.ks_nn < 0.146
    assert diff.ks_nn > 0.8 and diff.g_rms_difference > 5 * same.g_rms_difference
    assert same.density_ratio == 1.0


def test_summarize_reference_values():
    uv = generate("square", count=400, circumference=C, width=W, rows=10)  # 40 columns: 1 x 0.8 mm
    s = stats.summarize(uv, circumference=C, width=W, filament_diameter=0.75e-3)
    assert s.count == 400 and s.nn_min == pytest.approx(0.8e-3) and s.nn_mean == pytest.approx(0.8e-3)
    assert s.area_fraction == pytest.approx(400 * math.pi * 0.75e-3**2 / 4 / (C * W))
    assert s.near_touching_fraction == 1.0 and s.overlapping_fraction == 0.0   # 0.8 < 1.1 * 0.75


@pytest.mark.parametrize("model,name,value,rel", [
    ("random", "min_distance", 0.80e-3, 0.05),
    ("hexagonal", "noise", 0.15e-3, 0.15),
    ("poisson", "min_distance", 0.90e-3, 0.05),
])
def test_fit_recovers_known_parameters(model, name, value, rel):
    # Target and fit use different seeds, so the fit sees a new realization. Fitted / true value over
    # 6 target seeds (measured on this mantle, ~470 points): random 0.99 +- 0.01, hexagonal
    # 1.06 +- 0.04, poisson 0.99 +- 0.003; the tolerances cover bias plus about 2 sd.
    c, w, n = 0.06, 0.012, 470
    target = generate(model, count=n, circumference=c, width=w, seed=123, **{name: value})
    res = stats.fit(model, target, circumference=c, width=w, seed=7)
    assert res.count == n
    assert res.params[name] == pytest.approx(value, rel=rel)
    assert res.ks_nn < 0.15


def test_fit_on_a_window_of_a_large_target():
    # 1400 points, fitted on a window of ~400 of them: same answer as the whole within the scatter
    c, w, n = 0.18, 0.012, 1400
    target = generate("hexagonal", count=n, circumference=c, width=w, seed=5, noise=0.15e-3)
    win = stats.fit("hexagonal", target, circumference=c, width=w, seed=7, max_points=400)
    full = stats.fit("hexagonal", target, circumference=c, width=w, seed=7, max_points=None)
    assert win.count == full.count == n
    assert win.params["noise"] == pytest.approx(0.15e-3, rel=0.15)
    assert win.params["noise"] == pytest.approx(full.params["noise"], rel=0.15)


def test_fit_square_rows():
    target = generate("square", count=300, circumference=C, width=W, rows=6)
    res = stats.fit("square", target, circumference=C, width=W)
    assert res.params == {"rows": 6} and res.objective == 0.0
