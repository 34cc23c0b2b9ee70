"""`brush-sim bench vision`: clamp detection on synthetic LLTS scans against independent truth.

For each preset (docs/vision.md, "Synthetic scans") at d_f 1.1, 0.8 and 0.6 mm a
two-half patch of the seed-1 body is rendered at the sensor's resolution (5 um
axial, 10.47 um tangential, 16 mm lines) and detected with every method (the
seed's pipeline as the baseline row); then a full mantle (two halves of one
revolution + 1 %, ~31,000 x 3,200 px each, 4094 clamps). Every detection runs
in a fresh process that loads the .npz files itself, so the time (load and
detect, reported apart) and the peak resident memory are those of a user's
`brush-sim detect` run. P / R count clamps inside the arc both halves
cover, minus one d_f at its ends (a patch's cut edge); the full mantle counts all.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

NAME = "vision"
HELP = "clamp detection P/R, center error, time and memory on synthetic LLTS scans"

GOAL = (0.99, 0.98)  # P, R on every preset and diameter (issue 14)
FULL_BUDGET = (10.0, 4096.0)  # full mantle: detect [s], peak RSS [MB] on 2 cores
DEFAULT_PRESETS = "paper,lowrelief,trend,touching,damaged,real"


def add_arguments(parser) -> None:
    parser.add_argument("--presets", default=DEFAULT_PRESETS)
    parser.add_argument("--diameters", default="1.1,0.8,0.6", help="d_f values [mm]")
    parser.add_argument("--methods", default="seed,phase,relief")
    parser.add_argument("--arc", type=float, default=0.06, help="patch arc at d_f 1.1 mm [m] (scaled with d_f)")
    parser.add_argument("--full-preset", default="paper", help="preset of the full mantle")
    parser.add_argument("--full-methods", default="relief,phase",
                        help="methods run on the full mantle ('' skips it)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--workdir", default=None, help="where scans are written (default a temp dir)")
    parser.add_argument("--no-write", action="store_true", help="do not append to the results file")
    parser.add_argument("--plot", default=None, metavar="PNG", help="also plot P and R per scan and method")
    parser.add_argument("--wobble", action="store_true",
                        help="only the response of the quality report's wobble estimate to rendered wobble")
    parser.add_argument("--noise-floor", action="store_true",
                        help="only the noise floor of the low clamps' matched contrast on clamp-free renders "
                             "of each preset and the best recall it leaves at P 99 %%")


def _hwm_mb() -> float:
    """Peak resident memory of this process [MB] (VmHWM; ru_maxrss would carry the parent's over fork)."""
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    return float("nan")


def _load_average() -> float | str:
    """The 1-minute load average of the machine (Linux), or '-'."""
    try:
        with open("/proc/loadavg") as fh:
            return round(float(fh.read().split()[0]), 2)
    except (OSError, ValueError, IndexError):
        return "-"


def _child(spec: dict) -> dict:
    """Runs in a fresh process: load the scans, detect, save clamps; report times and peak RSS."""
    import warnings

    t0 = time.perf_counter()
    from brush_sim.vision.io import load_scan, save_clamps
    from brush_sim.vision.pipeline import DetectConfig, detect_clamps
    t_import = time.perf_counter() - t0
    rss0 = _hwm_mb()
    t0 = time.perf_counter()
    scans = [load_scan(p) for p in spec["scans"]]
    t_load = time.perf_counter() - t0
    cfg = DetectConfig(filament_diameter=spec["d_f"], method=spec["method"],
                       expect_full_revolution=spec["full"])
    t0, c0 = time.perf_counter(), time.process_time()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        rep = detect_clamps(scans, cfg)
    t_detect, cpu_detect = time.perf_counter() - t0, time.process_time() - c0
    save_clamps(spec["out"], rep.clamps)
    st = rep.stitch
    return {"import_s": t_import, "load_s": t_load, "detect_s": t_detect, "cpu_s": cpu_detect,
            "peak_rss_mb": _hwm_mb(), "rss_after_import_mb": rss0, "count": len(rep.clamps),
            "stitch_du": st.offset_u if st else None, "stitch_dv": st.offset_v if st else None,
            "warnings": [str(w.message) for w in caught][:5],
            "circumference": rep.circumference}


def _run_child(spec: dict) -> dict:
    proc = subprocess.run([sys.executable, "-m", "brush_sim.bench.vision", json.dumps(spec)],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"detection child failed:\n{proc.stderr[-2000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _render(preset: str, d_f: float, arc: float | None, seed: int, work: Path):
    """Render both halves to work/*.npz; returns (paths, truth, geometry, seconds)."""
    from dataclasses import replace

    from brush_sim.vision.io import save_scan
    from brush_sim.vision.synth import (clamp_properties, random_pattern, reference_count,
                                        render_scans, truth_in_frame)
    from brush_sim.vision.synth_presets import get_preset, reference_geometry

    pre = replace(get_preset(preset), filament_diameter=d_f)
    if arc is None:
        geom = reference_geometry(u_start_left=0.0, u_start_right=0.0137)
        length = geom.circumference
    else:
        geom = reference_geometry(arc_length=arc, u_start_left=0.002, u_start_right=0.0031)
        length = arc + 0.01
    count = 4094 if arc is None and abs(d_f - 1.1e-3) < 1e-9 else reference_count(
        filament_diameter=d_f, circumference=length, width=geom.width)
    t0 = time.perf_counter()
    pattern = random_pattern(count=count, circumference=length, width=geom.width,
                             min_distance=pre.min_spacing_rel * d_f, seed=seed, margin=0.55 * d_f)
    scans, truth = render_scans(pattern, pre, geom, seed=seed, filament_diameter=d_f,
                                progress=arc is None)
    t_render = time.perf_counter() - t0
    paths = []
    for half, scan in zip(("left", "right"), scans):
        p = work / f"{preset}_{d_f*1e3:.1f}_{'full' if arc is None else 'patch'}_{half}.npz"
        save_scan(p, scan)
        paths.append(str(p))
    shape = scans[0].shape
    del scans
    # each true clamp's relief (top above the epoxy at its center) [m], in truth's order
    props = clamp_properties(pattern, pre, seed=seed, filament_diameter=d_f)
    relief = truth_in_frame({**props, "radius": props["height"]}, geom, half="left",
                            halves=("left", "right")).radius
    return paths, truth, geom, t_render, shape, relief


RELIEF_BINS = ((0.0, 10e-6), (10e-6, 30e-6), (30e-6, float("inf")))  # m


def _evaluate(out_csv: str, truth, geom, d_f: float, arc: float | None, relief):
    """Match against truth; also the recall of the clamps in each RELIEF_BINS range (None if none)."""
    import numpy as np

    from brush_sim.vision.evaluate import match_clamps
    from brush_sim.vision.io import load_clamps

    det = load_clamps(out_csv)
    if arc is None:
        m = match_clamps(det, truth, tolerance=0.25 * d_f, circumference=geom.circumference)
        counted = np.ones(len(truth), bool)
    else:
        du = geom.u_start_right - geom.u_start_left
        roi = (max(0.0, du) + d_f, min(arc, du + arc) - d_f)
        m = match_clamps(det, truth, tolerance=0.25 * d_f, roi_u=roi)
        counted = (truth.u >= roi[0]) & (truth.u <= roi[1])
    found = np.zeros(len(truth), bool)
    found[m.pairs[:, 1]] = True
    by_relief = []
    for lo, hi in RELIEF_BINS:
        sel = counted & (relief >= lo) & (relief < hi)
        by_relief.append(float(found[sel].mean()) if sel.any() else None)
    return m, by_relief


WOBBLES = (0.0, 0.05, 0.15, 0.30)


def _wobble_response(args) -> int:
    """Quality report's wobble estimate against the rendered speed wobble (paper preset, 40 mm patch)."""
    import warnings
    from dataclasses import replace

    from brush_sim.bench._results import append_section, markdown_table
    from brush_sim.vision.pipeline import DetectConfig, detect_clamps
    from brush_sim.vision.quality import quality_report
    from brush_sim.vision.synth import random_pattern, reference_count, render_scans
    from brush_sim.vision.synth_presets import ScanGeometry, get_preset

    d_f = 1.1e-3
    geom = ScanGeometry(width=0.016, line_length=0.016, left_offset=0.0, u_start_left=0.001,
                        arc_length=0.04)
    n = reference_count(filament_diameter=d_f, circumference=0.044, width=geom.width)
    pat = random_pattern(count=n, circumference=0.044, width=geom.width, min_distance=d_f,
                         seed=args.seed, margin=0.55 * d_f)
    rows = []
    for wob in WOBBLES:
        pre = replace(get_preset("paper"), speed_wobble=wob)
        # rendered profile spacing: three sines of relative amplitude wob / 3 -> RMS wob / sqrt(6)
        scans, _ = render_scans(pat, pre, geom, halves=("left",), seed=args.seed)
        row = [f"{wob:.0%}", f"{wob / 6 ** 0.5:.1%}"]
        for method in ("phase", "relief"):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                rep = detect_clamps(scans, DetectConfig(filament_diameter=d_f, method=method,
                                                        expect_full_revolution=False))
            est = quality_report(rep)["halves"][0]["wobble_estimate"]
            row.append("-" if est is None else f"{est:.1%}")
        rows.append(row)
        print(row, flush=True)
    table = markdown_table(["rendered speed_wobble", "its RMS speed change", "estimate (phase)",
                            "estimate (relief)"], rows)
    print(table)
    if not args.no_write:
        path = append_section("Vision: wobble estimate of the scan quality report", table +
                              "\n\nPaper preset, one 16 mm x 40 mm half scan at the sensor's pitch, "
                              f"seed {args.seed}.", command="brush-sim bench vision --wobble "
                              + " ".join(a for a in sys.argv[3:] if a != "--wobble"), path=args.results)
        print(f"appended to {path}")
    return 0


FLOOR_THRESHOLDS_UM = (1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 5.0, 6.0)


def _noise_floor(args) -> int:
    """How far the body's own texture limits low clamps (issue 14's goal on `lowrelief`, `real`).

    Per preset and d_f: the left half of a patch (the bench's arc) rendered without clamps
    (one clamp beyond the scanned arc), the relief detector's epoxy surface and relief, and the
    low pass's matched contrast on it (disc 0.42 d_f against the epoxy annulus 0.58-0.8 d_f,
    ``low_clamp_pass``). Its local maxima (0.5 d_f window, 1.2 d_f inside the image) are what a
    detector of low clamps would find on clamp-free epoxy. For thresholds t [um]: the maxima
    above t expected where a false low clamp could lie (the share of the patch farther than
    0.8 d_f from every clamp of the preset's pattern), against a budget of 1 % of the clamps
    (P 99 %); and the recall of an ideal matched filter that knows every position, mean of
    Phi((h - t) / sigma) over the pattern's clamp reliefs h (sigma: the contrast's lower-side
    sigma). The best recall within the budget is the ceiling on R at P 99 % that the rendered
    texture leaves at the working pixel.
    """
    import warnings
    from dataclasses import replace

    import cv2
    import numpy as np
    from scipy import ndimage
    from scipy.stats import norm

    from brush_sim.bench._results import append_section, markdown_table
    from brush_sim.vision import relief as rl
    from brush_sim.vision.pipeline import DetectConfig
    from brush_sim.vision.synth import clamp_properties, random_pattern, reference_count, render_scans
    from brush_sim.vision.synth_presets import get_preset, reference_geometry

    presets = [p for p in args.presets.split(",") if p]
    diameters = [float(d) for d in args.diameters.split(",") if d]
    rows = []
    for preset in presets:
        for d_mm in diameters:
            d_f = d_mm * 1e-3
            arc = args.arc * d_mm / 1.1
            pre = replace(get_preset(preset), filament_diameter=d_f)
            geom = reference_geometry(arc_length=arc, u_start_left=0.002, u_start_right=0.0031)
            outside = np.array([[geom.u_start_left + arc + 0.004, 0.5 * geom.width]])
            scans, _ = render_scans(outside, pre, geom, halves=("left",), seed=args.seed,
                                    filament_diameter=d_f)
            cfg = DetectConfig(filament_diameter=d_f, expect_full_revolution=False)
            rc = cfg.relief
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                work = rl.prepare_relief(scans[0].height, scans[0].pitch, d_f, rc, cfg.preprocess,
                                         expect_full=False)
            d_px = d_f / work.pixel[1]
            low = replace(rc, disc_radius_rel=rc.low_disc_rel, annulus_rel=rc.low_annulus_rel)
            c, valid = rl.disc_contrast(work.relief, (~work.nodata).astype(np.float32), d_px, low,
                                        annulus_weight=(work.epoxy & ~work.nodata).astype(np.float32))
            m = int(1.2 * d_px)
            inner = np.zeros(valid.shape, bool)
            inner[m:-m, m:-m] = True
            ok = valid & inner & ~work.nodata
            sigma = rl._negative_sigma(c, ok)
            size = max(int(round(0.5 * d_px)) | 1, 3)
            peaks = c[(c == ndimage.maximum_filter(c, size=size)) & ok]
            area = ok.sum() * work.pixel[0] * work.pixel[1]
            # the preset's pattern on this patch: its clamps' reliefs and the share of the area
            # farther than 0.8 d_f from every clamp (where the low pass may put a clamp)
            length = arc + 0.01
            n = reference_count(filament_diameter=d_f, circumference=length, width=geom.width)
            pat = random_pattern(count=n, circumference=length, width=geom.width,
                                 min_distance=pre.min_spacing_rel * d_f, seed=args.seed, margin=0.55 * d_f)
            h = clamp_properties(pat, pre, seed=args.seed, filament_diameter=d_f)["height"]
            g = 0.25 * d_f
            grid = np.ones((int(length / g), int(geom.width / g)), np.uint8)
            iu = np.clip((pat[:, 0] / g).astype(int), 0, grid.shape[0] - 1)
            iv = np.clip((pat[:, 1] / g).astype(int), 0, grid.shape[1] - 1)
            grid[iu, iv] = 0
            free = float((cv2.distanceTransform(grid, cv2.DIST_L2, 5) * g > rc.low_min_rel * d_f).mean())
            per_area = n / (length * geom.width)
            clamps = per_area * area  # clamps on the measured area
            budget = 0.01 * clamps
            best = None
            for t_um in FLOOR_THRESHOLDS_UM:
                t = t_um * 1e-6
                fp = free * float((peaks > t).sum())
                rec = float(norm.cdf((h - t) / sigma).mean())
                if fp <= budget and best is None:
                    best = (t_um, fp, rec)
                rows.append([preset, d_mm, round(sigma * 1e6, 2), t_um, round(fp, 1), round(budget, 1),
                             f"{np.mean(h < t):.1%}", f"{rec:.1%}", "yes" if fp <= budget else "no"])
            print(f"{preset} {d_mm} mm: contrast sigma {sigma*1e6:.2f} um, {peaks.size} maxima on "
                  f"{area*1e6:.0f} mm^2, free share {free:.2f}; best within budget: "
                  + (f"t {best[0]} um, ideal R {best[2]:.1%}" if best else "none"), flush=True)
    header = ["preset", "d_f [mm]", "contrast sigma [um]", "threshold [um]", "noise maxima (expected FP)",
              "FP budget (1 %)", "clamps below", "ideal R", "within budget"]
    table = markdown_table(header, rows)
    print(table)
    if not args.no_write:
        path = append_section("Vision: noise floor of the low clamps' contrast", table +
                              f"\n\nClamp-free left half of each patch (arc {args.arc*1e3:.0f} mm x d_f/1.1 mm), "
                              f"seed {args.seed}; see brush_sim.bench.vision._noise_floor.",
                              command="brush-sim bench vision " + " ".join(sys.argv[3:]), path=args.results)
        print(f"appended to {path}")
    return 0


def run(args) -> int:
    import numpy as np

    if args.wobble:
        return _wobble_response(args)
    if args.noise_floor:
        return _noise_floor(args)

    from brush_sim.bench._results import append_section, markdown_table

    presets = [p for p in args.presets.split(",") if p]
    diameters = [float(d) for d in args.diameters.split(",") if d]
    methods = [m for m in args.methods.split(",") if m]
    full_methods = [m for m in args.full_methods.split(",") if m]
    rows, notes = [], []
    tmp = tempfile.TemporaryDirectory(prefix="bench_vision_") if args.workdir is None else None
    work = Path(args.workdir or tmp.name)
    work.mkdir(parents=True, exist_ok=True)
    cases = [(p, d, args.arc * d / 1.1) for p in presets for d in diameters]
    if full_methods:
        cases.append((args.full_preset, 1.1, None))
    try:
        for preset, d_mm, arc in cases:
            d_f = d_mm * 1e-3
            paths, truth, geom, t_render, shape, relief = _render(preset, d_f, arc, args.seed, work)
            label = f"{preset} (full mantle)" if arc is None else preset
            print(f"{label} d_f {d_mm} mm: {shape[0]} x {shape[1]} px per half, "
                  f"{len(truth)} true clamps, rendered in {t_render:.1f} s", flush=True)
            for method in (full_methods if arc is None else methods):
                out = str(work / f"det_{preset}_{d_mm}_{method}_{'full' if arc is None else 'patch'}.csv")
                load_avg = _load_average()
                res = _run_child({"scans": paths, "d_f": d_f, "method": method, "out": out,
                                  "full": arc is None})
                m, by_relief = _evaluate(out, truth, geom, d_f, arc, relief)
                ok = "yes" if m.precision >= GOAL[0] and m.recall >= GOAL[1] else "no"
                if arc is None:
                    ok += ", " + ("time/mem ok" if res["detect_s"] <= FULL_BUDGET[0]
                                  and res["peak_rss_mb"] <= FULL_BUDGET[1] else "time/mem over")
                rows.append([label, d_mm, method, m.true_positives + m.false_negatives,
                             f"{m.precision:.2%}", f"{m.recall:.2%}",
                             *("-" if r is None else f"{r:.0%}" for r in by_relief),
                             round(m.center_rms * 1e6, 1),
                             round(float(np.median(m.center_errors)) * 1e6, 1) if len(m.center_errors) else "-",
                             round(res["load_s"], 2), round(res["detect_s"], 2), round(res["cpu_s"], 2),
                             round(res["peak_rss_mb"]), load_avg, ok])
                print(f"  {method}: {m.summary()}; load {res['load_s']:.2f} s, detect "
                      f"{res['detect_s']:.2f} s, peak RSS {res['peak_rss_mb']:.0f} MB", flush=True)
                for w in res["warnings"]:
                    notes.append(f"{label} {d_mm} mm {method}: {w}")
            for p in paths:
                Path(p).unlink(missing_ok=True)
    finally:
        if tmp is not None:
            tmp.cleanup()
    if args.plot:
        _plot(rows, args.plot)
        print(f"wrote {args.plot}")
    header = ["scan", "d_f [mm]", "method", "true clamps", "P", "R", "R < 10 um", "R 10-30 um",
              "R > 30 um", "center RMS [um]", "median [um]",
              "load [s]", "detect [s]", "detect CPU [s]", "peak RSS [MB]", "load avg (1 min)", "goal met"]
    table = markdown_table(header, rows)
    print(table)
    body = (table + "\n\nPatches: two 16 mm half scans of the seed-1 body (R 50 mm, 20 mm wide) at "
            "5 x 10.47 um, arc " + f"{args.arc*1e3:.0f} mm x d_f/1.1 mm" + ", counted inside the common arc "
            "minus 1 d_f at each end. Full mantle: " + args.full_preset + " preset, 4094 clamps, "
            "two halves of one revolution + 1 %. Goal: P >= 99 %, R >= 98 % on every row; full "
            "mantle detect <= 10 s and <= 4 GB. Detection in a fresh process per row (peak RSS includes the "
            "interpreter, libraries and both loaded scans; detect time excludes loading; detect CPU is "
            "the process's CPU time over both threads, which other processes' load does not inflate). "
            f"Tolerance 0.25 d_f, one-to-one matching; seed {args.seed}. R < 10 um, 10-30 um, > 30 um: "
            "recall of the clamps whose relief (top above the epoxy at the center) is in that range. "
            "Machine: vm, 2 cores, shared with other work; load avg: the 1-minute load average "
            "(/proc/loadavg) just before each detection, which inflates the wall times (detect [s]) "
            "above about 2.")
    if notes:
        body += "\n\nWarnings:\n" + "\n".join(f"- {n}" for n in sorted(set(notes))[:12])
    if not args.no_write:
        path = append_section("Vision: clamp detection on synthetic LLTS scans", body,
                              command="brush-sim bench vision " + " ".join(sys.argv[3:]),
                              path=args.results)
        print(f"appended to {path}")
    return 0


def _plot(rows: list[list], path: str) -> None:
    """Missed (100 - R) as bars and false (100 - P) as dots per scan and method, log scale [%]."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scans = list(dict.fromkeys(f"{r[0]}\n{r[1]} mm" for r in rows))
    methods = list(dict.fromkeys(r[2] for r in rows))
    fig, ax = plt.subplots(figsize=(max(6.0, 1.1 * len(scans)), 4.4))
    width = 0.8 / len(methods)
    floor = 0.03  # zero misses drawn at the floor of the log axis
    for k, m in enumerate(methods):
        xs, miss, false = [], [], []
        for r in rows:
            if r[2] == m:
                xs.append(scans.index(f"{r[0]}\n{r[1]} mm") + (k - (len(methods) - 1) / 2) * width)
                miss.append(max(100 - float(r[5].rstrip("%")), floor))
                false.append(max(100 - float(r[4].rstrip("%")), floor))
        bars = ax.bar(xs, miss, width * 0.9, label=f"{m}: missed (100 - R)")
        ax.plot(xs, false, "o", ms=4, color=bars.patches[0].get_facecolor(), markeredgecolor="k",
                label=f"{m}: false (100 - P)")
    ax.set_yscale("log")
    ax.set_ylim(floor * 0.8, 100)
    ax.set_xticks(range(len(scans)), scans, fontsize=8)
    ax.set_ylabel("% (log)")
    ax.set_title("synthetic LLTS scans: missed and false clamps (lower is better)", fontsize=9)
    ax.grid(axis="y", alpha=0.3, which="both")
    fig.legend(fontsize=7, loc="lower center", ncol=3)
    fig.tight_layout(rect=(0, 0.16, 1, 1))
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":  # child mode: python -m brush_sim.bench.vision '<json spec>'
    print(json.dumps(_child(json.loads(sys.argv[1]))))
