"""`brush-sim calibrate SCENE`: fit the realtime level's constants to DEM runs and store them beside the scene.

Runs the DEM at the calibration points (default per packaged scene, below; ``--point`` to choose),
fits the constants (brush_sim.realtime.fit) and writes ``<scene>.calibration.yaml`` beside the
scene (packaged scenes: ``brush_sim/scenes/``; ``--out`` elsewhere) with the DEM figures it used
and the command. ``--reference FILE`` takes the DEM figures of the points from a stored reference
(JSON, brush_sim.realtime.fit.load_reference) instead of running them. ``--check`` refits and
compares with the stored file instead of writing (exit 1 when a constant differs by more than
``--tolerance``). Where the plan says so (seed 1), the striking constants (the tips' first-mode
flight, brush_sim.realtime.strike) are fitted to the DEM's A_c of the same points after the force
constants (brush_sim.realtime.fit.fit_strike; ``--no-striking`` leaves them off).
"""

from __future__ import annotations

import datetime as _dt
import shlex
import sys

__all__ = ["register", "PLANS"]

#: default calibration plan per packaged scene: base overrides, reduced tool and points
PLANS = {
    "seed1_round_brush": {
        "base": ["model.elements_per_filament=10", "model.contact_stiffness_factor=0.1", "model.contact_slots=16"],
        "sector": 60.0,
        "striking": True,  # fit the striking constants (the fast path's first-mode flight) to A_c
        # two speeds on the scene's tool and on a sparser one (1000 filaments): tip-speed exponent and
        # packing factor are then both determined
        "points": [{"process.brushing_velocity": 10.0, "process.infeed": 0.002},
                   {"process.brushing_velocity": 30.0, "process.infeed": 0.002},
                   {"tool.filament_count": 1000, "process.brushing_velocity": 10.0, "process.infeed": 0.002},
                   {"tool.filament_count": 1000, "process.brushing_velocity": 30.0, "process.infeed": 0.002}],
    },
}


def register(sub) -> None:
    p = sub.add_parser("calibrate", help="fit the realtime level's constants to DEM runs; stored beside the scene")
    p.add_argument("scene", help="scene YAML file or packaged scene name")
    p.add_argument("--set", dest="overrides", action="append", default=None, metavar="KEY=VALUE",
                   help="base scene overrides for every point (default: the scene's plan, e.g. the reduced "
                        "grid settings of seed1_round_brush)")
    p.add_argument("--point", action="append", default=None, metavar="KEY=V[,KEY=V]",
                   help="a calibration point as scene overrides (repeatable; default: the scene's plan)")
    p.add_argument("--sector", type=float, default=None, metavar="DEG",
                   help="reduced tool (round brushes), see brush-sim run (default: the scene's plan)")
    p.add_argument("--full", action="store_true", help="no reduced tool even where the plan has one")
    p.add_argument("--device", default="cpu", help="DEM device (default cpu)")
    p.add_argument("--reference", default=None, metavar="JSON",
                   help="take the DEM figures of the points from this stored reference instead of running them")
    p.add_argument("--out", default=None, help="calibration file (default: beside the scene)")
    p.add_argument("--check", action="store_true",
                   help="refit and compare with the stored calibration instead of writing it")
    p.add_argument("--tolerance", type=float, default=0.02, help="--check: relative tolerance (default 0.02)")
    p.add_argument("--no-striking", action="store_true",
                   help="leave the striking model off (tips kept on the surface) even where the plan fits it")
    p.add_argument("--tables-only", action="store_true",
                   help="only build the scene's elastica tables and ship them with the package (packaged scenes)")
    p.set_defaults(func=_calibrate)


def _parse_point(text: str) -> dict:
    from brush_sim.errors import UserError
    from brush_sim.scene import parse_override

    out = {}
    for item in text.split(","):
        if "=" not in item:
            raise UserError(f"--point {text!r}: expected KEY=V[,KEY=V]")
        keys, value = parse_override(item.strip())
        out[".".join(keys)] = value
    return out


def _calibrate(args) -> int:
    from pathlib import Path

    from brush_sim.errors import UserError
    from brush_sim.realtime.calibration import calibration_path, load_calibration, save_calibration
    from brush_sim.realtime.fit import compare, fit_constants, load_reference, point_overrides, run_dem_point

    if args.tables_only:
        return _ship(args.scene, [list(args.overrides or [])])
    plan = PLANS.get(Path(args.scene).stem if Path(args.scene).exists() else args.scene, {})
    base = list(args.overrides) if args.overrides is not None else list(plan.get("base", []))
    points = [_parse_point(p) for p in args.point] if args.point else list(plan.get("points", [{}]))
    sector = None if args.full else (args.sector if args.sector is not None else plan.get("sector"))
    out = Path(args.out) if args.out else calibration_path(args.scene)
    dem = []
    if args.reference:
        ref = load_reference(args.reference)
        if list(ref["base_overrides"]) != base or (ref.get("sector_deg") or None) != (sector or None):
            raise UserError(f"--reference {args.reference}: made with base overrides {ref['base_overrides']} and "
                            f"sector {ref.get('sector_deg')}, not {base} and sector {sector}")
        by_point = {tuple(sorted(p["point"].items())): p["dem"] for p in ref["points"]}
        for pt in points:
            key = tuple(sorted(pt.items()))
            if key not in by_point:
                raise UserError(f"--reference {args.reference}: no DEM figures for point {pt}")
            dem.append(by_point[key])
    else:
        try:
            from tqdm import tqdm
        except ImportError:
            tqdm = None
        it = tqdm(points, desc="calibrate: DEM points", unit="run") if tqdm else points
        for pt in it:
            dem.append(run_dem_point(args.scene, base, pt, sector_deg=sector, device=args.device))
    start = load_calibration(out) if (args.check and out.exists()) else None
    cal, fitted = fit_constants(args.scene, base, points, dem, sector_deg=sector, start=None)
    names = ["force_scale", "speed_exponent", "speed_exponent_packed", "stiffening"]
    if plan.get("striking") and not args.no_striking:
        from brush_sim.realtime.fit import fit_strike

        cal, fitted = fit_strike(args.scene, base, points, dem, calibration=cal, sector_deg=sector)
        names += ["strike_restitution", "strike_damping"]
    rows = []
    for pt, d, m in zip(points, dem, fitted):
        err = compare(m, d)
        rows.append({"point": pt, "dem": {k: (float(v) if isinstance(v, (int, float)) else v) for k, v in d.items()},
                     "model": {k: float(m[k]) for k in err}, "error": {k: float(v) for k, v in err.items()}})
        print(f"  {pt}: F_n,mu DEM {d['mean_normal_force']:.4g} N, model {m['mean_normal_force']:.4g} N "
              f"({err['mean_normal_force'] * 100:+.1f} %); A_c DEM {d['contact_area'] * 1e6:.4g} mm^2, "
              f"model {m['contact_area'] * 1e6:.4g} mm^2 ({err['contact_area'] * 100:+.1f} %)")
    print(", ".join(f"{k} = {getattr(cal, k):.5g}" for k in names + (["tip_mass"] if cal.tip_mass else [])))
    if args.check:
        if start is None:
            raise UserError(f"--check: no stored calibration at {out}")
        bad = []
        for k in names + ["tip_mass", "strike_scatter", "strike_damping_onset"]:
            a, b = getattr(cal, k), getattr(start, k)
            if abs(a - b) > args.tolerance * max(abs(b), 0.0 if k == "force_scale" else 1.0):
                bad.append(f"{k}: refit {a:.5g}, stored {b:.5g}")
        if bad:
            print("calibration differs from the stored one: " + "; ".join(bad), file=sys.stderr)
            return 1
        print(f"stored calibration {out} reproduced within {args.tolerance:g}")
        return 0
    cmd = "brush-sim calibrate " + " ".join(shlex.quote(a) for a in sys.argv[2:]) if sys.argv[1:2] == ["calibrate"] \
        else "brush-sim calibrate " + args.scene
    source = {"command": cmd, "date": _dt.datetime.now().strftime("%Y-%m-%d %H:%M"), "base_overrides": base,
              "sector_deg": sector, "dem_from": args.reference or f"DEM runs on {args.device}",
              "fitted": names, "points": rows}
    if "strike_damping" in names:
        from brush_sim.realtime.fit import STRIKE_FIXED, STRIKE_GRID

        source["striking"] = {"set": ["tip_mass (first mode of a clamped beam)"] + sorted(STRIKE_FIXED),
                              "grid": {"strike_restitution": list(STRIKE_GRID[0]),
                                       "strike_damping": list(STRIKE_GRID[1])},
                              "fitted_to": "contact_area of the points (least squares on the log ratio)"}
    out.parent.mkdir(parents=True, exist_ok=True)
    save_calibration(cal.with_values(source=source), out)
    print(f"wrote {out}")
    if out.parent == calibration_path("seed1_round_brush").parent:  # a packaged scene: ship its tables
        _ship(args.scene, [[], point_overrides(base, points[0])])
    return 0


def _ship(scene_source, override_sets) -> int:
    """Build the realtime tables of the scene (each override set) and copy them into the package."""
    import warnings

    from brush_sim.realtime import Calibration, RealtimeBrush
    from brush_sim.realtime.elastica import ship_tables
    from brush_sim.scene import load_scene

    for ov in override_sets:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            b = RealtimeBrush(load_scene(scene_source, overrides=ov), calibration=Calibration(), progress=True)
        for f in ship_tables(b):
            print(f"table {f}")
    return 0
