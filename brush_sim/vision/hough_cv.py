"""OpenCV circle Hough transform wrapped like :func:`brush_sim.vision.chaccum.find_circles_phase`.

``cv2.HoughCircles`` returns no score, so the metric here is the edge support:
the fraction of 48 points on the found circle where the gradient of the
blurred image is strong (above Otsu) and points to the center within 45 deg.
Sensitivity ``s`` maps to HOUGH_GRADIENT_ALT's perfectness ``param2 = 1 - s``
and to HOUGH_GRADIENT's vote threshold ``(1 - s) * 2 pi r_min``.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from brush_sim.vision.chaccum import otsu_threshold

__all__ = ["find_circles_opencv", "edge_support"]


def edge_support(image: np.ndarray, circles: np.ndarray, samples: int = 48) -> np.ndarray:
    """Fraction of circle points with a strong, inward gradient. circles: (N, >=3) (x, y, r) [px]."""
    if len(circles) == 0:
        return np.zeros(0)
    img = image.astype(np.float32)
    gx = cv2.Sobel(img, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(img, cv2.CV_32F, 0, 1, ksize=3)
    mag = np.hypot(gx, gy)
    thr = otsu_threshold((mag / max(float(mag.max()), 1e-12)).ravel()) * float(mag.max())
    t = np.linspace(0, 2 * math.pi, samples, endpoint=False)
    ct, st = np.cos(t), np.sin(t)
    x = circles[:, 0:1] + circles[:, 2:3] * ct[None, :]
    y = circles[:, 1:2] + circles[:, 2:3] * st[None, :]
    ix = np.clip(np.rint(x).astype(np.int64), 0, img.shape[1] - 1)
    iy = np.clip(np.rint(y).astype(np.int64), 0, img.shape[0] - 1)
    g = mag[iy, ix]
    inward = -(gx[iy, ix] * ct[None, :] + gy[iy, ix] * st[None, :]) / np.maximum(g, 1e-12)
    return ((g > thr) & (inward > math.cos(math.pi / 4))).mean(axis=1)


def find_circles_opencv(binary: np.ndarray, r_min: float, r_max: float, *, min_dist: float,
                        sensitivity: float = 0.2, variant: str = "alt",
                        canny_high: float | None = None) -> np.ndarray:
    """Circles in a binary (0/255) image -> (N, 4) float64 (x, y, r, metric) [px]."""
    img = cv2.GaussianBlur(binary.astype(np.uint8), (7, 7), 1.5)
    if variant == "alt":
        method, p1, p2 = cv2.HOUGH_GRADIENT_ALT, canny_high or 300.0, float(np.clip(1 - sensitivity, 0.01, 1.0))
    elif variant == "gradient":
        method, p1 = cv2.HOUGH_GRADIENT, canny_high or 100.0
        p2 = max(1.0, (1 - sensitivity) * 2 * math.pi * r_min)
    else:
        raise ValueError(f"variant must be 'alt' or 'gradient', got {variant!r}")
    found = cv2.HoughCircles(img, method, 1, max(min_dist, 1.0), param1=p1, param2=p2,
                             minRadius=max(int(math.floor(r_min)), 1),
                             maxRadius=int(math.ceil(r_max)))
    if found is None:
        return np.zeros((0, 4))
    c = found.reshape(-1, 3).astype(np.float64)
    if variant == "gradient":  # classic variant reports pixel-center coordinates + 0.5
        c[:, :2] -= 0.5
    metric = edge_support(img.astype(np.float32) / 255.0, c)
    return np.column_stack([c, metric])
