"""Hard-core point samplers on a strip periodic in ``u``: RSA and Bridson's Poisson disk.

Domain: ``u`` in ``[0, circumference)`` (periodic), ``v`` in ``[v_lo, v_hi]``
(bounded, or periodic with period ``v_hi - v_lo`` when ``periodic_v``; the
periodic-``v`` case exists for the statistics tests, where edges would bias a
coverage). Lengths in metres; points are float64 arrays of shape (N, 2).

Both samplers keep a background grid of square-ish cells of side at most
``d / sqrt(2)`` (``d`` the minimum distance), so a cell holds at most one point
and a candidate needs only the cells within ``ceil(d / cell)`` of its own.

RSA (random sequential adsorption): candidates arrive uniformly over the
domain and are kept if no kept point lies closer than ``d``. Sampling only
from cells that are not yet known to be covered is the same process (a
candidate in a covered cell would be rejected anyway), so it is exact RSA
that can run all the way to saturation: cells are split in four when the
acceptance rate drops, and children covered by a single disk are dropped
(the idea of Ebeida et al. 2011, "Efficient maximal Poisson-disk sampling").
Candidates are drawn in batches and accepted in their order of arrival, so
the result is the sequential process, not a parallel approximation.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree

__all__ = ["Strip", "rsa", "bridson", "wrap"]

_MAX_LEVEL = 14  # cell splits; at 14 a cell is d/sqrt(2)/16384 wide: the rest is not worth finding


def wrap(u: np.ndarray, period: float) -> np.ndarray:
    """``u`` wrapped into ``[0, period)`` (guarding the float case where ``x % p == p``)."""
    w = np.mod(u, period)
    return np.where(w >= period, 0.0, w)


class Strip:
    """A strip with a point grid for hard-core tests (periodic in u, v bounded or periodic)."""

    def __init__(self, *, circumference: float, v_lo: float, v_hi: float, min_distance: float,
                 periodic_v: bool = False) -> None:
        self.c = float(circumference)
        self.v_lo, self.v_hi = float(v_lo), float(v_hi)
        self.h = self.v_hi - self.v_lo
        self.d = float(min_distance)
        self.periodic_v = periodic_v
        side = self.d / math.sqrt(2.0) if self.d > 0 else max(self.c, self.h, 1e-300)
        self.ncu = max(1, math.ceil(self.c / side))
        self.ncv = max(1, math.ceil(self.h / side)) if self.h > 0 else 1
        self.cu = self.c / self.ncu
        self.cv = self.h / self.ncv if self.h > 0 else side
        self.reach_u = math.ceil(self.d / self.cu) if self.d > 0 else 0
        self.reach_v = math.ceil(self.d / self.cv) if self.d > 0 else 0
        self.occ = np.full((self.ncu, self.ncv), -1, dtype=np.int64)
        self.pts = np.empty((0, 2))
        du, dv = np.meshgrid(np.arange(-self.reach_u, self.reach_u + 1),
                             np.arange(-self.reach_v, self.reach_v + 1), indexing="ij")
        self._off_u, self._off_v = du.ravel(), dv.ravel()

    # -- cells -------------------------------------------------------------------------------
    def cell_of(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Integer cell indices (i along u, j along v) of points of shape (B, 2)."""
        i = np.clip((p[:, 0] // self.cu).astype(np.int64), 0, self.ncu - 1)
        j = np.clip(((p[:, 1] - self.v_lo) // self.cv).astype(np.int64), 0, self.ncv - 1)
        return i, j

    def neighbours(self, i: np.ndarray, j: np.ndarray) -> np.ndarray:
        """Indices of kept points in the cells around (i, j): shape (B, K), -1 where empty."""
        ii = np.mod(i[:, None] + self._off_u[None, :], self.ncu)
        jj = j[:, None] + self._off_v[None, :]
        if self.periodic_v:
            jj = np.mod(jj, self.ncv)
            inside = np.ones_like(jj, dtype=bool)
        else:
            inside = (jj >= 0) & (jj < self.ncv)
            jj = np.clip(jj, 0, self.ncv - 1)
        nb = self.occ[ii, jj]
        return np.where(inside, nb, -1)

    def delta(self, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Minimum-image differences (du, dv) of broadcastable point arrays a - b."""
        du = a[..., 0] - b[..., 0]
        du -= self.c * np.round(du / self.c)
        dv = a[..., 1] - b[..., 1]
        if self.periodic_v:
            dv -= self.h * np.round(dv / self.h)
        return du, dv

    def free(self, cand: np.ndarray) -> np.ndarray:
        """Mask of candidates (B, 2) at least ``d`` from every kept point."""
        if len(self.pts) == 0:
            return np.ones(len(cand), dtype=bool)
        nb = self.neighbours(*self.cell_of(cand))
        q = self.pts[np.maximum(nb, 0)]
        du, dv = self.delta(cand[:, None, :], q)
        close = (du * du + dv * dv < self.d * self.d) & (nb >= 0)
        return ~close.any(axis=1)

    def add(self, new: np.ndarray) -> None:
        """Keep points (M, 2) already known to satisfy the hard core."""
        if len(new) == 0:
            return
        i, j = self.cell_of(new)
        base = len(self.pts)
        self.pts = np.vstack([self.pts, new])
        self.occ[i, j] = base + np.arange(len(new))

    def first_free_in_order(self, cand: np.ndarray) -> np.ndarray:
        """Of candidates (B, 2) in arrival order, the mask kept by sequential acceptance."""
        keep = self.free(cand)
        idx = np.flatnonzero(keep)
        if len(idx) < 2:
            return keep
        sub = cand[idx].copy()
        sub[:, 1] -= self.v_lo
        box = [self.c, self.h if self.periodic_v else 0.0]
        if self.periodic_v:
            sub[:, 1] = wrap(sub[:, 1], self.h)
        pairs = cKDTree(sub, boxsize=box).query_pairs(self.d * (1 - 1e-12), output_type="ndarray")
        if len(pairs):
            pairs = np.sort(pairs, axis=1)
            pairs = pairs[np.argsort(pairs[:, 1], kind="stable")]
            sub_keep = np.ones(len(idx), dtype=bool)
            for a, b in pairs:  # ascending in b: sub_keep[a] is final when b is decided
                if sub_keep[a]:
                    sub_keep[b] = False
            keep[idx[~sub_keep]] = False
        return keep

    def covered(self, x0: np.ndarray, y0: np.ndarray, hu: float, hv: float) -> np.ndarray:
        """Mask of cells [x0, x0+hu] x [y0, y0+hv] lying inside one kept point's disk."""
        if len(self.pts) == 0 or len(x0) == 0:
            return np.zeros(len(x0), dtype=bool)
        chunk = 65536  # bounds the (cells x neighbour cells) temporaries to a few tens of MB
        if len(x0) > chunk:
            return np.concatenate([self.covered(x0[k:k + chunk], y0[k:k + chunk], hu, hv)
                                   for k in range(0, len(x0), chunk)])
        centre = np.column_stack([x0 + 0.5 * hu, y0 + 0.5 * hv])
        nb = self.neighbours(*self.cell_of(wrap_points(centre, self)))
        q = self.pts[np.maximum(nb, 0)]
        inside = nb >= 0
        for cu in (0.0, hu):
            for cv in (0.0, hv):
                corner = np.column_stack([x0 + cu, y0 + cv])
                du, dv = self.delta(corner[:, None, :], q)
                inside &= du * du + dv * dv <= self.d * self.d
        return inside.any(axis=1)


def wrap_points(p: np.ndarray, strip: Strip) -> np.ndarray:
    """Points wrapped into the strip's periodic directions."""
    out = p.copy()
    out[:, 0] = wrap(out[:, 0], strip.c)
    if strip.periodic_v:
        out[:, 1] = strip.v_lo + wrap(out[:, 1] - strip.v_lo, strip.h)
    return out


def rsa(strip: Strip, rng: np.random.Generator, *, count: int | None,
        initial: np.ndarray | None = None) -> np.ndarray:
    """Random sequential adsorption on ``strip`` until ``count`` points (or saturation if None).

    ``initial`` points (M, 2) are kept first (they must respect the hard core).
    Returns all kept points, initial ones first; fewer than ``count`` means the
    strip jammed (no free area left) before reaching it.
    """
    if initial is not None and len(initial):
        strip.add(np.asarray(initial, dtype=float))
    target = math.inf if count is None else int(count)
    if strip.d == 0.0:  # no hard core: a binomial (uniform) pattern
        n = int(target - len(strip.pts))
        u = rng.uniform(0.0, strip.c, n)
        v = rng.uniform(strip.v_lo, strip.v_hi, n)
        strip.add(np.column_stack([wrap(u, strip.c), v]))
        return strip.pts
    gi, gj = np.meshgrid(np.arange(strip.ncu), np.arange(strip.ncv), indexing="ij")
    free_cell = strip.occ.ravel() < 0
    x0 = (gi.ravel() * strip.cu)[free_cell]
    y0 = (strip.v_lo + gj.ravel() * strip.cv)[free_cell]
    hu, hv = strip.cu, strip.cv
    level = 0
    if len(strip.pts):  # cells inside the initial points' discs (cells holding one are gone already)
        keep_mask = ~strip.covered(x0, y0, hu, hv)
        x0, y0 = x0[keep_mask], y0[keep_mask]
    while len(strip.pts) < target and len(x0):
        batch = int(min(max(len(x0), 64), 8192, max(64, 2 * (target - len(strip.pts)))))
        pick = rng.integers(0, len(x0), batch)
        cand = np.column_stack([x0[pick] + rng.uniform(0, hu, batch), y0[pick] + rng.uniform(0, hv, batch)])
        cand = wrap_points(cand, strip)
        if not strip.periodic_v:
            cand[:, 1] = np.clip(cand[:, 1], strip.v_lo, strip.v_hi)
        keep = strip.first_free_in_order(cand)
        new = cand[keep]
        accepted = len(new)
        if len(strip.pts) + len(new) > target:
            new = new[: int(target - len(strip.pts))]
        strip.add(new)
        if accepted < 0.25 * batch:  # most of the remaining cells are (partly) covered: refine
            if level >= _MAX_LEVEL:
                break
            x0 = np.concatenate([x0, x0 + hu / 2, x0, x0 + hu / 2])
            y0 = np.concatenate([y0, y0, y0 + hv / 2, y0 + hv / 2])
            hu, hv, level = hu / 2, hv / 2, level + 1
            alive = ~strip.covered(x0, y0, hu, hv)
            x0, y0 = x0[alive], y0[alive]
    return strip.pts


def bridson(strip: Strip, rng: np.random.Generator, *, tries: int = 30, batch: int = 256) -> np.ndarray:
    """Bridson's Poisson disk sampling (2007) on ``strip``.

    Each active point draws ``tries`` candidates in the annulus [d, 2d]
    (uniform by area) and keeps the first at least ``d`` from every point; a
    point whose candidates all fail retires. Up to ``batch`` active points,
    picked at random, take their turn together; their picks are then accepted
    in order (a pick that collides with an earlier pick of the same round is
    dropped and its point stays active), so the result is a valid Bridson
    sampling with a different visiting order, not an approximation.
    """
    d = strip.d
    first = np.array([[rng.uniform(0, strip.c), rng.uniform(strip.v_lo, strip.v_hi)]])
    strip.add(first)
    active = np.array([0], dtype=np.int64)
    while len(active):
        take = rng.permutation(len(active))[:batch]
        base = strip.pts[active[take]]
        b = len(take)
        rad = np.sqrt(rng.uniform(d * d, 4 * d * d, (b, tries)))
        ang = rng.uniform(0.0, 2 * np.pi, (b, tries))
        cand = base[:, None, :] + np.stack([rad * np.cos(ang), rad * np.sin(ang)], axis=-1)
        cand = cand.reshape(-1, 2)
        ok = np.ones(len(cand), dtype=bool)
        if not strip.periodic_v:
            ok = (cand[:, 1] >= strip.v_lo) & (cand[:, 1] <= strip.v_hi)
        cand = wrap_points(cand, strip)
        ok[ok] = strip.free(cand[ok])
        ok = ok.reshape(b, tries)
        has = ok.any(axis=1)
        first_ok = np.argmax(ok, axis=1)
        picks = cand.reshape(b, tries, 2)[np.flatnonzero(has), first_ok[has]]
        kept = strip.first_free_in_order(picks) if len(picks) else np.zeros(0, dtype=bool)
        n_before = len(strip.pts)
        strip.add(picks[kept])
        retire = np.zeros(len(active), dtype=bool)
        retire[take[~has]] = True
        active = np.concatenate([active[~retire], n_before + np.arange(int(kept.sum()))])
    return strip.pts
