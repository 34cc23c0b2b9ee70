"""Suppression of close detections and stitching of two half scans (docs/vision.md steps 7-8).

Coordinates (u, v) [m] in a scan's frame; u is periodic with the
circumference for full-revolution scans.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

from brush_sim.errors import UserError
from brush_sim.vision.io import Clamps

__all__ = ["suppress_close", "StitchResult", "find_offset", "stitch_halves"]


def _tree(uv: np.ndarray, circumference: float | None) -> cKDTree:
    if not circumference:
        return cKDTree(uv)
    p = uv.copy()
    p[:, 0] %= circumference
    p[:, 1] -= p[:, 1].min()
    return cKDTree(p, boxsize=[circumference, 4 * (p[:, 1].max() + 1.0)])


def suppress_close(clamps: Clamps, distance: float, *, circumference: float | None = None) -> Clamps:
    """Of centers closer than ``distance`` [m] keep the higher metric (greedy, best first)."""
    n = len(clamps)
    if n < 2:
        return clamps
    pairs = _tree(clamps.uv, circumference).query_pairs(distance, output_type="ndarray")
    if len(pairs) == 0:
        return clamps
    nbrs: list[list[int]] = [[] for _ in range(n)]
    for a, b in pairs.tolist():
        nbrs[a].append(b)
        nbrs[b].append(a)
    order = np.lexsort((np.arange(n), -clamps.metric))
    alive = np.ones(n, bool)
    keep = []
    for i in order.tolist():
        if alive[i]:
            keep.append(i)
            for j in nbrs[i]:
                alive[j] = False
    return clamps.take(np.sort(np.array(keep, dtype=np.int64)))


@dataclass(frozen=True, kw_only=True)
class StitchResult:
    """Merged clamps in the left half's frame, and the found offset of the right frame [m]."""

    clamps: Clamps
    offset_u: float
    offset_v: float
    overlap_matches: int
    overlap_fraction: float


def _density(uv: np.ndarray, bins_u: int, bins_v: int, u0: float, v0: float, q: float,
             sigma: float) -> np.ndarray:
    iu = np.floor((uv[:, 0] - u0) / q).astype(np.int64) % bins_u
    iv = np.floor((uv[:, 1] - v0) / q).astype(np.int64)
    ok = (iv >= 0) & (iv < bins_v)
    img = np.zeros((bins_u, bins_v))
    np.add.at(img, (iu[ok], iv[ok]), 1.0)
    return ndimage.gaussian_filter(img, sigma, mode=("wrap", "constant"))


def _correlation_peaks(left: Clamps, right: Clamps, *, q: float, d_f: float,
                       circumference: float | None, min_ov: float, window: tuple[float, float] | None,
                       count: int) -> list[tuple[float, float]]:
    """The ``count`` highest peaks (du, dv) [m] of the cross-correlation of the halves'
    blurred point densities at bin ``q`` [m] (zero-mean inside each footprint; periodic in u
    for full revolutions), over the axial shifts that leave ``min_ov`` of overlap (and lie
    in ``window`` = (low, high) [m] if given)."""
    lv, rv = left.v, right.v
    width_l, width_r = float(lv.max() - lv.min()), float(rv.max() - rv.min())
    v0l, v0r = float(lv.min()), float(rv.min())
    bins_v = int(math.ceil((width_l + width_r) / q)) + 8
    if circumference:
        period = circumference
    else:
        period = 2 * float(max(np.ptp(left.u), np.ptp(right.u))) + 4 * d_f
    bins_u = int(math.ceil(period / q))
    q_u = period / bins_u
    u0 = 0.0 if circumference else float(min(left.u.min(), right.u.min()))
    a = _density(left.uv, bins_u, bins_v, u0, v0l, q, 1.0)
    b = _density(right.uv, bins_u, bins_v, u0, v0r, q, 1.0)
    # zero-mean inside each scan's footprint: a random shift then scores ~0 whatever its overlap
    for img, uv, v0 in ((a, left.uv, v0l), (b, right.uv, v0r)):
        foot = _density(uv, bins_u, bins_v, u0, v0, q, 0.0) > 0
        close = max(3, int(round(2.5 * d_f / q)))
        foot = ndimage.binary_closing(foot, np.ones((close, close)), border_value=0) | foot
        foot = ndimage.binary_fill_holes(foot) if not circumference else foot
        img -= foot * (img.sum() / max(foot.sum(), 1))
    corr = np.fft.irfft2(np.fft.rfft2(a) * np.conj(np.fft.rfft2(b)), s=a.shape)
    # corr[k, m] pairs left bin (i + k, j + m) with right bin (i, j)
    m_idx = np.arange(bins_v)
    shift_v = np.where(m_idx < bins_v // 2, m_idx, m_idx - bins_v) * q + (v0l - v0r)
    overlap = (np.minimum(v0l + width_l, v0r + shift_v + width_r) - np.maximum(v0l, v0r + shift_v))
    ok_v = overlap >= min_ov
    if window is not None:
        ok_v &= (shift_v >= window[0]) & (shift_v <= window[1])
    if not ok_v.any():
        return []
    masked = np.where(ok_v[None, :], corr, -np.inf)
    peaks = (masked == ndimage.maximum_filter(masked, size=3, mode="wrap")) & np.isfinite(masked)
    cand = np.flatnonzero(peaks.ravel())
    cand = cand[np.argsort(masked.ravel()[cand])[::-1][:count]]
    out = []
    for flat in cand:
        k, m = np.unravel_index(int(flat), corr.shape)
        k_s = k if k < bins_u // 2 else k - bins_u
        out.append((k_s * q_u, float(shift_v[m])))
    return out


def _pair_votes(left: Clamps, right: Clamps, *, d_f: float, circumference: float | None,
                min_ov: float, window: tuple[float, float] | None, count: int,
                max_points: int = 700) -> list[tuple[float, float]]:
    """The ``count`` most voted offsets (du, dv) [m]: every (left, right) pair proposes the
    offset that would make it one clamp, in bins of 0.15 d_f (votes summed over 2 x 2 bins).
    The true offset collects one vote per clamp of the overlap, a wrong one the chance
    coincidences of all pairs - so a small overlap still stands out, where the correlation
    of blurred densities spreads every pair over many bins."""
    rng = np.random.default_rng(1)
    lp, rp = left.uv, right.uv
    if len(lp) > max_points:
        lp = lp[rng.choice(len(lp), max_points, replace=False)]
    if len(rp) > max_points:
        rp = rp[rng.choice(len(rp), max_points, replace=False)]
    du = (lp[:, None, 0] - rp[None, :, 0]).ravel()
    dv = (lp[:, None, 1] - rp[None, :, 1]).ravel()
    lv0, lv1 = float(left.v.min()), float(left.v.max())
    rv0, rv1 = float(right.v.min()), float(right.v.max())
    overlap = np.minimum(lv1, rv1 + dv) - np.maximum(lv0, rv0 + dv)
    ok = overlap >= min_ov
    if window is not None:
        ok &= (dv >= window[0]) & (dv <= window[1])
    du, dv = du[ok], dv[ok]
    if du.size == 0:
        return []
    b = 0.15 * d_f
    if circumference:
        du = np.mod(du, circumference)
        nu = max(int(math.ceil(circumference / b)), 1)
        iu = np.minimum((du / circumference * nu).astype(np.int64), nu - 1)
        bu, u_lo = circumference / nu, 0.0
    else:
        u_lo = float(du.min())
        nu = int((du.max() - u_lo) / b) + 2
        iu = ((du - u_lo) / b).astype(np.int64)
        bu = b
    v_lo = float(dv.min())
    nv = int((dv.max() - v_lo) / b) + 2
    iv = ((dv - v_lo) / b).astype(np.int64)
    hist = np.bincount(iu * nv + iv, minlength=nu * nv).reshape(nu, nv).astype(np.float64)
    mode = ("wrap", "constant") if circumference else "constant"
    votes = ndimage.uniform_filter(hist, size=2, mode=mode) * 4  # 2 x 2 sums: a pair on a bin edge
    peaks = (votes == ndimage.maximum_filter(votes, size=3, mode=mode)) & (votes >= 2)
    flat = np.flatnonzero(peaks.ravel())
    flat = flat[np.argsort(votes.ravel()[flat])[::-1][:count]]
    k, m = np.unravel_index(flat, votes.shape)
    # the 2 x 2 sum at (k, m) covers bins k-1..k and m-1..m (uniform_filter's origin): its center
    return [(u_lo + (kk) * bu, v_lo + (mm) * b) for kk, mm in zip(k.tolist(), m.tolist())]


def find_offset(left: Clamps, right: Clamps, *, filament_diameter: float,
                circumference: float | None = None,
                expected_v: float | None = None, search_v: float | None = None,
                min_overlap: float | None = None, candidates: int = 40) -> tuple[float, float, int]:
    """Translation (du, dv) [m] mapping the right frame onto the left: left ~ right + (du, dv).

    Coarse to fine: the cross-correlations of blurred point densities (FFT; periodic in u
    for full revolutions) at two bin sizes, d_f / 2 (tolerant of the halves' own
    distortion, e.g. speed wobble) and d_f / 6, each propose their ``candidates`` best
    peaks over every axial shift that leaves ``min_overlap`` (default 0.8 d_f) between the
    bands of clamp centers (2 d_f of scan overlap, less the clamps a line's end cuts);
    each proposal is refined by the median offset of nearest-neighbour pairs and scored by
    the pairs that then agree within 0.15 d_f beyond those expected by chance for its
    overlap, in their sigmas (a large wrong overlap collects chance pairs). The best score
    wins; a prior on dv (``expected_v``, e.g. from the files' axial offsets) only decides
    between proposals within 10 % of the best score, and ``search_v`` (None: no window)
    restricts dv to +- that much around it.
    Returns (du, dv, number of pairs in the overlap agreeing within 0.15 d_f).
    """
    if len(left) < 3 or len(right) < 3:
        raise UserError(f"stitching needs clamps in both halves (left {len(left)}, right {len(right)})")
    d_f = filament_diameter
    # the overlap of the clamp centers' bands: 2 d_f of scan overlap less the clamps a line's
    # end cuts (no disc on data there) on both sides
    min_ov = 0.8 * d_f if min_overlap is None else min_overlap
    window = None
    if expected_v is not None and search_v is not None:
        window = (expected_v - search_v, expected_v + search_v)
    proposals: list[tuple[float, float]] = []
    for q in (d_f / 2, d_f / 6):
        proposals += _correlation_peaks(left, right, q=q, d_f=d_f, circumference=circumference,
                                        min_ov=min_ov, window=window, count=candidates)
    proposals += _pair_votes(left, right, d_f=d_f, circumference=circumference, min_ov=min_ov,
                             window=window, count=candidates)
    if not proposals:
        lv, rv = left.v, right.v
        raise UserError("stitching: no axial offset leaves enough overlap between the halves "
                        f"(widths {np.ptp(lv)*1e3:.1f} / {np.ptp(rv)*1e3:.1f} mm)")
    tree = _tree(left.uv, circumference)

    # chance pairs: a right clamp in the overlap has a left one within 0.15 d_f with the
    # probability of the left density over that disc (x 3: the refinement seeks them)
    lu0, lu1 = float(left.u.min()), float(left.u.max())
    lv0, lv1 = float(left.v.min()), float(left.v.max())
    area = (circumference or max(lu1 - lu0, d_f)) * max(lv1 - lv0, d_f)
    p_chance = min(3 * len(left) / area * math.pi * (0.15 * d_f) ** 2, 0.5)

    def score(sub: Clamps, du0: float, dv0: float) -> tuple[float, int, float, float]:
        # a coarse proposal is off by up to a quarter d_f: a wide first step, then 0.3 d_f
        du, dv, _ = _refine_offset(left, sub, du0, dv0, 0.45 * d_f, circumference, iterations=1,
                                   tree=tree)
        du, dv, _ = _refine_offset(left, sub, du, dv, 0.3 * d_f, circumference, tree=tree)
        # count with a tight tolerance: true pairs agree to a few 10 um, chance pairs rarely do
        n = _refine_offset(left, sub, du, dv, 0.15 * d_f, circumference, iterations=0, tree=tree)[2]
        mv, mu = sub.v + dv, sub.u + du
        inside = (mv >= lv0) & (mv <= lv1)
        if not circumference:
            inside &= (mu >= lu0) & (mu <= lu1)
        mean = p_chance * int(inside.sum())
        # pairs beyond chance, in its sigmas: a large overlap does not win by chance pairs
        return (n - mean) / math.sqrt(mean + 1.0), n, du, dv

    # the correlation proposes, counting matched pairs decides: on a random share of a
    # large half first (a full mantle has thousands of clamps), then all of it for the best
    sub = right
    if len(right) > 600:
        sub = right.take(np.sort(np.random.default_rng(0).choice(len(right), 600, replace=False)))
    first = sorted((score(sub, du0, dv0) + (du0, dv0) for du0, dv0 in proposals), reverse=True)
    if sub is not right:
        top = first[0][0]
        first = sorted((score(right, du0, dv0) + (du0, dv0) for z, _, _, _, du0, dv0 in first
                        if z >= 0.5 * top), reverse=True)[:5]
    best = first[0][0]
    close = [t for t in first if t[0] >= 0.9 * best]
    if expected_v is not None:
        _, n, du, dv = min(close, key=lambda t: (abs(t[3] - expected_v), -t[0]))[:4]
    else:
        _, n, du, dv = close[0][:4]
    if circumference:
        du %= circumference
    return du, dv, n


def _refine_offset(left: Clamps, right: Clamps, du: float, dv: float, tol: float,
                   circumference: float | None, iterations: int = 3,
                   tree: cKDTree | None = None) -> tuple[float, float, int]:
    """Median offset of nearest-neighbour pairs within ``tol``, iterated; returns (du, dv, pairs)."""
    tree = tree if tree is not None else _tree(left.uv, circumference)
    v_shift = left.v.min() if circumference else 0.0
    matched = 0
    for it in range(iterations + 1):
        moved = right.uv + [du, dv]
        if circumference:
            moved[:, 0] %= circumference
        d, j = tree.query(np.column_stack([moved[:, 0], moved[:, 1] - v_shift]), distance_upper_bound=tol)
        hit = np.isfinite(d)
        matched = int(hit.sum())
        if matched < 3 or it == iterations:
            break
        delta = left.uv[j[hit]] - moved[hit]
        if circumference:
            delta[:, 0] -= circumference * np.round(delta[:, 0] / circumference)
        du += float(np.median(delta[:, 0]))
        dv += float(np.median(delta[:, 1]))
    return du, dv, matched


def stitch_halves(left: Clamps, right: Clamps, *, filament_diameter: float,
                  left_width: float, circumference: float | None = None,
                  expected_v: float | None = None, suppression_rel: float = 0.8) -> StitchResult:
    """Merge two halves into the left frame; each half supplies its side of the overlap's middle.

    left_width: axial extent of the left scan [m] (its line length). Duplicates
    near the seam are removed by :func:`suppress_close`.
    """
    du, dv, matched = find_offset(left, right, filament_diameter=filament_diameter,
                                  circumference=circumference, expected_v=expected_v)
    ov_lo, ov_hi = dv, left_width
    in_overlap = int(((right.v + dv >= ov_lo) & (right.v + dv <= ov_hi)).sum())
    frac = matched / in_overlap if in_overlap else 0.0
    if frac < 0.25:
        raise UserError(f"stitching failed: only {matched} of {in_overlap} clamps in the overlap match "
                        f"(best offset du {du*1e3:.3f} mm, dv {dv*1e3:.3f} mm); do the two halves "
                        "cover a common arc and axial band?")
    if frac < 0.5:
        warnings.warn(f"stitching matched only {matched} of {in_overlap} clamps in the overlap "
                      f"(offset du {du*1e3:.3f} mm, dv {dv*1e3:.3f} mm): the halves may not overlap",
                      stacklevel=2)
    seam = 0.5 * (ov_lo + ov_hi)
    ru = right.u + du
    if circumference:
        ru %= circumference
    moved = Clamps(u=ru, v=right.v + dv, radius=right.radius, metric=right.metric)
    merged = Clamps.concat([left.take(left.v < seam), moved.take(moved.v >= seam)])
    merged = suppress_close(merged, suppression_rel * filament_diameter, circumference=circumference)
    return StitchResult(clamps=merged, offset_u=du, offset_v=dv, overlap_matches=matched,
                        overlap_fraction=frac)
