"""Sub-pixel refinement of detected circle centers by fitting the clamp's own edge.

Pixel units; images (rows, cols) = (y, x). For each detection the crest
pixels of the blurred binary's gradient (moved to sub-pixel along the
gradient by a parabola) that lie on an annulus around it and whose gradient
points at its center are fitted with a least-squares circle (Kasa), twice,
dropping points off the first fit. Neighbouring clamps that touch contribute
edge points whose gradients point at *their* centers, so the direction test
drops them. A fit is only accepted if it has enough points spread around
the circle and moves the center by less than a third of the radius.
"""

from __future__ import annotations


import cv2
import numpy as np

from brush_sim.vision.chaccum import otsu_threshold

__all__ = ["edge_points", "refine_centers"]


def edge_points(binary: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Sub-pixel edge crest points of a blurred binary image.

    Returns (mask (rows, cols) bool, x, y, gx, gy) with x, y float sub-pixel
    positions of the masked pixels (row-major order) and their gradient.
    """
    img = binary.astype(np.float32)
    if img.max() > 1.5:
        img /= 255.0
    img = cv2.GaussianBlur(img, (7, 7), 1.5)
    gx = cv2.Sobel(img, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(img, cv2.CV_32F, 0, 1, ksize=3)
    mag = np.hypot(gx, gy)
    top = max(float(mag.max()), 1e-12)
    strong = mag > otsu_threshold((mag / top).ravel()) * top
    ang = np.rint(np.arctan2(gy, gx) / (np.pi / 4)).astype(np.int64) % 4
    pad = np.pad(mag, 1, mode="edge")
    r, c = mag.shape
    mask = np.zeros(mag.shape, bool)
    off = np.zeros(mag.shape, np.float32)
    steps = ((0, 1), (1, 1), (1, 0), (1, -1))
    for k, (dy, dx) in enumerate(steps):
        fwd = pad[1 + dy:1 + dy + r, 1 + dx:1 + dx + c]
        bwd = pad[1 - dy:1 - dy + r, 1 - dx:1 - dx + c]
        sel = strong & (ang == k) & (mag >= fwd) & (mag > bwd)
        den = bwd - 2 * mag + fwd
        with np.errstate(invalid="ignore", divide="ignore"):
            o = np.where(den < 0, 0.5 * (bwd - fwd) / den, 0.0)
        off = np.where(sel, np.clip(o, -0.5, 0.5), off)
        mask |= sel
    ys, xs = np.nonzero(mask)
    # the parabola offset is along the quantized direction (dy, dx) of that pixel
    k = ang[ys, xs]
    sx = np.array([s[1] for s in steps], np.float32)[k]
    sy = np.array([s[0] for s in steps], np.float32)[k]
    o = off[ys, xs]
    return mask, xs + o * sx, ys + o * sy, gx[ys, xs], gy[ys, xs]


def _kasa(idx: np.ndarray, x: np.ndarray, y: np.ndarray, n_circles: int):
    """Kasa circle fit per group (idx = circle of each point), vectorized with bincount.

    Returns (cx, cy, r, count) arrays of length n_circles (NaN where < 3 points).
    """
    cnt = np.bincount(idx, minlength=n_circles).astype(np.float64)
    with np.errstate(invalid="ignore", divide="ignore"):
        xm = np.bincount(idx, x, n_circles) / cnt
        ym = np.bincount(idx, y, n_circles) / cnt
        u, v = x - xm[idx], y - ym[idx]
        uu, vv, q = u * u, v * v, u * u + v * v
        suu = np.bincount(idx, uu, n_circles)
        svv = np.bincount(idx, vv, n_circles)
        suv = np.bincount(idx, u * v, n_circles)
        bu = 0.5 * np.bincount(idx, q * u, n_circles)
        bv = 0.5 * np.bincount(idx, q * v, n_circles)
        det = suu * svv - suv * suv
        uc = (bu * svv - bv * suv) / det
        vc = (bv * suu - bu * suv) / det
        r = np.sqrt(uc * uc + vc * vc + (suu + svv) / cnt)
    bad = (cnt < 3) | ~(det > 1e-9)
    cx, cy = xm + uc, ym + vc
    cx[bad] = cy[bad] = r[bad] = np.nan
    return cx, cy, r, cnt


def refine_centers(binary: np.ndarray, circles: np.ndarray, *, min_points: int = 12) -> np.ndarray:
    """Refined copy of ``circles`` (N, >=3) (x, y, r, ...) [px]; unrefinable rows are kept as they are."""
    from scipy.spatial import cKDTree

    out = np.array(circles, dtype=np.float64, copy=True)
    n = len(out)
    if n == 0:
        return out
    _, ex, ey, gx, gy = edge_points(binary)
    if ex.size == 0:
        return out
    x0, y0, r0 = out[:, 0].copy(), out[:, 1].copy(), out[:, 2].copy()
    near = cKDTree(np.column_stack([x0, y0])).sparse_distance_matrix(
        cKDTree(np.column_stack([ex, ey])), 1.4 * float(r0.max()), output_type="coo_matrix")
    ci, pj = near.row, near.col
    keep = near.data < 1.4 * r0[ci]
    ci, pj = ci[keep], pj[keep]
    px, py = ex[pj].astype(np.float64), ey[pj].astype(np.float64)
    g = np.maximum(np.hypot(gx[pj], gy[pj]), 1e-12)
    qx, qy = gx[pj] / g, gy[pj] / g
    cx, cy, rr = x0.copy(), y0.copy(), r0.copy()
    ok = np.zeros(n, bool)
    for it in range(2):
        dxv, dyv = px - cx[ci], py - cy[ci]
        d = np.maximum(np.hypot(dxv, dyv), 1e-6)
        inward = -(qx * dxv + qy * dyv) / d
        band = 0.35 * r0[ci] if it == 0 else 1.5
        sel = (np.abs(d - rr[ci]) < band) & (inward > 0.8)
        i_s = ci[sel]
        cnt = np.bincount(i_s, minlength=n)
        # points bunched on one side of the circle give an unreliable fit
        spread = np.hypot(np.bincount(i_s, dxv[sel] / d[sel], n),
                          np.bincount(i_s, dyv[sel] / d[sel], n)) / np.maximum(cnt, 1)
        fx, fy, fr, _ = _kasa(i_s, px[sel], py[sel], n)
        good = (cnt >= min_points) & (spread <= 0.6) & np.isfinite(fx)
        if it == 1:
            good &= ok
        cx = np.where(good, fx, cx)
        cy = np.where(good, fy, cy)
        rr = np.where(good, fr, rr)
        ok = good
    accept = ok & (np.hypot(cx - x0, cy - y0) < r0 / 3) & (rr > 0.5 * r0) & (rr < 1.5 * r0)
    out[accept, 0], out[accept, 1], out[accept, 2] = cx[accept], cy[accept], rr[accept]
    return out
