"""`brush-sim detect`: LLTS heightmap(s) -> filament clamp CSV (with P/R against a truth CSV)."""

from __future__ import annotations

HELP = "detect filament clamps in one or two LLTS half scans (.npz) and write a clamp CSV"


def register(sub) -> None:
    p = sub.add_parser("detect", help=HELP, description=HELP + ". Two halves are stitched; the "
                       "overlap is found from the detections.")
    p.add_argument("scans", nargs="+", metavar="SCAN.npz", help="one or two heightmaps")
    p.add_argument("--filament-diameter", type=float, default=None,
                   help="d_f [m], e.g. 0.0011 (default: the file's filament_diameter)")
    p.add_argument("--out", required=True, metavar="CLAMPS.csv", help="u_m,v_m,radius_m,metric")
    p.add_argument("--truth", metavar="TRUTH.csv", help="true clamps (same frame): print P, R, center RMS")
    p.add_argument("--debug-png", metavar="OVERLAY.png", help="binarized scan with detections drawn")
    p.add_argument("--method", default=None,
                   help="relief (default) | phase (faster, for bodies whose clamps all stand well "
                   "proud, docs/vision.md) | seed (the seed's pipeline) | opencv | opencv-gradient")
    p.add_argument("--quality-json", metavar="QUALITY.json",
                   help="write the scan quality report (relief, coverage, dropouts, wobble, rejections)")
    p.add_argument("--sensitivity", type=float, default=None, help="detector sensitivity in (0, 1)")
    p.add_argument("--circumference", type=float, default=None,
                   help="mantle circumference [m] (default 2 pi body_radius from the file)")
    p.add_argument("--partial", action="store_true", help="the scan is a patch: no one-revolution warning")
    p.add_argument("--frame", choices=("body", "scan"), default="body",
                   help="v from the brush's left face (body, default; needs axial_offset in the file, "
                   "loads as a measured pattern) or from the scan's column 0")
    p.set_defaults(func=run)


def _announce_folder(path: str, what: str) -> None:
    """Check that ``path`` can be written; say so when its folder has to be created."""
    from pathlib import Path

    from brush_sim.outputs import output_file

    folder = Path(path).parent
    existed = folder.is_dir()
    output_file(path, what=what)
    if not existed:
        print(f"note: created folder {folder} for {what} {path}")


def run(args) -> int:
    import time
    import warnings

    from brush_sim.errors import UserError
    from brush_sim.vision.evaluate import match_clamps
    from brush_sim.vision.io import Clamps, load_clamps, load_scan, save_clamps
    from brush_sim.vision.pipeline import DetectConfig, detect_clamps

    if len(args.scans) > 2:
        raise UserError(f"detect takes one or two half scans, got {len(args.scans)}")
    # options and output places are checked before the (possibly 1-2 GB) scans are read
    kw = {} if args.method is None else {"method": args.method}
    cfg = DetectConfig(filament_diameter=args.filament_diameter, sensitivity=args.sensitivity,
                       circumference=args.circumference, expect_full_revolution=not args.partial, **kw)
    for path, what in ((args.out, "--out"), (args.debug_png, "--debug-png"),
                       (args.quality_json, "--quality-json")):
        if path:
            _announce_folder(path, what)
    scans = [load_scan(s) for s in args.scans]
    t0 = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        report = detect_clamps(scans, cfg)
    seconds = time.perf_counter() - t0
    for w in caught:
        print(f"warning: {w.message}")
    clamps = report.clamps
    frame = args.frame
    if frame == "body" and report.axial_offset is None:
        print("note: the scan has no axial_offset; writing v from the scan's column 0 (--frame scan)")
        frame = "scan"
    if frame == "body":
        clamps = Clamps(u=clamps.u, v=clamps.v + report.axial_offset, radius=clamps.radius,
                        metric=clamps.metric)
    save_clamps(args.out, clamps)
    px = report.halves[0].working.pixel
    print(f"{len(clamps)} clamps -> {args.out} ({frame} frame) in {seconds:.2f} s; working pixel "
          f"{px[0]*1e6:.1f} x {px[1]*1e6:.1f} um, d_f {report.filament_diameter*1e3:.3g} mm")
    if report.stitch is not None:
        st = report.stitch
        print(f"stitched: right half at du {st.offset_u*1e3:.3f} mm, dv {st.offset_v*1e3:.3f} mm, "
              f"{st.overlap_matches} clamps matched in the overlap ({st.overlap_fraction:.0%})")
    from brush_sim.vision.quality import quality_lines, quality_report

    quality = quality_report(report, cfg.preprocess)
    for line in quality_lines(quality):
        print(line)
    if args.quality_json:
        import json

        with open(args.quality_json, "w") as fh:
            json.dump(quality, fh, indent=1)
        print(f"wrote {args.quality_json}")
    match = truth = None
    if args.truth:
        truth = load_clamps(args.truth)
        match = match_clamps(clamps, truth, tolerance=0.25 * report.filament_diameter,
                             circumference=report.circumference)
        print(f"against {args.truth} ({len(truth)} clamps, tolerance 0.25 d_f): {match.summary()}")
    if args.debug_png:
        from brush_sim.vision.debug import overlay_image, write_png

        t_scan = truth
        if truth is not None and frame == "body":
            t_scan = Clamps(u=truth.u, v=truth.v - report.axial_offset, radius=truth.radius,
                            metric=truth.metric)
        write_png(args.debug_png, overlay_image(report, truth=t_scan, match=match))
        print(f"wrote {args.debug_png}")
    return 0
