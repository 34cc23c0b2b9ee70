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

__all__ = ["point_overrides", "run_dem_point", "run_model_point", "fit_constants", "compare", "load_reference",
           "FIGURES"]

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
    """DEM summary figures of one point (brush_sim.dem.run.run_process)."""
    from brush_sim.dem.run import run_process

    r = run_process(_scene(scene_source, base, point), device=device, sector_deg=sector_deg, progress=progress)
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
    """(Calibration, per-point model figures with the fitted constants): module doc."""
    from brush_sim.realtime.calibration import DEFAULTS

    start = start or DEFAULTS
    raw = replace(start, force_scale=1.0, speed_exponent=0.0, source={})
    qs = [run_model_point(scene_source, base, p, calibration=raw, sector_deg=sector_deg) for p in points]
    y = np.array([math.log(d["mean_normal_force"] / q["mean_normal_force"]) for d, q in zip(dem, qs)])
    lv = np.array([math.log(q["tip_speed"] / start.reference_speed) for q in qs])
    if np.ptp(lv) > 1e-6:
        A = np.vstack([np.ones_like(lv), lv]).T
        (lc, p), *_ = np.linalg.lstsq(A, y, rcond=None)
    else:
        lc, p = float(y.mean()), 0.0
    cal = replace(start, force_scale=float(math.exp(lc)), speed_exponent=float(p))
    # the forces scale with c_F (v/v_ref)^p; the node map's support (A_c) does not change
    fitted = []
    for q in qs:
        k = cal.force_scale * (q["tip_speed"] / cal.reference_speed) ** cal.speed_exponent
        fitted.append(q | {"mean_normal_force": k * q["mean_normal_force"],
                           "mean_tangential_force": k * q["mean_tangential_force"]})
    return cal, fitted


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
    rows = json.loads((Path(sweep_dir) / "sweep.json").read_text())
    keep = FIGURES + ("pressure_max", "pressure_mean", "wall_time", "steps", "filament_count", "element_count",
                      "time_step")
    return {"command": command, "machine": machine, "base_overrides": list(base_overrides), "sector_deg": sector_deg,
            "points": [{"point": {k: float(v) for k, v in r["point"].items()},
                        "dem": {k: r["summary"].get(k) for k in keep}} for r in rows]}
