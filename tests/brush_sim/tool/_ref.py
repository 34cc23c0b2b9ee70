"""Independent references for the pattern tests: brute-force distances with explicit seam images."""

from __future__ import annotations

import numpy as np


def brute_nn(uv: np.ndarray, circumference: float) -> np.ndarray:
    """NN distance of each point by brute force over the images u - C, u, u + C (no KD-tree)."""
    best = np.full(len(uv), np.inf)
    for shift in (-circumference, 0.0, circumference):
        du = uv[:, None, 0] - (uv[None, :, 0] + shift)
        dv = uv[:, None, 1] - uv[None, :, 1]
        d = np.sqrt(du * du + dv * dv)
        if shift == 0.0:
            np.fill_diagonal(d, np.inf)
        best = np.minimum(best, d.min(axis=1))
    return best


def seam_pairs_min(uv: np.ndarray, circumference: float, reach: float) -> tuple[int, float]:
    """(number of pairs within ``reach`` only through the seam, their smallest distance)."""
    du = uv[:, None, 0] - uv[None, :, 0]
    dv = uv[:, None, 1] - uv[None, :, 1]
    direct = np.sqrt(du * du + dv * dv)
    through = np.sqrt((circumference - np.abs(du)) ** 2 + dv * dv)
    mask = (through < reach) & (direct >= reach)
    return int(mask.sum() // 2), float(through[mask].min()) if mask.any() else np.inf
