"""The node pressure map read at coarser node pitches: how much of the peak p_n is node averaging.

The DEM's force map (brush_sim.dem.sensors) shares each contact's normal force bilinearly among the
four nodes around its contact point on a grid of pitch ``model.node_pitch`` (s_t = 0.25 mm for
seed 1, like the seed's workpiece triangles) and averages it over the analysis window. A tip that
strikes leaves a short trace, so a node may carry the force of a few impacts only, and its mean over
a short window is large. Summing k x k blocks of nodes gives the same map at pitch ``k s_t``:
the total force is unchanged, the pressure peak of isolated traces falls, the peak of a broad
contact region does not. `peak_by_pitch` tabulates that, with the 99th percentile beside the
maximum (a peak carried by a handful of nodes differs from it).
"""

from __future__ import annotations

import numpy as np

from brush_sim.dem.sensors import contact_metrics


def coarsen(force_map: np.ndarray, k: int) -> np.ndarray:
    """Sum of ``k`` x ``k`` node blocks [N] (the last rows/columns that do not fill a block are
    dropped; their force is reported by `peak_by_pitch` as ``dropped_force``)."""
    m = np.asarray(force_map, dtype=np.float64)
    k = int(k)
    if k < 1:
        raise ValueError(f"coarsen: block size {k} must be at least 1")
    r, c = (m.shape[0] // k) * k, (m.shape[1] // k) * k
    return m[:r, :c].reshape(r // k, k, c // k, k).sum(axis=(1, 3))


def peak_by_pitch(force_map: np.ndarray, pitch: float, factors=(1, 2, 4)) -> list[dict]:
    """One row per block size: node pitch [m], A_c [m^2], p_max, p_99, p_mean [Pa], the map's force
    sum [N] and the force left out by the block trim [N]."""
    m = np.asarray(force_map, dtype=np.float64)
    rows = []
    for k in factors:
        c = coarsen(m, k)
        area = (k * pitch) ** 2
        met = contact_metrics(c, area)
        p = c[c > 0] / area
        rows.append({"factor": int(k), "pitch": k * pitch, "contact_area": met["contact_area"],
                     "pressure_max": met["pressure_max"], "pressure_p99": float(np.percentile(p, 99)) if p.size else 0.0,
                     "pressure_mean": met["pressure_mean"], "force_sum": met["map_force_sum"],
                     "dropped_force": float(m.sum() - c.sum()), "contact_nodes": met["contact_nodes"]})
    return rows


def table(rows: list[dict]) -> str:
    """Markdown table of `peak_by_pitch` rows (mN/mm^2 = kPa)."""
    out = ["| node pitch [mm] | A_c [mm^2] | p_max [mN/mm^2] | p_99 [mN/mm^2] | p_mean [mN/mm^2] | p_max / p_mean | contact nodes |",
           "| --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        ratio = r["pressure_max"] / r["pressure_mean"] if r["pressure_mean"] else float("nan")
        out.append(f"| {r['pitch'] * 1e3:g} | {r['contact_area'] * 1e6:.4g} | {r['pressure_max'] / 1e3:.4g} | "
                   f"{r['pressure_p99'] / 1e3:.4g} | {r['pressure_mean'] / 1e3:.4g} | {ratio:.3g} | {r['contact_nodes']} |")
    return "\n".join(out) + "\n"
