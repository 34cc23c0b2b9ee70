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


def find_offset(left: Clamps, right: Clamps, *, filament_diameter: float,
                circumference: float | None = None,
                expected_v: float | None = None, search_v: float | None = None,
                min_overlap: float | None = None) -> tuple[float, float, int]:
    """Translation (du, dv) [m] mapping the right frame onto the left: left ~ right + (du, dv).

    Cross-correlates blurred point densities (FFT; periodic in u for full
    revolutions), then refines with the mean offset of nearest-neighbour pairs.
    expected_v / search_v: prior on dv (e.g. from the files' axial offsets) and
    the half-width of the window searched around it; None searches all dv that
    leave at least ``min_overlap`` (default 2 d_f) of overlap.
    Returns (du, dv, number of pairs in the overlap agreeing within 0.15 d_f).
    """
    if len(left) < 3 or len(right) < 3:
        raise UserError(f"stitching needs clamps in both halves (left {len(left)}, right {len(right)})")
    d_f = filament_diameter
    q = d_f / 6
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
        foot = ndimage.binary_closing(foot, np.ones((15, 15)), border_value=0) | foot
        foot = ndimage.binary_fill_holes(foot) if not circumference else foot
        img -= foot * (img.sum() / max(foot.sum(), 1))
    corr = np.fft.irfft2(np.fft.rfft2(a) * np.conj(np.fft.rfft2(b)), s=a.shape)
    # corr[k, m] pairs left bin (i + k, j + m) with right bin (i, j)
    m_idx = np.arange(bins_v)
    shift_v = np.where(m_idx < bins_v // 2, m_idx, m_idx - bins_v) * q + (v0l - v0r)
    min_ov = 2 * d_f if min_overlap is None else min_overlap
    overlap = (np.minimum(v0l + width_l, v0r + shift_v + width_r) - np.maximum(v0l, v0r + shift_v))
    ok_v = overlap >= min_ov
    if expected_v is not None:
        ok_v &= np.abs(shift_v - expected_v) <= (search_v if search_v is not None else 2e-3)
    if not ok_v.any():
        raise UserError("stitching: no axial offset leaves enough overlap between the halves "
                        f"(widths {width_l*1e3:.1f} / {width_r*1e3:.1f} mm)")
    masked = np.where(ok_v[None, :], corr, -np.inf)
    peaks = (masked == ndimage.maximum_filter(masked, size=5, mode="wrap")) & np.isfinite(masked)
    cand = np.flatnonzero(peaks.ravel())
    cand = cand[np.argsort(masked.ravel()[cand])[::-1][:8]]
    best = None
    for flat in cand:  # the correlation proposes, counting matched pairs decides
        k, m = np.unravel_index(int(flat), corr.shape)
        k_s = k if k < bins_u // 2 else k - bins_u
        trial = _refine_offset(left, right, k_s * q_u, float(shift_v[m]), 0.3 * d_f, circumference)
        if best is None or trial[2] > best[2]:
            best = trial
    du, dv, _ = best
    # count with a tight tolerance: true pairs agree to a few 10 um, chance pairs rarely do
    matched = _refine_offset(left, right, du, dv, 0.15 * d_f, circumference, iterations=0)[2]
    if circumference:
        du %= circumference
    return du, dv, matched


def _refine_offset(left: Clamps, right: Clamps, du: float, dv: float, tol: float,
                   circumference: float | None, iterations: int = 3) -> tuple[float, float, int]:
    """Median offset of nearest-neighbour pairs within ``tol``, iterated; returns (du, dv, pairs)."""
    tree = _tree(left.uv, circumference)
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
