"""`brush-sim filament`: one clamped filament, the outside check of the DEM mechanics.

Load cases (combinable): a static tip force and/or tip torque, settled with damping; a released
tip deflection (free vibration, first frequency from the trace); steady hub rotation. The clamp
frame: x along the undeformed filament, y along the tip force (or the release deflection), z
completing the right-handed frame; the filament is built along world x with the hub axis
(spindle, world z) at distance ``--hub-radius`` behind the clamp, so with rotation the clamp frame
turns with the hub.

The library behind the command and the mechanics benchmark is :mod:`brush_sim.dem.clamped`.
"""

from __future__ import annotations

import json
import math
import time

import numpy as np

from brush_sim.dem.clamped import ClampedFilament, clamped_filament, release, settle
from brush_sim.errors import UserError

__all__ = ["register", "run_case"]


def run_case(args) -> dict:
    """Run the load cases of parsed ``args``; returns the JSON-able result."""
    from brush_sim.dem.references import zero_crossing_frequency

    t0 = time.perf_counter()
    fil = clamped_filament(length=args.length, diameter=args.diameter, elements=args.elements,
                           material=args.material, damping_ratio=args.damping_ratio,
                           safety_factor=args.safety_factor, time_step=args.time_step,
                           hub_radius=args.hub_radius, hub_speed=args.hub_speed, device=args.device)
    force = _vector(args.tip_force, (0.0, 1.0, 0.0), "--tip-force")
    torque = _vector(args.tip_torque, (1.0, 0.0, 0.0), "--tip-torque")
    result: dict = {"time_step": fil.solver.dt, "dt_crit": fil.solver.dt_crit,
                    "binding_mode": fil.solver.limit.mode, "elements": args.elements}
    steps = 0
    freq = None
    if args.release_deflection is not None:
        t, y = release(fil, deflection=args.release_deflection, periods=args.periods)
        steps += int(round(t[-1] / fil.solver.dt))
        freq = zero_crossing_frequency(t, y, center=0.0)
        result["release_trace"] = {"time": t.tolist(), "tip_y": y.tolist()} if args.trace else None
        result["initial_tip_deflection"] = float(y[0])
    if force is not None or torque is not None:
        fil.control.set_tip_loads(force=_to_world(fil, force), torque=_to_world(fil, torque))
        steps += settle(fil, max_periods=args.max_periods)
    elif args.hub_speed and args.release_deflection is None:
        steps += _run(fil, int(args.revolutions * 2.0 * math.pi / abs(args.hub_speed) / fil.solver.dt))
    result.update({
        "tip_position": fil.tip().tolist(),
        "tip_rotation": fil.tip_rotation().tolist(),
        "first_frequency": freq,
        "first_frequency_continuum": fil.reference.first_frequency(),
        "steps": steps,
        "wall_time": time.perf_counter() - t0,
    })
    if force is not None:
        result["reference_small_load_deflection"] = fil.reference.tip_deflection(float(np.linalg.norm(force)))
    return result


def _run(fil: ClampedFilament, steps: int) -> int:
    fil.solver.simulate(fil.state, fil.control, steps)
    return steps


def _vector(values, axis, option):
    if values is None:
        return None
    if len(values) == 1:
        return np.asarray(axis, dtype=float) * values[0]
    if len(values) == 3:
        return np.asarray(values, dtype=float)
    raise UserError(f"{option} takes 1 value (along the default axis) or 3 (clamp frame), got {len(values)}")


def _to_world(fil: ClampedFilament, vec):
    """Clamp-frame vector -> world at the current hub angle (loads are dead loads in the world)."""
    if vec is None:
        return (0.0, 0.0, 0.0)
    a = float(fil.state.hub_angle.numpy()[0])
    c, s = math.cos(a), math.sin(a)
    return (c * vec[0] - s * vec[1], s * vec[0] + c * vec[1], vec[2])


def _main(args) -> int:
    import warp as wp

    wp.config.log_level = wp.LOG_INFO if args.verbose else wp.LOG_WARNING  # clean stdout for --json
    for name in ("length", "diameter"):
        if not getattr(args, name) > 0:
            raise UserError(f"--{name} must be > 0 (got {getattr(args, name)})")
    if args.elements < 1:
        raise UserError(f"--elements must be >= 1 (got {args.elements})")
    for name in ("revolutions", "periods", "max_periods"):
        if not getattr(args, name) > 0:
            raise UserError(f"--{name.replace('_', '-')} must be > 0 (got {getattr(args, name)})")
    if not args.hub_radius >= 0:
        raise UserError(f"--hub-radius must be >= 0 m (got {args.hub_radius})")
    d = args.release_deflection
    if d is not None and not 0 < abs(d) < args.length:
        raise UserError(f"--release-deflection {d} m: expected non-zero and smaller than the "
                        f"filament length {args.length} m")
    result = run_case(args)
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        tp = result["tip_position"]
        print(f"time step {result['time_step']:.4g} s ({result['time_step'] / result['dt_crit']:.2f} "
              f"x dt_crit, {result['binding_mode']} binds), {result['steps']} steps, "
              f"{result['wall_time']:.2f} s wall")
        print(f"tip position [m] (clamp frame): {tp[0]:.6g} {tp[1]:.6g} {tp[2]:.6g}")
        print(f"tip rotation [rad]: " + " ".join(f"{v:.6g}" for v in result["tip_rotation"]))
        if result.get("reference_small_load_deflection") is not None:
            print(f"small-load reference deflection P l^3/(3EI) + P l/(kGA): "
                  f"{result['reference_small_load_deflection']:.6g} m")
        if result["first_frequency"] is not None:
            print(f"first frequency {result['first_frequency']:.6g} Hz (continuum "
                  f"{result['first_frequency_continuum']:.6g} Hz)")
    return 0


def register(sub) -> None:
    p = sub.add_parser("filament", help="one clamped filament: static load, free vibration, rotation")
    p.add_argument("--length", type=float, default=0.025, help="filament length [m] (default 0.025)")
    p.add_argument("--diameter", type=float, default=1.1e-3, help="filament diameter [m] (default 1.1e-3)")
    p.add_argument("--elements", type=int, default=20, help="rigid elements (default 20)")
    p.add_argument("--material", default="pa612_sic", help="material name (brush_sim.materials)")
    p.add_argument("--tip-force", type=float, nargs="+", metavar="N",
                   help="static dead tip force [N]: one value along y, or 3 (clamp frame)")
    p.add_argument("--tip-torque", type=float, nargs="+", metavar="NM",
                   help="static tip torque [N m]: one value about x (twist), or 3 (clamp frame)")
    p.add_argument("--release-deflection", type=float, metavar="M",
                   help="release from this tip deflection [m] along y; free vibration")
    p.add_argument("--hub-speed", type=float, default=0.0, help="hub rotation speed [rad/s] about z")
    p.add_argument("--hub-radius", type=float, default=0.05, help="clamp distance from the spindle axis [m]")
    p.add_argument("--revolutions", type=float, default=1.0, help="revolutions to run with --hub-speed alone")
    p.add_argument("--periods", type=float, default=4.0, help="first periods to record after release")
    p.add_argument("--max-periods", type=float, default=40.0, help="cap of the static settling run [periods]")
    p.add_argument("--damping-ratio", type=float, default=0.05, help="joint damping ratio zeta")
    p.add_argument("--safety-factor", type=float, default=0.2, help="dt = factor x dt_crit")
    p.add_argument("--time-step", type=float, default=None, help="explicit time step [s] (refused above dt_crit)")
    p.add_argument("--device", default="cpu", help="cpu or cuda")
    p.add_argument("--trace", action="store_true", help="include the release trace in --json")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.add_argument("--verbose", action="store_true", help="let Warp print its messages")
    p.set_defaults(func=_main)
