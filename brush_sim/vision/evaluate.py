"""Detections against ground truth: one-to-one matching, precision, recall, center error.

Coordinates (u, v) [m]; u may be periodic with the mantle circumference.
Candidate pairs closer than the tolerance form a sparse bipartite graph; each
connected component is solved exactly with ``linear_sum_assignment``
(minimum total distance among maximum matchings), which equals one global
assignment but stays cheap for tens of thousands of clamps.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from brush_sim.vision.io import Clamps

__all__ = ["MatchResult", "match_clamps"]


@dataclass(frozen=True, kw_only=True)
class MatchResult:
    """Outcome of matching. pairs: (K, 2) int indices (detection, truth) of true positives.

    Counts only consider points inside the region of interest (if one was given).
    center_rms / center_bias_u / center_bias_v [m] over the matched pairs in the region;
    center_errors: (K,) distance of each of those pairs [m] (for percentiles).
    """

    true_positives: int
    false_positives: int
    false_negatives: int
    pairs: np.ndarray
    center_rms: float
    center_bias_u: float
    center_bias_v: float
    center_errors: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def precision(self) -> float:
        n = self.true_positives + self.false_positives
        return self.true_positives / n if n else float("nan")

    @property
    def recall(self) -> float:
        n = self.true_positives + self.false_negatives
        return self.true_positives / n if n else float("nan")

    def summary(self) -> str:
        return (f"P {self.precision:.2%}  R {self.recall:.2%}  (TP {self.true_positives}, "
                f"FP {self.false_positives}, FN {self.false_negatives}), center RMS "
                f"{self.center_rms*1e6:.1f} um")


def _delta(a: np.ndarray, b: np.ndarray, circumference: float | None) -> np.ndarray:
    d = a - b
    if circumference:
        d[..., 0] -= circumference * np.round(d[..., 0] / circumference)
    return d


def match_clamps(detected: Clamps, truth: Clamps, *, tolerance: float,
                 circumference: float | None = None,
                 roi_u: tuple[float, float] | None = None,
                 roi_v: tuple[float, float] | None = None) -> MatchResult:
    """Match detections to truth one-to-one within ``tolerance`` [m].

    circumference: period of u [m] (full-revolution scans) or None.
    roi_u / roi_v: only points inside count as FP/FN/TP (matching uses all points,
    so a detection just inside matched to a truth just outside is no FP).
    """
    det = detected.uv
    tru = truth.uv
    if circumference:
        det = det.copy()
        tru = tru.copy()
        det[:, 0] %= circumference
        tru[:, 0] %= circumference
    pairs = np.zeros((0, 2), dtype=np.int64)
    if len(det) and len(tru):
        box = None
        if circumference:
            span = float(max(det[:, 1].max(), tru[:, 1].max()) - min(det[:, 1].min(), tru[:, 1].min()))
            box = [circumference, 4 * span + 10 * tolerance + 1.0]
            det_t, tru_t = det.copy(), tru.copy()
            off = min(det[:, 1].min(), tru[:, 1].min())
            det_t[:, 1] -= off
            tru_t[:, 1] -= off
        else:
            det_t, tru_t = det, tru
        cand = cKDTree(det_t, boxsize=box).sparse_distance_matrix(
            cKDTree(tru_t, boxsize=box), tolerance, output_type="ndarray")
        if len(cand):
            pairs = _assign(cand["i"], cand["j"], cand["v"], len(det), len(tru))
    in_det = _inside(det, roi_u, roi_v)
    in_tru = _inside(tru, roi_u, roi_v)
    m_in = in_det[pairs[:, 0]] | in_tru[pairs[:, 1]] if len(pairs) else np.zeros(0, bool)
    matched_det = np.zeros(len(det), bool)
    matched_tru = np.zeros(len(tru), bool)
    matched_det[pairs[:, 0]] = True
    matched_tru[pairs[:, 1]] = True
    tp = int(m_in.sum())
    fp = int((in_det & ~matched_det).sum())
    fn = int((in_tru & ~matched_tru).sum())
    p_in = pairs[m_in]
    if len(p_in):
        d = _delta(det[p_in[:, 0]], tru[p_in[:, 1]], circumference)
        errors = np.hypot(d[:, 0], d[:, 1])
        rms = float(np.sqrt(np.mean(errors ** 2)))
        bu, bv = float(d[:, 0].mean()), float(d[:, 1].mean())
    else:
        rms = bu = bv = float("nan")
        errors = np.zeros(0)
    return MatchResult(true_positives=tp, false_positives=fp, false_negatives=fn, pairs=p_in,
                       center_rms=rms, center_bias_u=bu, center_bias_v=bv, center_errors=errors)


def _inside(p: np.ndarray, roi_u, roi_v) -> np.ndarray:
    ok = np.ones(len(p), bool)
    if roi_u is not None:
        ok &= (p[:, 0] >= roi_u[0]) & (p[:, 0] <= roi_u[1])
    if roi_v is not None:
        ok &= (p[:, 1] >= roi_v[0]) & (p[:, 1] <= roi_v[1])
    return ok


def _assign(i: np.ndarray, j: np.ndarray, dist: np.ndarray, n_det: int, n_tru: int) -> np.ndarray:
    """Max-cardinality, min-distance one-to-one matching per connected component."""
    graph = coo_matrix((np.ones(len(i)), (i, n_det + j)), shape=(n_det + n_tru,) * 2)
    _, comp = connected_components(graph, directed=False)
    edge_comp = comp[i]
    order = np.argsort(edge_comp, kind="stable")
    i, j, dist, edge_comp = i[order], j[order], dist[order], edge_comp[order]
    bounds = np.flatnonzero(np.diff(edge_comp)) + 1
    out = []
    for s, e in zip(np.r_[0, bounds], np.r_[bounds, len(i)]):
        ii, jj, dd = i[s:e], j[s:e], dist[s:e]
        if e - s == 1:
            out.append((ii[0], jj[0]))
            continue
        ud, inv_d = np.unique(ii, return_inverse=True)
        ut, inv_t = np.unique(jj, return_inverse=True)
        big = 1e6 * (dd.max() + 1.0)
        cost = np.full((len(ud), len(ut)), 2 * big)
        cost[inv_d, inv_t] = dd - big  # any real edge beats none: maximum cardinality first
        r, c = linear_sum_assignment(cost)
        real = cost[r, c] < 0
        out.extend(zip(ud[r[real]], ut[c[real]]))
    return np.array(out, dtype=np.int64).reshape(-1, 2)
