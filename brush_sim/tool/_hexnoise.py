"""Gaussian displacement of lattice sites with an optional guaranteed minimum distance.

Used by the ``hexagonal`` pattern model. Every point is displaced from its own
lattice site by ``noise * N(0, 1)`` per axis (``u`` wrapped across the seam,
``v`` reflected at the mantle edges). With ``min_distance > 0`` a displacement
is kept only if it leaves every centre distance >= ``min_distance``; a point
whose ``tries`` draws all fail stays on its site. That site is always legal:
it is at least one lattice spacing from every other site, and every moved
point was checked against it. All draws of one round are vectorized.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from brush_sim.tool._sampling import wrap

__all__ = ["displace"]


def _reflect(v: np.ndarray, w: float) -> np.ndarray:
    v = np.where(v < 0, -v, v)
    v = np.where(v > w, 2 * w - v, v)
    return np.clip(v, 0.0, w)


def _close_pairs(pos: np.ndarray, c: float, d: float) -> np.ndarray:
    """Pairs (K, 2) of indices closer than d (periodic in u)."""
    shifted = pos.copy()
    shifted[:, 1] -= shifted[:, 1].min()
    tree = cKDTree(shifted, boxsize=[c, 0.0])
    pairs = tree.query_pairs(d * (1 - 1e-12), output_type="ndarray")
    if len(pairs) == 0:
        return pairs
    du = pos[pairs[:, 0], 0] - pos[pairs[:, 1], 0]
    du -= c * np.round(du / c)
    dv = pos[pairs[:, 0], 1] - pos[pairs[:, 1], 1]
    return pairs[du * du + dv * dv < d * d]


def displace(sites: np.ndarray, rng: np.random.Generator, *, c: float, w: float, noise: float,
             min_distance: float, tries: int) -> np.ndarray:
    """Sites (N, 2) [m] displaced by Gaussian noise [m]; returns new positions (N, 2) [m]."""
    pos = sites.copy()
    pending = np.ones(len(sites), dtype=bool)
    for _ in range(max(1, tries) if min_distance > 0 else 1):
        idx = np.flatnonzero(pending)
        if len(idx) == 0:
            break
        prop = sites[idx] + rng.normal(0.0, noise, (len(idx), 2))
        prop[:, 0] = wrap(prop[:, 0], c)
        prop[:, 1] = _reflect(prop[:, 1], w)
        trial = pos.copy()
        trial[idx] = prop
        accepted = np.zeros(len(sites), dtype=bool)
        accepted[idx] = True
        if min_distance > 0:
            while True:
                pairs = _close_pairs(trial, c, min_distance)
                if len(pairs) == 0:
                    break
                culprits = pairs.ravel()
                culprits = np.unique(culprits[accepted[culprits]])
                if len(culprits) == 0:  # cannot happen: the sites are legal
                    raise AssertionError("hexagonal noise: conflict without a moved point")
                trial[culprits] = sites[culprits]
                accepted[culprits] = False
        pos = trial
        pending &= ~accepted
    return pos
