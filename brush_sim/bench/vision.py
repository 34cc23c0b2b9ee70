"""`brush-sim bench vision`: clamp detection on synthetic LLTS scans against independent truth.

For each preset at d_f 1.1 and 0.6 mm a two-half patch of the seed-1 body is
rendered at the sensor's resolution (5 um axial, 10.47 um tangential, 16 mm
lines) and detected with every method; then a full mantle (two halves of one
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

TARGETS = {("paper", 1.1): (0.995, 0.995), ("thin", 0.6): (0.99, 0.98)}


def add_arguments(parser) -> None:
    parser.add_argument("--presets", default="easy,paper,thin,hard")
    parser.add_argument("--diameters", default="1.1,0.6", help="d_f values [mm]")
    parser.add_argument("--methods", default="phase,opencv,opencv-gradient")
    parser.add_argument("--arc", type=float, default=0.06, help="patch arc at d_f 1.1 mm [m] (scaled with d_f)")
    parser.add_argument("--full-methods", default="phase,opencv-gradient",
                        help="methods run on the full mantle ('' skips it)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--workdir", default=None, help="where scans are written (default a temp dir)")
    parser.add_argument("--no-write", action="store_true", help="do not append to the results file")
    parser.add_argument("--plot", default=None, metavar="PNG", help="also plot P and R per scan and method")


def _hwm_mb() -> float:
    """Peak resident memory of this process [MB] (VmHWM; ru_maxrss would carry the parent's over fork)."""
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    return float("nan")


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
    from brush_sim.vision.synth import random_pattern, reference_count, render_scans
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
                             min_distance=d_f, seed=seed, margin=0.55 * d_f)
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
    return paths, truth, geom, t_render, shape


def _evaluate(out_csv: str, truth, geom, d_f: float, arc: float | None):
    from brush_sim.vision.evaluate import match_clamps
    from brush_sim.vision.io import load_clamps

    det = load_clamps(out_csv)
    if arc is None:
        return match_clamps(det, truth, tolerance=0.25 * d_f, circumference=geom.circumference)
    du = geom.u_start_right - geom.u_start_left
    roi = (max(0.0, du) + d_f, min(arc, du + arc) - d_f)
    return match_clamps(det, truth, tolerance=0.25 * d_f, roi_u=roi)


def run(args) -> int:
    import numpy as np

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
        cases.append(("paper", 1.1, None))
    try:
        for preset, d_mm, arc in cases:
            d_f = d_mm * 1e-3
            paths, truth, geom, t_render, shape = _render(preset, d_f, arc, args.seed, work)
            label = f"{preset} (full mantle)" if arc is None else preset
            print(f"{label} d_f {d_mm} mm: {shape[0]} x {shape[1]} px per half, "
                  f"{len(truth)} true clamps, rendered in {t_render:.1f} s", flush=True)
            for method in (full_methods if arc is None else methods):
                out = str(work / f"det_{preset}_{d_mm}_{method}_{'full' if arc is None else 'patch'}.csv")
                res = _run_child({"scans": paths, "d_f": d_f, "method": method, "out": out,
                                  "full": arc is None})
                m = _evaluate(out, truth, geom, d_f, arc)
                target = TARGETS.get((preset, d_mm)) if arc is not None else TARGETS.get(("paper", 1.1))
                ok = ("" if target is None else
                      ("yes" if m.precision >= target[0] and m.recall >= target[1] else "no"))
                if arc is None:
                    ok += ("" if not ok else ", ") + ("time/mem ok" if res["detect_s"] <= 10
                                                      and res["peak_rss_mb"] <= 4096 else "time/mem over")
                rows.append([label, d_mm, method, m.true_positives + m.false_negatives,
                             f"{m.precision:.2%}", f"{m.recall:.2%}", round(m.center_rms * 1e6, 1),
                             round(float(np.median(m.center_errors)) * 1e6, 1) if len(m.center_errors) else "-",
                             round(res["load_s"], 2), round(res["detect_s"], 2), round(res["cpu_s"], 2),
                             round(res["peak_rss_mb"]), ok])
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
    header = ["scan", "d_f [mm]", "method", "true clamps", "P", "R", "center RMS [um]", "median [um]",
              "load [s]", "detect [s]", "detect CPU [s]", "peak RSS [MB]", "target met"]
    table = markdown_table(header, rows)
    print(table)
    body = (table + "\n\nPatches: two 16 mm half scans of the seed-1 body (R 50 mm, 20 mm wide) at "
            "5 x 10.47 um, arc " + f"{args.arc*1e3:.0f} mm x d_f/1.1 mm" + ", counted inside the common arc "
            "minus 1 d_f at each end. Full mantle: paper preset, 4094 clamps, two halves of "
            "one revolution + 1 %. Detection in a fresh process per row (peak RSS includes the "
            "interpreter, libraries and both loaded scans; detect time excludes loading; detect CPU is "
            "the process's CPU time over both threads, which other processes' load does not inflate). "
            "Tolerance 0.25 d_f, one-to-one matching. Other processes were using the same 2 cores.")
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
