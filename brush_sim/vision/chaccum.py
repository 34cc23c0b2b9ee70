"""Phase-coded circular Hough accumulator, written from imfindcircles' documented behaviour.

Pixel units throughout; images are (rows, cols) = (y, x). Steps (docs/vision.md):
Sobel gradients; edge pixels above an Otsu threshold of the gradient
magnitude; each edge pixel votes along its gradient at radii every 0.5 px,
weight ``1/(2 pi r)`` with a phase that codes ``log r`` over ``[-pi, pi]``; the
accumulator magnitude is median filtered (5 x 5); centers are regional maxima
above ``1 - sensitivity``; the metric is the filtered magnitude at the
center and the radius is decoded from the phase.

Differences from MATLAB, on purpose: the binary input is blurred with a 7 x 7
kernel (an even 6 x 6 kernel shifts the image by half a pixel); the
h-maxima transform is replaced by plain regional maxima above ``1 -
sensitivity`` (with the seed's 0.995 the h-maxima step only merges maxima
closer than a few pixels, which the 0.8 d_f suppression removes anyway); and
centers are refined to sub-pixel by a parabola through the smoothed
magnitude, because the working pixel (d_f/20) is larger than the 20 um center
error the project asks for.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from scipy import ndimage

__all__ = ["otsu_threshold", "phase_coded_accumulator", "find_circles_phase"]


def otsu_threshold(values: np.ndarray, bins: int = 256) -> float:
    """Otsu's threshold of a 1-D sample (between-class variance maximum)."""
    values = values[np.isfinite(values)]
    if values.size == 0 or values.max() <= values.min():
        return float(values.max()) if values.size else 0.0
    hist, edges = np.histogram(values, bins=bins)
    p = hist.astype(np.float64) / hist.sum()
    centers = 0.5 * (edges[:-1] + edges[1:])
    w0 = np.cumsum(p)
    m0 = np.cumsum(p * centers)
    mt = m0[-1]
    with np.errstate(invalid="ignore", divide="ignore"):
        between = (mt * w0 - m0) ** 2 / (w0 * (1 - w0))
    between[~np.isfinite(between)] = -1
    return float(edges[int(np.argmax(between)) + 1])


def _thin(mag: np.ndarray, gx: np.ndarray, gy: np.ndarray) -> np.ndarray:
    """True where the gradient magnitude is a maximum along the gradient direction (Canny NMS)."""
    ang = np.rint(np.arctan2(gy, gx) / (np.pi / 4)).astype(np.int64) % 4
    pad = np.pad(mag, 1, mode="edge")
    r, c = mag.shape
    keep = np.zeros(mag.shape, dtype=bool)
    for k, (dy, dx) in enumerate(((0, 1), (1, 1), (1, 0), (1, -1))):
        fwd = pad[1 + dy:1 + dy + r, 1 + dx:1 + dx + c]
        bwd = pad[1 - dy:1 - dy + r, 1 - dx:1 - dx + c]
        sel = ang == k
        keep |= sel & (mag >= fwd) & (mag > bwd)
    return keep


def phase_coded_accumulator(image: np.ndarray, r_min: float, r_max: float, *,
                            edge_threshold: float | None = None,
                            thin_edges: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Complex accumulator (rows, cols) and the radii [px] that voted.

    image: float32 (rows, cols), bright circles on dark. edge_threshold: on the
    gradient magnitude normalized to [0, 1]; None = Otsu. thin_edges: only
    pixels on the crest of the gradient vote (one pixel per edge, so every vote
    at the true center carries the same radius phase; with the whole edge band
    voting the phases of a 3-4 px wide band cancel at d_f/20 resolution).
    """
    img = image.astype(np.float32, copy=False)
    gx = cv2.Sobel(img, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(img, cv2.CV_32F, 0, 1, ksize=3)
    mag = np.hypot(gx, gy)
    top = float(mag.max())
    acc = np.zeros(img.shape, dtype=np.complex128)
    radii = np.arange(r_min, r_max + 0.25, 0.5)
    if top <= 0:
        return acc, radii
    norm = mag / top
    thr = otsu_threshold(norm.ravel()) if edge_threshold is None else edge_threshold
    edge = norm > thr
    if thin_edges:
        edge &= _thin(mag, gx, gy)
    ys, xs = np.nonzero(edge)
    g = mag[ys, xs]
    ux, uy = gx[ys, xs] / g, gy[ys, xs] / g
    rows, cols = img.shape
    lo, hi = math.log(radii[0]), math.log(radii[-1])
    span = hi - lo if hi > lo else 1.0
    re = np.zeros(rows * cols)
    im = np.zeros(rows * cols)
    for r in radii:
        cx = np.rint(xs + r * ux).astype(np.int64)
        cy = np.rint(ys + r * uy).astype(np.int64)
        ok = (cx >= 0) & (cx < cols) & (cy >= 0) & (cy < rows)
        idx = cy[ok] * cols + cx[ok]
        phase = (math.log(r) - lo) / span * 2 * math.pi - math.pi
        w = 1.0 / (2 * math.pi * r)
        counts = np.bincount(idx, minlength=rows * cols)
        re += counts * (w * math.cos(phase))
        im += counts * (w * math.sin(phase))
    acc.real = re.reshape(rows, cols)
    acc.imag = im.reshape(rows, cols)
    return acc, radii


def _decode_radius(z: np.ndarray, radii: np.ndarray) -> np.ndarray:
    lo, hi = math.log(radii[0]), math.log(radii[-1])
    return np.exp((np.angle(z) + math.pi) / (2 * math.pi) * (hi - lo) + lo)


def _parabola(f_m: np.ndarray, f_0: np.ndarray, f_p: np.ndarray) -> np.ndarray:
    den = f_m - 2 * f_0 + f_p
    with np.errstate(invalid="ignore", divide="ignore"):
        off = np.where(den < 0, 0.5 * (f_m - f_p) / den, 0.0)
    return np.clip(off, -0.5, 0.5)


def find_circles_phase(binary: np.ndarray, r_min: float, r_max: float, *,
                       sensitivity: float = 0.995, edge_threshold: float | None = None,
                       thin_edges: bool = True) -> np.ndarray:
    """Candidate circles in a binary (0/255) or gray image -> (N, 4) float64 (x, y, r, metric) [px].

    Every pixel of a flat-topped accumulator maximum is returned: apply a
    distance suppression (keep the higher metric) to get one circle per clamp.
    """
    img = binary.astype(np.float32)
    if img.max() > 1.5:
        img /= 255.0
    img = cv2.GaussianBlur(img, (7, 7), 1.5)
    acc, radii = phase_coded_accumulator(img, r_min, r_max, edge_threshold=edge_threshold,
                                         thin_edges=thin_edges)
    mag = np.abs(acc).astype(np.float32)
    filt = cv2.medianBlur(mag, 5)
    peak = (filt == ndimage.maximum_filter(filt, size=3)) & (filt > 1.0 - sensitivity)
    # every pixel of a flat-topped maximum is kept; the caller's distance suppression
    # leaves one per clamp, and the parabola below finds the sub-pixel summit
    cy, cx = np.nonzero(peak)
    if cy.size == 0:
        return np.zeros((0, 4))
    iy = np.clip(cy, 1, mag.shape[0] - 2)
    ix = np.clip(cx, 1, mag.shape[1] - 2)
    smooth = cv2.GaussianBlur(mag, (5, 5), 1.0)
    sx = _parabola(smooth[iy, ix - 1], smooth[iy, ix], smooth[iy, ix + 1])
    sy = _parabola(smooth[iy - 1, ix], smooth[iy, ix], smooth[iy + 1, ix])
    acc_s = cv2.GaussianBlur(acc.real.astype(np.float32), (5, 5), 1.0) \
        + 1j * cv2.GaussianBlur(acc.imag.astype(np.float32), (5, 5), 1.0)
    r = _decode_radius(acc_s[iy, ix], radii)
    return np.column_stack([ix + sx, iy + sy, r, filt[iy, ix]])
