"""`brush-sim scan-synth`: render synthetic LLTS half scans of a brush body from a pattern CSV."""

from __future__ import annotations

import math
from pathlib import Path

HELP = "synthetic LLTS heightmap(s) (.npz) of a cut brush body from a clamp pattern CSV"


def register(sub) -> None:
    p = sub.add_parser("scan-synth", help=HELP, description=HELP + ". The pattern is in body "
                       "coordinates (u arc length in [0, 2 pi R), v axial from the left face, m).")
    p.add_argument("pattern", metavar="PATTERN.csv", help="clamp CSV with header u_m,v_m[,radius_m,metric]")
    p.add_argument("--preset", default="paper", help="easy | paper | thin | hard (default paper)")
    p.add_argument("--out", required=True, metavar="SCAN.npz",
                   help="output heightmap; with --half both, SCAN_left.npz and SCAN_right.npz")
    p.add_argument("--truth", metavar="TRUTH.csv", help="write the true clamps (frame: see --frame)")
    p.add_argument("--half", default="both", choices=("left", "right", "both"))
    p.add_argument("--filament-diameter", type=float, default=None, help="d_f [m] (default: the preset's)")
    p.add_argument("--body-radius", type=float, default=0.050, help="mantle radius R [m] (default 0.050)")
    p.add_argument("--width", type=float, default=0.020, help="brush width [m] (default 0.020)")
    p.add_argument("--arc-length", type=float, default=None,
                   help="scanned arc per half [m] (default one revolution + 1 %%)")
    p.add_argument("--u-start", type=float, nargs=2, default=(0.0, 0.0011), metavar=("LEFT", "RIGHT"),
                   help="arc position [m] where each half's scan starts (default 0 0.0011)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--frame", choices=("body", "scan"), default="body",
                   help="truth v from the brush's left face (body, default) or the scan's column 0")
    p.add_argument("--compress", action="store_true", help="compressed .npz (smaller, slower to load)")
    p.set_defaults(func=run)


def run(args) -> int:
    from dataclasses import replace

    import numpy as np

    from brush_sim.errors import UserError
    from brush_sim.vision.io import Clamps, load_clamps, save_clamps, save_scan
    from brush_sim.vision.synth import render_scans
    from brush_sim.vision.synth_presets import ScanGeometry, get_preset

    preset = get_preset(args.preset)
    d_f = args.filament_diameter or preset.filament_diameter
    if not 50e-6 < d_f < 10e-3:
        raise UserError(f"--filament-diameter {d_f} must be in metres (0.05-10 mm)")
    if not 1e-3 < args.body_radius < 5.0 or not 1e-3 < args.width < 1.0:
        raise UserError("--body-radius and --width must be in metres")
    circ = 2 * math.pi * args.body_radius
    pat = load_clamps(args.pattern)
    if len(pat) == 0:
        raise UserError(f"{args.pattern}: the pattern has no clamps")
    uv = pat.uv
    if uv[:, 0].min() < -1e-6 or uv[:, 0].max() >= circ + 1e-6:
        raise UserError(f"{args.pattern}: u spans [{uv[:, 0].min():.4g}, {uv[:, 0].max():.4g}] m, outside "
                        f"[0, {circ:.4g}) for --body-radius {args.body_radius} m")
    if uv[:, 1].min() < -1e-6 or uv[:, 1].max() > args.width + 1e-6:
        raise UserError(f"{args.pattern}: v spans [{uv[:, 1].min():.4g}, {uv[:, 1].max():.4g}] m, outside "
                        f"[0, --width {args.width}] m")
    geom = ScanGeometry(body_radius=args.body_radius, width=args.width,
                        dy=2 * math.pi * args.body_radius * (2.0 / 60.0) / 1000.0,
                        right_offset=args.width - 0.016 + 0.0005,
                        u_start_left=args.u_start[0], u_start_right=args.u_start[1],
                        arc_length=args.arc_length or circ * 1.01)
    halves = ("left", "right") if args.half == "both" else (args.half,)
    scans, truth = render_scans(uv, replace(preset, filament_diameter=d_f), geom, halves=halves,
                                seed=args.seed, filament_diameter=d_f, progress=True)
    out = Path(args.out)
    names = [out] if len(scans) == 1 else [out.with_name(f"{out.stem}_{h}{out.suffix or '.npz'}")
                                           for h in halves]
    for name, scan in zip(names, scans):
        save_scan(name, scan, compress=args.compress)
        print(f"wrote {name}: {scan.shape[0]} x {scan.shape[1]} px, pitch "
              f"{scan.pitch[0]*1e6:.3f} x {scan.pitch[1]*1e6:.3f} um, axial offset "
              f"{scan.axial_offset*1e3:.2f} mm")
    if args.truth:
        if args.frame == "body":
            truth = Clamps(u=truth.u, v=truth.v + scans[0].axial_offset, radius=truth.radius,
                           metric=truth.metric)
        save_clamps(args.truth, truth)
        print(f"wrote {args.truth}: {len(truth)} true clamps ({args.frame} frame of the {halves[0]} half)")
    return 0
