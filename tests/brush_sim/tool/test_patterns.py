"""Pattern generators: exact counts, ranges, seeds, guaranteed minimum distances (seam included)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from brush_sim.errors import UserError
from brush_sim.tool import generate, read_pattern_csv, write_pattern_csv
from brush_sim.tool._sampling import Strip, rsa
from brush_sim.tool.patterns import RSA_JAMMING_COVERAGE, max_min_distance

from ._ref import brute_nn, seam_pairs_min

C, W = 0.040, 0.008          # small mantle [m] used by most tests
DF = 0.0011                  # filament diameter [m]
REF_C, REF_W, REF_N = math.pi * 0.100, 0.020, 4094   # the seed-1 reference tool's mantle


def _area_count(density_per_mm2: float) -> int:
    return int(round(density_per_mm2 * C * W * 1e6))


@pytest.mark.parametrize("model,params", [
    ("square", {}), ("hexagonal", {}), ("hexagonal", {"noise": 1e-4, "min_distance": 8e-4}),
    ("random", {"min_distance": 8e-4}), ("poisson", {}),
])
@pytest.mark.parametrize("count", [1, 97, 211])
def test_exact_count_range_and_seed(model, params, count):
    uv = generate(model, count=count, circumference=C, width=W, seed=3, **params)
    assert uv.shape == (count, 2) and uv.dtype == np.float64
    assert (uv[:, 0] >= 0).all() and (uv[:, 0] < C).all()
    assert (uv[:, 1] >= 0).all() and (uv[:, 1] <= W).all()
    again = generate(model, count=count, circumference=C, width=W, seed=3, **params)
    np.testing.assert_array_equal(uv, again)


@pytest.mark.parametrize("model,params", [("random", {"min_distance": 8e-4}), ("poisson", {}),
                                          ("hexagonal", {"noise": 2e-4})])
def test_seed_changes_random_patterns(model, params):
    a = generate(model, count=150, circumference=C, width=W, seed=1, **params)
    b = generate(model, count=150, circumference=C, width=W, seed=2, **params)
    assert not np.allclose(np.sort(a, axis=0), np.sort(b, axis=0))


def test_density_gives_count():
    uv = generate("random", count=None, density=5e5, circumference=C, width=W, min_distance=5e-4)
    assert len(uv) == round(5e5 * C * W)
    with pytest.raises(UserError, match="not both"):
        generate("square", count=10, density=5e5, circumference=C, width=W)


@pytest.mark.parametrize("model", ["random", "poisson"])
def test_margin_keeps_centres_off_the_faces(model):
    uv = generate(model, count=150, circumference=C, width=W, seed=1, margin=0.5e-3)
    assert uv[:, 1].min() >= 0.5e-3 and uv[:, 1].max() <= W - 0.5e-3


def test_square_offset_and_rows():
    uv = generate("square", count=40, circumference=C, width=W, rows=4, offset_u=0.0)
    np.testing.assert_allclose(np.unique(uv[:, 0]), np.arange(10) * C / 10, atol=1e-15)
    np.testing.assert_allclose(np.unique(uv[:, 1]), (np.arange(4) + 0.5) * W / 4, atol=1e-15)


def test_square_grid_spacing_and_count():
    # 4094 on the reference mantle: 16 rows x 256 columns minus 2 sites (spread), pitches by hand
    uv = generate("square", count=REF_N, circumference=REF_C, width=REF_W)
    assert len(uv) == REF_N
    assert len(np.unique(np.round(uv[:, 1], 12))) == 16
    assert len(np.unique(np.round(uv[:, 0], 12))) == 256
    nn = brute_nn(uv[:600], REF_C)  # a sub-sample's NN distances can only be >= the grid's
    assert nn.min() == pytest.approx(REF_C / 256, rel=1e-9)
    assert brute_nn(uv, REF_C).min() == pytest.approx(min(REF_C / 256, REF_W / 16), rel=1e-9)


@pytest.mark.parametrize("model,params,dmin", [
    ("random", {"min_distance": 1.0e-3}, 1.0e-3),
    ("poisson", {"min_distance": 0.9e-3}, 0.9e-3),
    ("hexagonal", {"noise": 3e-4, "min_distance": 0.9e-3}, 0.9e-3),
])
def test_min_distance_guaranteed_across_the_seam(model, params, dmin):
    # a narrow mantle (circumference 12 d) makes many neighbour pairs meet only through the seam
    c, w = 12e-3, 10e-3
    n = int(0.5 * c * w / (math.pi * dmin**2 / 4))  # coverage 0.5 of exclusion discs: dense
    uv = generate(model, count=n, circumference=c, width=w, seed=5, **params)
    assert len(uv) == n
    assert brute_nn(uv, c).min() >= dmin * (1 - 1e-12)
    seam_count, seam_min = seam_pairs_min(uv, c, 1.5 * dmin)
    assert seam_count >= 5, "the test needs pairs that are neighbours only through the seam"
    assert seam_min >= dmin * (1 - 1e-12)


def test_hexagonal_noise_has_the_requested_spread():
    noise = 5e-5  # small against the pitch (~1 mm): no reflections at the edges, no hard core
    base = generate("hexagonal", count=400, circumference=C, width=W)
    uv = generate("hexagonal", count=400, circumference=C, width=W, seed=9, noise=noise)
    # each point's own site: the nearest one (noise << pitch), found by brute force with the seam
    du_all = uv[:, None, 0] - base[None, :, 0]
    du_all -= C * np.round(du_all / C)
    dv_all = uv[:, None, 1] - base[None, :, 1]
    site = np.argmin(du_all**2 + dv_all**2, axis=1)
    assert len(np.unique(site)) == 400
    rows = np.arange(400)
    du, dv = du_all[rows, site], dv_all[rows, site]
    base = base[site]
    d = np.concatenate([du, dv])
    inner = np.concatenate([np.ones(400, bool), (base[:, 1] > 4 * noise) & (base[:, 1] < W - 4 * noise)])
    # sample std of 800 Gaussian values: relative standard error 1/sqrt(2*800) = 2.5 %; allow 4 sigma
    assert np.std(d[inner]) == pytest.approx(noise, rel=0.10)


def test_hexagonal_lattice_is_hexagonal():
    uv = generate("hexagonal", count=REF_N, circumference=REF_C, width=REF_W)
    nn = brute_nn(uv[:800], REF_C)
    pitch_ideal = math.sqrt(REF_C * REF_W / REF_N / (math.sqrt(3) / 2))
    assert np.median(nn) == pytest.approx(pitch_ideal, rel=0.03)


def test_rsa_saturates_at_the_jamming_coverage():
    # periodic square box of side 40 d: no edges; each run ~1000 discs at saturation.
    # Reference: 0.5472 (Hinrichsen, Feder, Jossang 1986; Torquato 2002). Finite runs scatter by
    # ~0.003 in coverage; the tolerance 0.006 on the mean of two runs is about 3 standard errors.
    d, side = 1e-3, 40e-3
    cov = []
    for seed in (0, 1):
        strip = Strip(circumference=side, v_lo=0.0, v_hi=side, min_distance=d, periodic_v=True)
        pts = rsa(strip, np.random.default_rng(seed), count=None)
        cov.append(len(pts) * math.pi * d * d / 4 / side**2)
        # saturated: random probes all land within d of a disc centre
        probe = np.random.default_rng(99).uniform(0, side, (200_000, 2))
        assert not strip.free(probe).any()
    assert np.mean(cov) == pytest.approx(RSA_JAMMING_COVERAGE, abs=0.006)


def test_unreachable_min_distance_is_refused_with_the_reachable_value():
    with pytest.raises(UserError, match="at most about"):
        generate("random", count=REF_N, circumference=REF_C, width=REF_W, min_distance=DF)
    assert max_min_distance(REF_N, REF_C * REF_W) == pytest.approx(
        math.sqrt(4 * 0.547 * REF_C * REF_W / (math.pi * REF_N)), rel=1e-12)


def test_bad_input_is_a_user_error():
    with pytest.raises(UserError, match="unknown"):
        generate("spiral", count=10, circumference=C, width=W)
    with pytest.raises(UserError, match="no parameter"):
        generate("square", count=10, circumference=C, width=W, min_distance=1e-3)
    with pytest.raises(UserError, match="whole number"):
        generate("square", count=-3, circumference=C, width=W)
    with pytest.raises(UserError, match="not a number"):
        generate("random", count=10, circumference=C, width=W, min_distance="one mm")
    with pytest.raises(UserError, match="whole number"):
        generate("square", count=10, circumference=C, width=W, rows=2.5)
    # scene YAML reads 1e-3 as a string: accepted as the number it spells
    a = generate("random", count=30, circumference=C, width=W, seed=1, min_distance="1e-3")
    np.testing.assert_array_equal(a, generate("random", count=30, circumference=C, width=W, seed=1,
                                              min_distance=1e-3))
    with pytest.raises(UserError, match="lattice spacing"):
        generate("hexagonal", count=100, circumference=C, width=W, noise=1e-4, min_distance=5e-3)


def test_reference_tool_every_model(tmp_path):
    """The seed-1 tool (4094 x 1.1 mm on 314 x 20 mm, area fraction 0.62) from every model."""
    area_fraction = REF_N * math.pi * DF**2 / 4 / (REF_C * REF_W)
    assert area_fraction == pytest.approx(0.62, abs=0.005)
    got = {
        "square": generate("square", count=REF_N, circumference=REF_C, width=REF_W),
        "hexagonal": generate("hexagonal", count=REF_N, circumference=REF_C, width=REF_W,
                              noise=1.5e-4, min_distance=1.0e-3),
        "random": generate("random", count=REF_N, circumference=REF_C, width=REF_W, min_distance=1.0e-3),
        "poisson": generate("poisson", count=REF_N, circumference=REF_C, width=REF_W),
    }
    write_pattern_csv(tmp_path / "ref.csv", got["random"])
    got["measured"] = generate("measured", count=REF_N, circumference=REF_C, width=REF_W,
                               file=str(tmp_path / "ref.csv"))
    np.testing.assert_array_equal(got["measured"], got["random"])
    mins = {"square": REF_C / 256, "hexagonal": 1.0e-3, "random": 1.0e-3, "poisson": 0.95e-3,
            "measured": 1.0e-3}
    for model, uv in got.items():
        assert uv.shape == (REF_N, 2), model
        # cKDTree-free check on a slice across the seam (brute force over all points is 17M pairs)
        sl = uv[(uv[:, 0] < 0.02) | (uv[:, 0] > REF_C - 0.02)]
        assert brute_nn(sl, REF_C).min() >= mins[model] * (1 - 1e-9), model


def test_measured_round_trip(tmp_path):
    uv = generate("random", count=50, circumference=C, width=W, seed=2, min_distance=1e-3)
    path = write_pattern_csv(tmp_path / "p.csv", uv, radius=0.55e-3, metric=np.linspace(0, 1, 50))
    assert path.read_text().splitlines()[0] == "u_m,v_m,radius_m,metric"
    back = generate("measured", count=None, circumference=C, width=W, file=str(path))
    np.testing.assert_array_equal(back, uv)
    f = read_pattern_csv(path)
    assert np.allclose(f.radius, 0.55e-3) and f.metric[-1] == 1.0
    with pytest.raises(UserError, match="50 clamps but count 49"):
        generate("measured", count=49, circumference=C, width=W, file=str(path))
    with pytest.raises(UserError, match="outside"):
        generate("measured", count=None, circumference=C / 2, width=W, file=str(path))
    bad = tmp_path / "bad.csv"
    bad.write_text("x,y\n1,2\n")
    with pytest.raises(UserError, match="lacks u_m"):
        read_pattern_csv(bad)
    bad.write_text("u_m,v_m,radius_m,metric\n0.001,abc,,\n")
    with pytest.raises(UserError, match="line 2"):
        read_pattern_csv(bad)
