"""Fitting the realtime level's constants to DEM results (``brush-sim calibrate``) and comparing the two.

A *point* is a set of scene overrides (e.g. ``{"process.brushing_velocity": 10, "process.infeed": 0.002}``)
on top of a base scene and base overrides; both levels run it as the same reduced-tool pass
(``sector_deg``) or the same full program. The DEM side of a point is its summary figures
(``mean_normal_force``, ``mean_tangential_force``, ``contact_area``), run here or read from a stored
reference file (:func:`load_reference`).

The fit: the realtime force goes as ``c_F (v_tip / v_ref)^p`` times the quasi-static elastica force
(brush_sim.realtime.calibration), so ``log(F_DEM / F_qs) = log c_F + p log(v_tip / v_ref)`` is a
linear least-squares problem in (log c_F, p) over the calibration points (``p = 0`` when they share
one tip speed). Only F_n,mu enters; F_t,mu and A_c are checked, not fitted.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np

from brush_sim.errors import UserError

__all__ = ["point_overrides", "run_dem_point", "run_model_point", "fit_constants", "fit_strike", "compare",
           "load_reference", "FIGURES", "STRIKE_GRID", "STRIKE_FIXED"]

FIGURES = ("mean_normal_force", "mean_tangential_force", "contact_area")


def point_overrides(base: list[str], point: dict) -> list[str]:
    return list(base) + [f"{k}={v}" for k, v in point.items()]


def _scene(scene_source, base, point):
    from brush_sim.scene import load_scene

    return load_scene(scene_source, overrides=point_overrides(base, point))


def tip_speed(scene) -> float:
    """|omega| times the tip radius [m/s] (round) or the largest tip circle radius (cup)."""
    return abs(float(scene.process.omega(scene.tool.tip_radius))) * float(scene.tool.tip_radius)


def run_dem_point(scene_source, base, point, *, sector_deg=None, device="cpu", progress=False) -> dict:
    """DEM summary figures of one point (brush_sim.dem.run.run_process; the DEM whatever the scene's
    model.fidelity says)."""
    from brush_sim.dem.run import run_process

    r = run_process(_scene(scene_source, list(base) + ["model.fidelity=dem"], point), device=device,
                    sector_deg=sector_deg, progress=progress)
    s = r.summary
    return {k: s[k] for k in FIGURES} | {"wall_time": s["wall_time"], "steps": s["steps"],
                                         "filament_count": s["filament_count"], "element_count": s["element_count"]}


def run_model_point(scene_source, base, point, *, calibration, sector_deg=None) -> dict:
    from brush_sim.realtime.runner import run_realtime

    sc = _scene(scene_source, base, point)
    r = run_realtime(sc, sector_deg=sector_deg, calibration=calibration, progress=False)
    s = r.summary
    return {k: s[k] for k in FIGURES} | {"wall_time": s["wall_time"], "build_time": s["build_time"],
                                         "tip_speed": tip_speed(sc), "sim_time": s["sim_time"]}


def fit_constants(scene_source, base, points, dem: list[dict], *, sector_deg=None, start=None):
    """(Calibration, per-point model figures with the fitted constants): module doc.

    Per filament the force factor is ``c_F (v/v_ref)^(p + p_r rho_i) (1 + k rho_i)``. With the
    force-weighted mean packing of a point ``rho = B / A`` (A: the raw elastica force, constants at
    1, 0, 0, 0; A + B: with k = 1), the point's force is about ``c_F A (v/v_ref)^(p + p_r rho) (1 + k rho)``;
    (c_F, p, p_r, k) are fitted to the DEM's F_n,mu by least squares on the log ratio
    (scipy.optimize.least_squares). p is fitted only when the points differ in tip speed, k only when
    they differ in packing by more than 0.05, p_r only when both; the figures returned are model runs
    with the fitted constants."""
    from scipy.optimize import least_squares

    from brush_sim.realtime.calibration import DEFAULTS

    start = start or DEFAULTS
    raw = replace(start, force_scale=1.0, speed_exponent=0.0, speed_exponent_packed=0.0, stiffening=0.0, source={})
    one = replace(raw, stiffening=1.0)
    qs = [run_model_point(scene_source, base, p, calibration=raw, sector_deg=sector_deg) for p in points]
    q1 = [run_model_point(scene_source, base, p, calibration=one, sector_deg=sector_deg) for p in points]
    F = np.array([d["mean_normal_force"] for d in dem])
    A = np.array([q["mean_normal_force"] for q in qs])
    rho = (np.array([b["mean_normal_force"] for b in q1]) - A) / A
    lv = np.array([math.log(q["tip_speed"] / start.reference_speed) for q in qs])
    fit_k = np.ptp(rho) > 0.05
    fit_p = np.ptp(lv) > 1e-6
    names = ["c"] + (["p"] if fit_p else []) + (["k"] if fit_k else []) + (["pr"] if fit_k and fit_p else [])

    def unpack(x):
        d = dict(zip(names, x))
        return d["c"], d.get("p", 0.0), d.get("pr", 0.0), d.get("k", 0.0)

    def resid(x):
        c, p, pr, k = unpack(x)
        return np.log(c) + (p + pr * rho) * lv + np.log(np.maximum(1.0 + k * rho, 1e-3)) - np.log(F / A)

    x0 = [float(np.exp(np.mean(np.log(F / A))))] + [0.0] * (len(names) - 1)
    lo = [1e-3] + [-3.0] * (len(names) - 1)
    hi = [1e3] + [3.0] * (len(names) - 1)
    sol = least_squares(resid, x0, bounds=(lo, hi), xtol=1e-12, ftol=1e-12)
    c, p, pr, k = (float(v) for v in unpack(sol.x))
    cal = replace(start, force_scale=c, speed_exponent=p, speed_exponent_packed=pr, stiffening=k)
    fitted = [run_model_point(scene_source, base, pt, calibration=cal, sector_deg=sector_deg) for pt in points]
    return cal, fitted


#: the striking constants' search grid of :func:`fit_strike`: strike_restitution x strike_damping
STRIKE_GRID = ((0.6, 0.7, 0.8, 0.9, 1.0), (0.0, 0.25, 0.5, 1.0, 2.0))
#: striking constants that calibrate sets, not fits (docs/fidelity.md, "Striking")
STRIKE_FIXED = {"strike_scatter": 0.1, "strike_damping_onset": 1.0}


def fit_strike(scene_source, base, points, dem: list[dict], *, calibration, sector_deg=None):
    """(Calibration, per-point model figures): the striking constants (brush_sim.realtime.strike) for
    ``calibration`` (its force constants kept): ``tip_mass`` the first mode's, :data:`STRIKE_FIXED`,
    and (strike_restitution, strike_damping) the point of :data:`STRIKE_GRID` whose A_c is nearest the
    DEM's over the points (least squares on the log ratio; the first of equals). Forces do not change
    with them (the striking profiles keep each pass's impulse)."""
    from brush_sim.realtime.strike import FIRST_MODE_MASS

    base_cal = replace(calibration, tip_mass=FIRST_MODE_MASS, **STRIKE_FIXED)
    A = np.array([d["contact_area"] for d in dem])
    best = None
    for r in STRIKE_GRID[0]:
        for k in STRIKE_GRID[1]:
            cal = replace(base_cal, strike_restitution=r, strike_damping=k)
            runs = [run_model_point(scene_source, base, p, calibration=cal, sector_deg=sector_deg) for p in points]
            cost = float(np.sum(np.log(np.array([m["contact_area"] for m in runs]) / A) ** 2))
            if best is None or cost < best[0] - 1e-12:
                best = (cost, cal, runs)
    return best[1], best[2]


def compare(model: dict, dem: dict) -> dict:
    """Relative errors model vs DEM [-] of F_n,mu, F_t,mu and A_c."""
    return {k: (model[k] / dem[k] - 1.0) if dem.get(k) else float("nan") for k in FIGURES}


def load_reference(path) -> dict:
    """A stored DEM reference (JSON): ``{"command", "base_overrides", "sector_deg", "points": [{"point":
    {...}, "dem": {...}}]}``; UserError naming what is wrong."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise UserError(f"DEM reference {path}: cannot read it ({exc})") from None
    for key in ("base_overrides", "points"):
        if key not in data:
            raise UserError(f"DEM reference {path}: missing key {key!r}")
    for i, p in enumerate(data["points"]):
        if "point" not in p or "dem" not in p or any(k not in p["dem"] for k in FIGURES):
            raise UserError(f"DEM reference {path}: points[{i}] needs 'point' and 'dem' with {', '.join(FIGURES)}")
    return data


def reference_from_sweep(sweep_dir, *, command: str, base_overrides: list[str], sector_deg, machine: str) -> dict:
    """A DEM reference (:func:`load_reference`) from the ``sweep.json`` of a ``brush-sim sweep`` run."""
    doc = json.loads((Path(sweep_dir) / "sweep.json").read_text())
    # sweep.json is a document (provenance, design, points); failed points have no summary
    rows = [r for r in (doc["points"] if isinstance(doc, dict) else doc) if r.get("status", "ok") == "ok"]
    keep = FIGURES + ("pressure_max", "pressure_mean", "wall_time", "steps", "filament_count", "element_count",
                      "time_step")
    return {"command": command, "machine": machine, "base_overrides": list(base_overrides), "sector_deg": sector_deg,
            "points": [{"point": dict(r["point"]),
                        "dem": {k: r["summary"].get(k) for k in keep}} for r in rows]}
