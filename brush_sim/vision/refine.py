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

import math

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


def _fit(x: np.ndarray, y: np.ndarray) -> tuple[float, float, float]:
    a = np.column_stack([2 * x, 2 * y, np.ones_like(x)])
    sol, *_ = np.linalg.lstsq(a, x * x + y * y, rcond=None)
    cx, cy, c = sol
    return float(cx), float(cy), float(math.sqrt(max(c + cx * cx + cy * cy, 0.0)))


def refine_centers(binary: np.ndarray, circles: np.ndarray, *, min_points: int = 12) -> np.ndarray:
    """Refined copy of ``circles`` (N, >=3) (x, y, r, ...) [px]; unrefinable rows are kept as they are."""
    out = np.array(circles, dtype=np.float64, copy=True)
    if len(out) == 0:
        return out
    mask, ex, ey, gx, gy = edge_points(binary)
    rows, cols = mask.shape
    # edge points are in row-major order: the window of rows [lo, hi) is one slice
    starts = np.searchsorted(np.nonzero(mask)[0], np.arange(rows + 1))
    for n in range(len(out)):
        x0, y0, r0 = out[n, 0], out[n, 1], out[n, 2]
        lo = max(int(y0 - 1.4 * r0), 0)
        hi = min(int(y0 + 1.4 * r0) + 1, rows)
        sl = slice(starts[lo], starts[hi])
        px, py, qx, qy = ex[sl], ey[sl], gx[sl], gy[sl]
        cx, cy, rr = x0, y0, r0
        ok = False
        for _ in range(2):
            dxv, dyv = px - cx, py - cy
            d = np.hypot(dxv, dyv)
            g = np.maximum(np.hypot(qx, qy), 1e-12)
            inward = -(qx * dxv + qy * dyv) / (g * np.maximum(d, 1e-6))
            sel = (np.abs(d - rr) < (0.35 * r0 if not ok else 1.5)) & (inward > 0.8)
            if sel.sum() < min_points:
                break
            theta = np.arctan2(dyv[sel], dxv[sel])
            spread = np.hypot(np.cos(theta).mean(), np.sin(theta).mean())
            if spread > 0.6:  # points bunched on one side: a fit would be unreliable
                break
            cx, cy, rr = _fit(px[sel], py[sel])
            ok = True
        if ok and math.hypot(cx - x0, cy - y0) < r0 / 3 and 0.5 * r0 < rr < 1.5 * r0:
            out[n, 0], out[n, 1], out[n, 2] = cx, cy, rr
    return out
