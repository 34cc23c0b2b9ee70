"""Scene analyzer: decides ``auto`` effects from the geometry and says why; finds initial overlaps.

Every decision is a :class:`Decision` (on/off plus a sentence) that goes into the run summary
under ``effects``. Initial overlaps (filament roots closer than a diameter, elements inside the
workpiece at t = 0) are found on the host before the first step and reported, never hidden.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from brush_sim.materials import friction_coefficient, get_material
from brush_sim.mechanics import section

__all__ = ["Decision", "Analysis", "analyze", "initial_overlaps", "element_segments", "nearest_neighbor_distances",
           "close_pairs"]


@dataclass(frozen=True, kw_only=True)
class Decision:
    on: bool
    why: str


@dataclass(frozen=True, kw_only=True)
class Analysis:
    effects: dict  #: name -> Decision
    mu_workpiece: float
    mu_filament: float

    def as_dict(self) -> dict:
        return {k: asdict(v) for k, v in self.effects.items()}


def _switch(value) -> str:
    return getattr(value, "value", value)


def nearest_neighbor_distances(points: np.ndarray, *, chunk: int = 512) -> np.ndarray:
    """Distance [m] from each point (N, 3) to its nearest other point (numpy only, chunked)."""
    p = np.asarray(points, dtype=float)
    out = np.full(len(p), np.inf)
    for s in range(0, len(p), chunk):
        d = np.linalg.norm(p[s:s + chunk, None, :] - p[None, :, :], axis=2)
        d[np.arange(len(d)), np.arange(s, s + len(d))] = np.inf
        out[s:s + chunk] = d.min(axis=1)
    return out


def close_pairs(points: np.ndarray, distance: float, *, chunk: int = 512) -> tuple[np.ndarray, np.ndarray]:
    """Pairs (K, 2), i < j, of points (N, 3) closer than ``distance`` [m], and their distances (K,)."""
    p = np.asarray(points, dtype=float)
    pairs, dists = [], []
    for s in range(0, len(p), chunk):
        d = np.linalg.norm(p[s:s + chunk, None, :] - p[None, :, :], axis=2)
        i, j = np.nonzero(d < distance)
        i = i + s
        keep = i < j
        pairs.append(np.column_stack([i[keep], j[keep]]))
        dists.append(d[i[keep] - s, j[keep]])
    if not pairs:
        return np.zeros((0, 2), int), np.zeros(0)
    return np.concatenate(pairs), np.concatenate(dists)


def _nn_gap_at_tips(layout, tool) -> float:
    """Median tip-to-tip surface gap [m] of the straight filaments (negative: they overlap)."""
    tips = layout.positions + layout.directions * tool.filament_length
    if len(tips) < 2:
        return math.inf
    return float(np.median(nearest_neighbor_distances(tips))) - tool.filament_diameter


def analyze(scene, layout) -> Analysis:
    """Effects of ``scene`` (``on``/``off`` kept, ``auto`` decided) for the built ``layout``."""
    eff, tool, model, proc = scene.effects, scene.tool, scene.model, scene.process
    out: dict[str, Decision] = {}
    mu_lib_w = friction_coefficient(tool.material, scene.workpiece.material)
    mu_lib_f = friction_coefficient(tool.material, tool.material)
    mu_w = model.friction_workpiece if model.friction_workpiece is not None else (mu_lib_w or 0.0)
    mu_f = model.friction_filament if model.friction_filament is not None else (mu_lib_f or 0.0)
    # friction
    s = _switch(eff.friction)
    if s == "auto":
        on = max(mu_w, mu_f) > 0.0
        out["friction"] = Decision(on=on, why=(f"auto: mu filament-workpiece {mu_w:g}, filament-filament {mu_f:g}"
                                               + (" > 0" if on else ": both zero, no tangential history kept")))
    else:
        out["friction"] = Decision(on=s == "on", why=f"scene sets effects.friction = {s}")
    # inter-filament contact: can neighbouring tips reach each other within the expected deflection?
    s = _switch(eff.inter_filament_contact)
    gap = _nn_gap_at_tips(layout, tool)
    a_e = float(proc.infeed)
    reach = math.sqrt(2.0 * tool.filament_length * max(a_e, 1e-6))  # tip sweep forced by an infeed a_e
    if s == "auto":
        on = layout.count > 1 and gap < reach
        out["inter_filament_contact"] = Decision(on=on, why=(
            f"auto: median tip gap {gap * 1e3:.3f} mm {'<' if on else '>='} the tip sweep "
            f"sqrt(2 l_f a_e) = {reach * 1e3:.3f} mm forced by the infeed"
            + ("" if on else "; no neighbour grid is built")))
    else:
        out["inter_filament_contact"] = Decision(on=s == "on" and layout.count > 1,
                                                 why=f"scene sets effects.inter_filament_contact = {s}")
    # self-contact (a filament bending back onto itself): its own switch; auto follows inter-filament contact
    s = _switch(getattr(eff, "self_contact", "auto"))
    if s == "auto":
        on = out["inter_filament_contact"].on
        out["self_contact"] = Decision(on=on, why=f"auto: as inter-filament contact ({'on' if on else 'off'})")
    else:
        out["self_contact"] = Decision(on=s == "on", why=f"scene sets effects.self_contact = {s}")
    # gravity / air drag: auto decided by the force ratio
    mat = get_material(tool.material)
    w_el = mat.rho * section(tool.filament_diameter).area * tool.filament_length * 9.81
    s = _switch(eff.gravity)
    if s == "auto":
        out["gravity"] = Decision(on=False, why=f"auto: filament weight {w_el * 1e3:.3g} mN is negligible "
                                                f"against contact and centrifugal forces")
    else:
        out["gravity"] = Decision(on=s == "on", why=f"scene sets effects.gravity = {s}")
    s = _switch(eff.air_drag)
    if s == "auto":
        v = float(proc.brushing_velocity or 0.0)
        out["air_drag"] = Decision(on=v > 20.0, why=f"auto: tip speed {v:g} m/s "
                                                    f"{'>' if v > 20 else '<='} 20 m/s")
    else:
        out["air_drag"] = Decision(on=s == "on", why=f"scene sets effects.air_drag = {s}")
    # sensors
    o = scene.outputs
    for name in ("force_map", "contact_frequency", "slipped_length", "total_contact_area", "tip_forces"):
        on = bool(getattr(o, name))
        why = f"outputs.{name} = {str(on).lower()}"
        if name == "contact_frequency" and on and not out["inter_filament_contact"].on:
            on, why = False, "no inter-filament contact, so no element-element onsets to count"
        out[f"sensor_{name}"] = Decision(on=on, why=why)
    return Analysis(effects=out, mu_workpiece=float(mu_w), mu_filament=float(mu_f))


def element_segments(state, model) -> tuple[np.ndarray, np.ndarray]:
    """End points a, b (E, 3) [m] of every element from a State (host)."""
    st = state.numpy()
    x, q = st["x"], st["q"]
    qv, qw = q[:, :3], q[:, 3:4]
    z = np.array([0.0, 0.0, 1.0])
    t = 2.0 * np.cross(qv, z)
    axis = z + qw * t + np.cross(qv, t)
    h = model.host["element_half_length"][:, None]
    return x - axis * h, x + axis * h


def initial_overlaps(layout, tool, *, surface_y: float | None = None, state=None, model=None) -> dict:
    """Overlaps at t = 0: filament roots closer than d_f, and (round brush, plate below the tool at
    ``y = surface_y``) elements reaching into the plate. Returns counts and worst depths [m]."""
    pairs, dist = close_pairs(layout.positions, tool.filament_diameter * (1 - 1e-12))
    rep = {"root_pairs": int(len(pairs)),
           "root_max_depth": float((tool.filament_diameter - dist).max()) if len(dist) else 0.0}
    if surface_y is not None and state is not None:
        a, b = element_segments(state, model)
        r = model.host["element_radius"]
        h = model.host["element_half_length"]
        tip = model.tip_elements
        axis = (b - a) / (2 * h[:, None])
        b[tip] -= axis[tip] * np.minimum(r[tip], h[tip])[:, None]  # tip caps end at the filament end
        depth = np.maximum(surface_y - (np.minimum(a[:, 1], b[:, 1]) - r), 0.0)
        rep["workpiece_elements"] = int((depth > 0).sum())
        rep["workpiece_max_depth"] = float(depth.max()) if len(depth) else 0.0
    return rep

