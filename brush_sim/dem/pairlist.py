"""Element-element pair lists on the host (numpy + scipy): the initial list and the reference.

The device keeps the element-element pairs as a CSR list (kernels_contact "CSR pair list"); this
module builds the same list on the host from a state, once, where a device search would be slow
(the full seed-1 tool on CPU: 4 hash-grid launches of about 49 s each before), and gives the
brute-force geometry that tests compare the device list with.

Shapes are capsules (segment ``x +- h e_z`` of radius ``r``, the tip element's distal cap ending at
the filament end) or distal spheres, as in kernels_contact ``pair_geometry``; lengths in m.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["HostPairs", "element_axes", "segment_distance", "host_pairs"]


def element_axes(q: np.ndarray) -> np.ndarray:
    """Unit body-z axes (n, 3) of quaternions (n, 4) in (x, y, z, w) order."""
    q = np.asarray(q, dtype=np.float64)
    x, y, z, w = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    return np.stack([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)], axis=1)


def segment_distance(p1, q1, p2, q2) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Closest points of segments ``p1-q1`` and ``p2-q2`` (arrays (m, 3)): ``(dist, s, t)``, with the
    same clamping and parallel rule as kernels_contact ``closest_segment_segment``."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a = np.einsum("ij,ij->i", d1, d1)
    e = np.einsum("ij,ij->i", d2, d2)
    f = np.einsum("ij,ij->i", d2, r)
    c = np.einsum("ij,ij->i", d1, r)
    b = np.einsum("ij,ij->i", d1, d2)
    denom = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s_gen = np.clip((b * f - c * e) / denom, 0.0, 1.0)
        t0 = np.clip(np.einsum("ij,ij->i", p2 - p1, d1) / a, 0.0, 1.0)
        t1 = np.clip(np.einsum("ij,ij->i", q2 - p1, d1) / a, 0.0, 1.0)
        s = np.where(denom > 1.0e-6 * a * e, s_gen, 0.5 * (t0 + t1))
        t = (b * s + f) / e
        low, high = t < 0.0, t > 1.0
        s = np.where(low, np.clip(-c / a, 0.0, 1.0), np.where(high, np.clip((b - c) / a, 0.0, 1.0), s))
    t = np.clip(t, 0.0, 1.0)
    dist = np.linalg.norm(p1 + d1 * s[:, None] - p2 - d2 * t[:, None], axis=1)
    return dist, s, t


@dataclass(frozen=True)
class HostPairs:
    """Pairs ``i < j`` (sorted by i, then j) with their shape distance and overlap [m]."""

    i: np.ndarray  #: (m,) int32
    j: np.ndarray  #: (m,) int32
    distance: np.ndarray  #: (m,) distance of the full segments (what the list's skin test uses) [m]
    overlap: np.ndarray  #: (m,) contact overlap r_i + r_j - d (tip caps shortened) [m]; < 0: gap

    def __len__(self) -> int:
        return len(self.i)


def host_pairs(*, x, q, radius, half_length, filament, index, kinematic, is_tip, skin: float,
               radius_scale: float = 1.0, sphere: bool = False, pair_mask: int = 3) -> HostPairs:
    """Every pair (i < j) whose shapes are closer than ``(r_i + r_j) * radius_scale + skin`` [m],
    of the kinds ``pair_mask`` keeps (bit 1: different filaments, bit 2: one filament), excluding joint
    neighbours (same filament, index one apart) and pairs of two kinematic elements:
    the rule of kernels_contact ``listed_pair``. Candidates come from a k-d tree of the centres."""
    from scipy.spatial import cKDTree

    x = np.asarray(x, dtype=np.float64)
    n = len(x)
    r = np.asarray(radius, dtype=np.float64) * radius_scale
    h = np.asarray(half_length, dtype=np.float64)
    if n < 2:
        e = np.zeros(0, dtype=np.int32)
        return HostPairs(e, e, np.zeros(0), np.zeros(0))
    reach = 2.0 * h.max() + 2.0 * r.max() + skin
    cand = cKDTree(x).query_pairs(reach, output_type="ndarray").astype(np.int64)
    if len(cand):
        cand.sort(axis=1)
    i, j = (cand[:, 0], cand[:, 1]) if len(cand) else (np.zeros(0, np.int64), np.zeros(0, np.int64))
    fil, idx, kin = np.asarray(filament), np.asarray(index), np.asarray(kinematic)
    same = fil[i] == fil[j]
    keep = ~(same & (np.abs(idx[i] - idx[j]) <= 1)) & ~((kin[i] != 0) & (kin[j] != 0))
    if not pair_mask & 1:  # no pairs of different filaments
        keep &= same
    if not pair_mask & 2:  # no self-contact within a filament
        keep &= ~same
    i, j = i[keep], j[keep]
    ax = element_axes(q)
    a = x - ax * h[:, None]
    b = x + ax * h[:, None]
    if sphere:
        dist = np.linalg.norm(b[i] - b[j], axis=1)
    else:
        dist = segment_distance(a[i], b[i], a[j], b[j])[0]
    listed = dist < r[i] + r[j] + skin
    i, j, dist = i[listed], j[listed], dist[listed]
    # contact overlap with the tip element's distal cap ending at the filament end
    tip = np.asarray(is_tip) != 0
    hb = np.where(tip, h - np.minimum(r, h), h)
    bt = x + ax * hb[:, None]
    if sphere:
        dc = np.linalg.norm(bt[i] - bt[j], axis=1)
    else:
        dc = segment_distance(a[i], bt[i], a[j], bt[j])[0]
    order = np.lexsort((j, i))
    i, j, dist, dc = i[order], j[order], dist[order], dc[order]
    return HostPairs(i.astype(np.int32), j.astype(np.int32), dist, r[i] + r[j] - dc)
