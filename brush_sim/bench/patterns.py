"""`brush-sim bench patterns`: every pattern model on the reference tool, with statistics and plots.

For the scene's round brush (default the seed-1 tool: 4094 filaments of 1.1 mm
on a 314.16 mm x 20 mm mantle) it prints, per model and parameter set: the
density, area fraction, mean / 5th-percentile / minimum NN distance, the
fraction of filaments with a near-touching neighbour (surface gap below
0.1 d_f) and with an overlapping one (centre distance below d_f), and the
generation wall and CPU time (medians of ``--repeat`` runs). A second table gives the
largest minimum distance each hard-core model reached at this count (a
bisection over min_distance with one seed). Figures go to ``docs/img/``.
"""

from __future__ import annotations

import math
import statistics
import time
from pathlib import Path

NAME = "patterns"
HELP = "pattern models on the reference tool: density, NN distances, near-touching pairs, time; plots"


def add_arguments(p) -> None:
    p.add_argument("--scene", default="seed1_round_brush", help="scene with a round brush (default seed 1)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="scene override (repeatable)")
    p.add_argument("--seed", type=int, default=0, help="seed of every pattern")
    p.add_argument("--repeat", type=int, default=3, help="runs per model for the time (median)")
    p.add_argument("--img-dir", default="docs/img", help="where the figures go")
    p.add_argument("--no-reach", action="store_true", help="skip the reachable-min-distance bisection")
    p.add_argument("--measured", default=None, metavar="CSV",
                   help="a measured clamp CSV of this tool: adds its row and fits every model to it")


def _cases(df: float) -> list[tuple[str, str, dict]]:
    """(label, model, params) of the table; lengths in metres."""
    return [
        ("square", "square", {}),
        ("hexagonal", "hexagonal", {}),
        ("hexagonal, noise 0.15 mm, min d_f", "hexagonal", {"noise": 0.15e-3, "min_distance": df}),
        ("random (RSA), default min distance", "random", {"filament_diameter": df}),
        ("random (RSA), min 1.00 mm", "random", {"min_distance": 1.0e-3}),
        ("poisson (Bridson), default radius", "poisson", {}),
        ("poisson (Bridson), r 1.00 mm", "poisson", {"min_distance": 1.0e-3}),
    ]


def _reach(model: str, count: int, c: float, w: float, seed: int, lo: float, hi: float,
           steps: int = 7) -> float:
    """Largest min_distance [m] in [lo, hi] that still gives ``count`` points (bisection)."""
    from brush_sim.errors import UserError
    from brush_sim.tool.patterns import generate

    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        try:
            generate(model, count=count, circumference=c, width=w, seed=seed, min_distance=mid)
        except UserError:
            hi = mid
        else:
            lo = mid
    return lo


def _measured_section(args, kept: dict, rows: list, c: float, w: float, df: float) -> str:
    """Row of the measured pattern (appended to ``rows``) and a table of every model fitted to it."""
    from brush_sim.bench._results import markdown_table
    from brush_sim.tool import stats
    from brush_sim.tool.patterns import generate
    from brush_sim.tool.plots import plot_patterns

    t0, c0 = time.perf_counter(), time.process_time()
    target = generate("measured", count=None, circumference=c, width=w, file=args.measured)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    s = stats.summarize(target, circumference=c, width=w, filament_diameter=df)
    rows.append([f"measured ({args.measured})", s.count, s.density * 1e-6, s.area_fraction, s.nn_mean * 1e3,
                 s.nn_p05 * 1e3, s.nn_min * 1e3, s.near_touching_fraction, s.overlapping_fraction, wall, cpu])
    fit_rows, fitted = [], {"measured": target}
    for model in ("square", "hexagonal", "random", "poisson"):
        t0 = time.perf_counter()
        res = stats.fit(model, target, circumference=c, width=w, seed=args.seed)
        name, value = next(iter(res.params.items()))
        fitted[model] = generate(model, count=len(target), circumference=c, width=w, seed=args.seed, **res.params)
        g = stats.compare(target, fitted[model], circumference=c, width=w)
        fit_rows.append([model, f"{name} = {value * 1e3:.4f} mm" if isinstance(value, float) else f"{name} = {value}",
                         res.objective, res.ks_nn, g.g_rms_difference, time.perf_counter() - t0])
    kept.update({f"fit {k}": v for k, v in fitted.items() if k != "measured"})
    plot_patterns(Path(args.img_dir) / "pattern_fits.png", fitted, circumference=c, width=w,
                  filament_diameter=df, u_window=0.05, title=f"Models fitted to {args.measured}", dpi=75)
    return (f"Models fitted to the measured pattern (count {len(target)}; W1 = Wasserstein-1 distance of "
            "NN distances over the measured mean NN distance):\n\n"
            + markdown_table(["model", "fitted parameter", "W1(NN)/mean NN", "KS(NN)", "g(r) RMS difference",
                              "fit time [s]"], fit_rows))


def _command(args) -> str:
    parts = ["brush-sim bench patterns", f"--scene {args.scene}", f"--seed {args.seed}", f"--repeat {args.repeat}"]
    parts += [f"--set {o}" for o in args.overrides]
    parts += ["--no-reach"] if args.no_reach else []
    parts += [f"--measured {args.measured}"] if args.measured else []
    return " ".join(parts)


def run(args) -> int:
    from tqdm import tqdm

    from brush_sim.bench._results import append_section, markdown_table
    from brush_sim.errors import UserError
    from brush_sim.scene import load_scene
    from brush_sim.tool import stats
    from brush_sim.tool.clamps import mantle_size
    from brush_sim.tool.patterns import RSA_JAMMING_COVERAGE, generate, max_min_distance
    from brush_sim.tool.plots import plot_patterns

    if args.repeat < 1:  # the recorded command must say how many runs the medians are of
        raise UserError(f"--repeat {args.repeat}: expected >= 1 runs per model")
    tool = load_scene(args.scene, overrides=args.overrides).tool
    if tool.kind != "round":
        raise UserError(f"bench patterns needs a round brush; {args.scene} has tool.kind = {tool.kind!r}")
    c, w = mantle_size(tool)
    n, df = tool.filament_count, tool.filament_diameter
    rows, kept = [], {}
    for label, model, params in tqdm(_cases(df), desc="patterns", unit="model"):
        times, cpu, uv = [], [], None
        for _ in range(args.repeat):
            t0, c0 = time.perf_counter(), time.process_time()
            uv = generate(model, count=n, circumference=c, width=w, seed=args.seed, **params)
            times.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
        s = stats.summarize(uv, circumference=c, width=w, filament_diameter=df)
        rows.append([label, s.count, s.density * 1e-6, s.area_fraction, s.nn_mean * 1e3, s.nn_p05 * 1e3,
                     s.nn_min * 1e3, s.near_touching_fraction, s.overlapping_fraction, statistics.median(times),
                     statistics.median(cpu)])
        kept[label] = uv
    header = ["model", "N", "density [1/mm^2]", "area fraction", "NN mean [mm]", "NN p05 [mm]",
              "NN min [mm]", "near-touching (gap < 0.1 d_f)", "overlapping (< d_f)", "wall time [s]",
              "CPU time [s]"]
    d_jam = max_min_distance(n, c * w)
    sq_cols = len({round(u, 12) for u in kept["square"][:, 0]})
    sq_rows = len({round(v, 12) for v in kept["square"][:, 1]})
    hex_nn = stats.nn_distances(kept["hexagonal"], circumference=c)
    notes = [
        f"Tool: {n} filaments of d_f = {df * 1e3:.3g} mm on a {c * 1e3:.2f} mm x {w * 1e3:.2f} mm mantle "
        f"(hub radius {tool.hub_radius * 1e3:.2f} mm), filament area fraction "
        f"{n * math.pi * df * df / 4 / (c * w):.3f}; seed {args.seed}.",
        f"Square grid: {sq_cols} columns x {sq_rows} rows ({sq_cols * sq_rows - n} sites dropped, spread "
        f"evenly), pitch {c / sq_cols * 1e3:.4f} mm around x {w / sq_rows * 1e3:.4f} mm axially.",
        f"Hexagonal grid: nearest-site distance {hex_nn.min() * 1e3:.4f} mm.",
        f"RSA jamming (coverage {RSA_JAMMING_COVERAGE}) at this count: min distance "
        f"{d_jam * 1e3:.4f} mm in the infinite-plane limit (d_f = {df * 1e3:.3g} mm is out of reach).",
    ]
    if not args.no_reach:
        reach_rows = []
        for model in tqdm(("random", "poisson"), desc="reach", unit="model"):
            t0 = time.perf_counter()
            r = _reach(model, n, c, w, args.seed, 0.9 * d_jam, 1.1 * d_jam)
            reach_rows.append([model, r * 1e3, r / df, r / d_jam, time.perf_counter() - t0])
        notes.append("Largest min_distance reached at this count (bisection, 7 steps over "
                     f"[0.9, 1.1] x {d_jam * 1e3:.4f} mm, seed {args.seed}):\n\n"
                     + markdown_table(["model", "min distance [mm]", "/ d_f", "/ RSA jamming limit",
                                       "bisection time [s]"], reach_rows))
    if args.measured:
        notes.append(_measured_section(args, kept, rows, c, w, df))
    img = Path(args.img_dir)
    fig_all = plot_patterns(img / "pattern_models.png",
                            {k: kept[k] for k in ("square", "hexagonal, noise 0.15 mm, min d_f",
                                                  "random (RSA), min 1.00 mm", "poisson (Bridson), default radius")},
                            circumference=c, width=w, filament_diameter=df, u_window=0.05,
                            title=f"Pattern models on the reference tool ({n} x {df * 1e3:.3g} mm)", dpi=75)
    fig_rand = plot_patterns(img / "pattern_random_models.png",
                             {k: kept[k] for k in ("hexagonal", "random (RSA), default min distance",
                                                   "poisson (Bridson), r 1.00 mm")},
                             circumference=c, width=w, filament_diameter=df, u_window=0.05,
                             title="Lattice against hard-core random patterns", dpi=75)
    table = markdown_table(header, rows)
    figs = [fig_all, fig_rand] + ([img / "pattern_fits.png"] if args.measured else [])
    body = table + "\n\n" + "\n\n".join(notes) + "\n\nFigures: " + ", ".join(f"`{f}`" for f in figs) + "."
    print(body)
    path = append_section("Filament pattern models on the reference tool", body,
                          command=_command(args), path=args.results)
    print(f"\nappended to {path}")
    return 0
