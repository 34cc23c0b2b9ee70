"""Statistics of clamp patterns on the mantle strip (periodic in u, bounded in v).

Patterns are arrays (N, 2) = (u, v) [m] with ``u`` in ``[0, circumference)``
and ``v`` in ``[0, width]``. Distances use the minimum image across the seam
(``u`` periodic); ``v`` is bounded, so functions of distance are edge
corrected where the edge would bias them:

- G-function (NN-distance CDF): Hanisch's estimator (default) or the border
  (reduced-sample) estimator; the eroded window of a strip is
  ``circumference x (width - 2 r)``.
- pair correlation g(r): histogram of pair distances with the translation
  correction ``width / (width - |dv|)`` (the strip overlaps its own shift
  ``(du, dv)`` over ``circumference x (width - |dv|)``).

For a homogeneous Poisson pattern of intensity ``lambda`` [1/m^2],
``G(r) = 1 - exp(-lambda pi r^2)`` and ``g(r) = 1``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from scipy.spatial import cKDTree

from brush_sim.errors import UserError

__all__ = [
    "density", "nn_distances", "edge_distances", "min_distance", "nn_histogram", "g_function",
    "poisson_g_function", "pair_correlation", "PatternStats", "summarize", "Comparison", "compare",
    "ks_distance", "FitResult", "fit",
]


def _check(uv: np.ndarray, circumference: float) -> np.ndarray:
    uv = np.asarray(uv, dtype=float)
    if uv.ndim != 2 or uv.shape[1] != 2:
        raise UserError(f"pattern must have shape (N, 2) = (u, v) [m], got {uv.shape}")
    if not (circumference > 0):
        raise UserError(f"circumference must be > 0 [m], got {circumference!r}")
    return uv


def _tree(uv: np.ndarray, circumference: float) -> tuple[cKDTree, np.ndarray]:
    pts = uv.copy()
    pts[:, 0] = np.mod(pts[:, 0], circumference)
    pts[pts[:, 0] >= circumference, 0] = 0.0
    pts[:, 1] -= pts[:, 1].min() if len(pts) else 0.0
    return cKDTree(pts, boxsize=[circumference, 0.0]), pts


def density(uv: np.ndarray, *, circumference: float, width: float) -> float:
    """Count density N / (circumference * width) [1/m^2]."""
    return len(_check(uv, circumference)) / (circumference * width)


def nn_distances(uv: np.ndarray, *, circumference: float) -> np.ndarray:
    """Distance [m] from each point to its nearest other point (periodic in u): shape (N,)."""
    uv = _check(uv, circumference)
    if len(uv) < 2:
        return np.full(len(uv), np.inf)
    tree, pts = _tree(uv, circumference)
    d, _ = tree.query(pts, k=2)
    return d[:, 1]


def edge_distances(uv: np.ndarray, *, width: float) -> np.ndarray:
    """Distance [m] from each point to the nearer mantle edge v = 0 or v = width: shape (N,)."""
    v = np.asarray(uv, dtype=float)[:, 1]
    return np.clip(np.minimum(v, width - v), 0.0, None)


def min_distance(uv: np.ndarray, *, circumference: float) -> float:
    """Smallest centre distance [m] of any two points (periodic in u); inf for N < 2."""
    nn = nn_distances(uv, circumference=circumference)
    return float(nn.min()) if len(nn) else math.inf


def nn_histogram(uv: np.ndarray, *, circumference: float, bins: int | np.ndarray = 40,
                 range: tuple[float, float] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Histogram of NN distances: (bin edges [m] (B+1,), probability density [1/m] (B,))."""
    nn = nn_distances(uv, circumference=circumference)
    dens, edges = np.histogram(nn[np.isfinite(nn)], bins=bins, range=range, density=True)
    return edges, dens


def g_function(uv: np.ndarray, r: np.ndarray, *, circumference: float, width: float,
               edge_correction: str = "hanisch") -> np.ndarray:
    """Nearest-neighbour distance CDF G(r) at radii ``r`` [m], edge corrected in v.

    ``edge_correction``: ``"hanisch"`` (points whose NN lies closer than their
    edge distance, weighted by the inverse eroded area), ``"border"``
    (reduced sample: at each r only points at least r from an edge) or
    ``"none"`` (the raw ECDF, biased low near edges).
    """
    r = np.asarray(r, dtype=float)
    nn = nn_distances(uv, circumference=circumference)
    if len(nn) == 0:
        return np.full(r.shape, np.nan)
    if edge_correction == "none":
        return np.searchsorted(np.sort(nn), r, side="right") / len(nn)
    b = edge_distances(uv, width=width)
    if edge_correction == "border":
        ok = b[None, :] >= r[..., None]
        hit = ok & (nn[None, :] <= r[..., None])
        with np.errstate(invalid="ignore", divide="ignore"):
            return hit.sum(axis=-1) / ok.sum(axis=-1)
    if edge_correction == "hanisch":
        usable = nn <= b
        eroded = circumference * (width - 2 * nn)
        wgt = np.where(usable & (eroded > 0), 1.0 / np.where(eroded > 0, eroded, 1.0), 0.0)
        order = np.argsort(nn)
        cum = np.concatenate([[0.0], np.cumsum(wgt[order])])
        idx = np.searchsorted(nn[order], r, side="right")
        total = cum[-1]
        return cum[idx] / total if total > 0 else np.full(r.shape, np.nan)
    raise UserError(f"edge_correction {edge_correction!r} is unknown; expected hanisch, border or none")


def poisson_g_function(intensity: float, r: np.ndarray) -> np.ndarray:
    """G(r) = 1 - exp(-lambda pi r^2) of a Poisson pattern of intensity ``lambda`` [1/m^2]."""
    r = np.asarray(r, dtype=float)
    return 1.0 - np.exp(-intensity * np.pi * r * r)


def pair_correlation(uv: np.ndarray, *, circumference: float, width: float, r_max: float,
                     bins: int = 40) -> tuple[np.ndarray, np.ndarray]:
    """Pair correlation g(r): (bin centres [m] (B,), g (B,)), translation-corrected in v."""
    uv = _check(uv, circumference)
    n = len(uv)
    edges = np.linspace(0.0, r_max, bins + 1)
    centres = 0.5 * (edges[1:] + edges[:-1])
    if n < 2:
        return centres, np.full(bins, np.nan)
    if r_max >= width:
        raise UserError(f"pair_correlation r_max {r_max:.4g} m must be below the width {width:.4g} m")
    tree, pts = _tree(uv, circumference)
    pairs = tree.query_pairs(r_max, output_type="ndarray")
    du = pts[pairs[:, 0], 0] - pts[pairs[:, 1], 0]
    du -= circumference * np.round(du / circumference)
    dv = pts[pairs[:, 0], 1] - pts[pairs[:, 1], 1]
    dist = np.hypot(du, dv)
    wgt = width / (width - np.abs(dv))
    sums, _ = np.histogram(dist, bins=edges, weights=wgt)
    area = circumference * width
    shell = np.pi * (edges[1:] ** 2 - edges[:-1] ** 2)
    return centres, 2.0 * sums * area / (n * (n - 1) * shell)


def ks_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Kolmogorov-Smirnov distance sup |F_a - F_b| of two samples' empirical CDFs."""
    a, b = np.sort(np.asarray(a, dtype=float)), np.sort(np.asarray(b, dtype=float))
    if len(a) == 0 or len(b) == 0:
        return math.nan
    x = np.concatenate([a, b])
    fa = np.searchsorted(a, x, side="right") / len(a)
    fb = np.searchsorted(b, x, side="right") / len(b)
    return float(np.abs(fa - fb).max())


@dataclass(frozen=True, kw_only=True)
class PatternStats:
    """Summary of one pattern; lengths [m], density [1/m^2], fractions in [0, 1]."""

    count: int
    density: float
    area_fraction: float  #: N pi d_f^2 / 4 / area (nan without filament_diameter)
    nn_mean: float
    nn_std: float
    nn_p05: float  #: 5th percentile of NN distances
    nn_min: float
    near_touching_fraction: float  #: points with an NN closer than (1 + touch_gap) d_f
    overlapping_fraction: float  #: points with an NN closer than d_f

    def as_dict(self) -> dict:
        return asdict(self)


def summarize(uv: np.ndarray, *, circumference: float, width: float,
              filament_diameter: float | None = None, touch_gap: float = 0.1) -> PatternStats:
    """Count, density, NN-distance summary and near-touching fractions of a pattern.

    A point is near-touching when its nearest neighbour is closer than
    ``(1 + touch_gap) * filament_diameter`` (surface gap below ``touch_gap``
    diameters); overlapping when closer than one diameter.
    """
    nn = nn_distances(uv, circumference=circumference)
    nn = nn[np.isfinite(nn)]
    n = len(uv)
    area = circumference * width
    df = filament_diameter
    has = df is not None and len(nn) > 0
    return PatternStats(
        count=n, density=n / area,
        area_fraction=n * math.pi * df * df / 4 / area if df is not None else math.nan,
        nn_mean=float(nn.mean()) if len(nn) else math.nan,
        nn_std=float(nn.std()) if len(nn) else math.nan,
        nn_p05=float(np.percentile(nn, 5)) if len(nn) else math.nan,
        nn_min=float(nn.min()) if len(nn) else math.nan,
        near_touching_fraction=float((nn < (1 + touch_gap) * df).mean()) if has else math.nan,
        overlapping_fraction=float((nn < df * (1 - 1e-9)).mean()) if has else math.nan,
    )


@dataclass(frozen=True, kw_only=True)
class Comparison:
    """Differences between patterns A and B (same mantle)."""

    count_a: int
    count_b: int
    density_ratio: float  #: density B / density A
    ks_nn: float  #: KS distance of the NN-distance distributions
    nn_mean_a: float  #: [m]
    nn_mean_b: float  #: [m]
    g_r: np.ndarray  #: radii [m] of the g(r) comparison (B,)
    g_a: np.ndarray
    g_b: np.ndarray
    g_rms_difference: float  #: RMS of g_b - g_a over g_r
    g_max_difference: float  #: max |g_b - g_a| over g_r

    def as_dict(self) -> dict:
        d = asdict(self)
        for k in ("g_r", "g_a", "g_b"):
            d.pop(k)
        return d


def compare(a: np.ndarray, b: np.ndarray, *, circumference: float, width: float,
            r_max: float | None = None, bins: int = 30) -> Comparison:
    """Compare two patterns on one mantle: KS distance of NN distances and g(r) difference.

    g(r) is evaluated on ``bins`` bins up to ``r_max`` [m] (default four times
    the larger mean NN distance, capped below the width).
    """
    nn_a = nn_distances(a, circumference=circumference)
    nn_b = nn_distances(b, circumference=circumference)
    nn_a, nn_b = nn_a[np.isfinite(nn_a)], nn_b[np.isfinite(nn_b)]
    mean_a = float(nn_a.mean()) if len(nn_a) else math.nan
    mean_b = float(nn_b.mean()) if len(nn_b) else math.nan
    if r_max is None:
        r_max = min(4.0 * np.nanmax([mean_a, mean_b]), 0.9 * width)
    r, ga = pair_correlation(a, circumference=circumference, width=width, r_max=r_max, bins=bins)
    _, gb = pair_correlation(b, circumference=circumference, width=width, r_max=r_max, bins=bins)
    diff = gb - ga
    return Comparison(
        count_a=len(a), count_b=len(b), density_ratio=len(b) / len(a) if len(a) else math.nan,
        ks_nn=ks_distance(nn_a, nn_b), nn_mean_a=mean_a, nn_mean_b=mean_b, g_r=r, g_a=ga, g_b=gb,
        g_rms_difference=float(np.sqrt(np.nanmean(diff ** 2))),
        g_max_difference=float(np.nanmax(np.abs(diff))),
    )


# ---------------------------------------------------------------------------------------------
# fitting a model to a (measured) pattern
@dataclass(frozen=True, kw_only=True)
class FitResult:
    """Best parameters of one model for a target pattern.

    ``params`` go straight into :func:`brush_sim.tool.patterns.generate` (with
    ``count`` = the target's count); ``objective`` is the Wasserstein-1
    distance of the NN-distance distributions over the target's mean NN
    distance; ``ks_nn`` the KS distance of the same distributions.
    """

    model: str
    params: dict
    count: int
    objective: float
    ks_nn: float
    evaluations: int


def _fit_space(model: str, count: int, area: float, width: float, rows0: int) -> tuple[str, float, float]:
    """(parameter name, lower, upper bound) searched for a model."""
    from brush_sim.tool.patterns import max_min_distance

    if model == "hexagonal":
        pitch = math.sqrt(area / count / (math.sqrt(3) / 2))
        return "noise", 0.0, 0.5 * pitch
    if model == "random":
        return "min_distance", 0.0, 0.97 * max_min_distance(count, area)
    if model == "poisson":
        from brush_sim.tool.patterns import _BRIDSON_DENSITY

        r_b = math.sqrt(_BRIDSON_DENSITY * area / count)
        return "min_distance", 0.5 * r_b, 1.07 * r_b
    return "rows", max(1, rows0 - 3), rows0 + 3


def fit(model: str, target: np.ndarray, *, circumference: float, width: float, seed: int = 0,
        grid: int = 9, refine: int = 2, max_points: int | None = 2000) -> FitResult:
    """Fit one model's free parameter so its NN-distance distribution matches ``target`` (N, 2) [m].

    The count is the target's. Free parameters: ``square`` rows; ``hexagonal``
    noise [m]; ``random`` and ``poisson`` min_distance [m]. The search is a
    grid of ``grid`` values over the parameter's range, refined ``refine``
    times around the best value (every candidate uses the same ``seed``, so
    the objective is a smooth function of the parameter, not of the noise).
    With more than ``max_points`` target points (not for ``square``), the
    candidates are generated on a periodic window ``u < circumference * f``
    holding about ``max_points`` of them (same density and width) and compared
    with the NN distances, taken in the whole target, of the target points in
    that window: the statistics are local, and a window is several times
    faster than the whole mantle.
    """
    from scipy.stats import wasserstein_distance

    from brush_sim.tool.patterns import MODELS, generate

    if model not in MODELS or model == "measured":
        raise UserError(f"fit: model {model!r} cannot be fitted; expected one of "
                        f"{', '.join(m for m in MODELS if m != 'measured')}")
    target = _check(target, circumference)
    count = len(target)
    if count < 2:
        raise UserError("fit: the target pattern needs at least 2 points")
    nn_t = nn_distances(target, circumference=circumference)
    scale = float(nn_t.mean())
    c_fit, n_fit = circumference, count
    if max_points is not None and count > max_points and model != "square":
        c_fit = circumference * max_points / count
        inside = target[:, 0] < c_fit
        nn_t, n_fit = nn_t[inside], int(inside.sum())
    area = c_fit * width
    rows0 = max(1, int(round(width / math.sqrt(area / n_fit))))
    name, lo, hi = _fit_space(model, n_fit, area, width, rows0)
    cache: dict[float, tuple[float, float]] = {}

    def objective(x: float) -> float:
        if x not in cache:
            value = int(round(x)) if name == "rows" else float(x)
            try:
                uv = generate(model, count=n_fit, circumference=c_fit, width=width, seed=seed,
                              **{name: value})
            except UserError:
                cache[x] = (math.inf, math.nan)
            else:
                nn = nn_distances(uv, circumference=c_fit)
                cache[x] = (wasserstein_distance(nn, nn_t) / scale, ks_distance(nn, nn_t))
        return cache[x][0]

    if name == "rows":
        xs = [float(r) for r in range(int(lo), int(hi) + 1)]
        best = min(xs, key=objective)
    else:
        xs = np.linspace(lo, hi, grid)
        best = min(xs, key=objective)
        step = (hi - lo) / (grid - 1)
        for _ in range(refine):
            xs = np.linspace(max(lo, best - step), min(hi, best + step), grid)
            best = min(list(xs) + [best], key=objective)
            step = (xs[-1] - xs[0]) / (grid - 1)
    value = int(round(best)) if name == "rows" else float(best)
    return FitResult(model=model, params={name: value}, count=count, objective=cache[best][0],
                     ks_nn=cache[best][1], evaluations=len(cache))
