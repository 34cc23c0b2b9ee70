"""`brush-sim pattern MODEL|compare|fit`: make, compare and fit filament clamp patterns.

- ``brush-sim pattern MODEL --scene SCENE.yaml [--param k=v ...] --out pattern.csv [--plot p.png]``
  generates a pattern for the scene's round brush (hub radius, width, filament
  count and diameter, ``tool.pattern.seed``/``params``) and prints its statistics;
- ``brush-sim pattern compare A.csv B.csv [--scene S | --circumference C --width W] [--plot out.png]``
  prints both patterns' statistics and their differences (KS of NN distances, g(r));
- ``brush-sim pattern fit MEASURED.csv --scene S [--models ...]`` fits each model's free
  parameter to a measured pattern.
"""

from __future__ import annotations

import math
import time

from brush_sim.errors import UserError

MODELS = ("square", "hexagonal", "random", "poisson", "measured")


def register(sub) -> None:
    p = sub.add_parser("pattern", help="generate, compare or fit filament clamp patterns (CSV, statistics, plots)")
    psub = p.add_subparsers(dest="pattern_cmd", metavar="MODEL|compare|fit")
    for model in MODELS:
        what = ("load a measured clamp CSV (tool.pattern.file or --param file=...) onto" if model == "measured"
                else f"generate a {model} pattern for")
        g = psub.add_parser(model, help=f"{what} the scene's round brush")
        _scene_args(g)
        g.add_argument("--param", action="append", default=[], metavar="KEY=VALUE",
                       help="model parameter [SI], e.g. --param min_distance=0.001 (repeatable; "
                            "overrides tool.pattern.params)")
        g.add_argument("--seed", type=_seed, default=None, help="random seed (default tool.pattern.seed)")
        g.add_argument("--out", required=True, help="output CSV (u_m,v_m,radius_m,metric)")
        g.add_argument("--plot", default=None, help="also write a PNG of the pattern and its statistics")
        g.set_defaults(func=run_generate, model=model)
    c = psub.add_parser("compare", help="statistics of two pattern CSVs and their differences")
    c.add_argument("a", help="pattern CSV A")
    c.add_argument("b", help="pattern CSV B")
    _mantle_args(c)
    c.add_argument("--plot", default=None, help="PNG with both patterns and NN-distance distributions")
    c.set_defaults(func=run_compare)
    f = psub.add_parser("fit", help="fit each model's free parameter to a measured pattern CSV")
    f.add_argument("measured", help="pattern CSV (u_m,v_m,radius_m,metric)")
    _mantle_args(f)
    f.add_argument("--models", default="square,hexagonal,random,poisson",
                   help="comma-separated models to fit (default all but measured)")
    f.add_argument("--seed", type=_seed, default=0, help="seed of the fitted models' patterns")
    f.add_argument("--plot", default=None, help="PNG comparing the measured and the fitted patterns")
    f.set_defaults(func=run_fit)
    p.set_defaults(func=lambda args: p.print_help() or 2)


def _seed(text: str) -> int:
    """argparse type: a random seed, an integer >= 0 (numpy's generators refuse negatives)."""
    import argparse

    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {value}")
    return value


def _scene_args(p) -> None:
    p.add_argument("--scene", default="seed1_round_brush",
                   help="scene file or packaged scene name (default seed1_round_brush)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scene key, e.g. --set tool.filament_count=1000 (repeatable)")


def _mantle_args(p) -> None:
    _scene_args(p)
    p.add_argument("--circumference", type=float, default=None, help="mantle circumference [m] (instead of the scene)")
    p.add_argument("--width", type=float, default=None, help="mantle width [m] (instead of the scene)")
    p.add_argument("--filament-diameter", type=float, default=None, help="filament diameter [m] (instead of the scene)")


def _parse_params(items: list[str]) -> dict:
    import yaml

    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise UserError(f"--param {item!r}: expected KEY=VALUE, e.g. min_distance=0.001")
        out[key.strip()] = _value(value.strip(), yaml)
    return out


def _value(text: str, yaml):
    """A --param value: int, else float (also '1e-3', which YAML 1.1 keeps a string), else YAML."""
    for conv in (int, float):
        try:
            return conv(text)
        except ValueError:
            pass
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError:
        return text


def _round_tool(args):
    from brush_sim.scene import load_scene

    scene = load_scene(args.scene, overrides=args.overrides)
    if scene.tool.kind != "round":
        raise UserError(f"{args.scene}: tool.kind = {scene.tool.kind!r}; patterns are for round brushes "
                        f"(a cup brush's rods are given by tool.circles)")
    return scene.tool


def _mantle(args) -> tuple[float, float, float | None]:
    if args.circumference is not None or args.width is not None:
        if args.circumference is None or args.width is None:
            raise UserError("give both --circumference and --width [m], or neither (then the scene's)")
        return args.circumference, args.width, args.filament_diameter
    from brush_sim.tool.clamps import mantle_size

    tool = _round_tool(args)
    c, w = mantle_size(tool)
    df = args.filament_diameter if args.filament_diameter is not None else tool.filament_diameter
    return c, w, df


def _stats_table(named: dict, c: float, w: float, df: float | None, extra: dict | None = None) -> str:
    from brush_sim.bench._results import markdown_table
    from brush_sim.tool import stats

    header = ["pattern", "N", "density [1/mm^2]", "area fraction", "NN mean [mm]", "NN p05 [mm]",
              "NN min [mm]", "near-touching", "overlapping"] + list((extra or {}).keys())
    rows = []
    for k, (label, uv) in enumerate(named.items()):
        s = stats.summarize(uv, circumference=c, width=w, filament_diameter=df)
        rows.append([label, s.count, s.density * 1e-6, s.area_fraction, s.nn_mean * 1e3, s.nn_p05 * 1e3,
                     s.nn_min * 1e3, s.near_touching_fraction, s.overlapping_fraction]
                    + [v[k] for v in (extra or {}).values()])
    return markdown_table(header, rows)


def run_generate(args) -> int:
    from brush_sim.tool.clamps import mantle_size, scene_pattern
    from brush_sim.tool.patterns import write_pattern_csv

    tool = _round_tool(args)
    params = _parse_params(args.param)
    c, w = mantle_size(tool)
    t0 = time.perf_counter()
    from pathlib import Path

    base_dir = Path(args.scene).parent if Path(args.scene).exists() else None  # relative tool.pattern.file
    uv = scene_pattern(tool, model=args.model, params=params, seed=args.seed, base_dir=base_dir)
    elapsed = time.perf_counter() - t0
    shown = dict(tool.pattern.params)
    shown.update(params)
    if args.model == "measured":  # keep the file's radii and metrics
        from brush_sim.tool.clamps import resolve_file
        from brush_sim.tool.patterns import read_pattern_csv

        f = read_pattern_csv(resolve_file(str(shown.get("file") or tool.pattern.file), base_dir))
        write_pattern_csv(args.out, uv, radius=f.radius, metric=f.metric)
        if len(uv) != tool.filament_count:
            print(f"note: the file has {len(uv)} clamps, the scene's tool.filament_count is {tool.filament_count}")
    else:
        write_pattern_csv(args.out, uv, radius=0.5 * tool.filament_diameter)
    print(f"{args.model} pattern: {len(uv)} clamps on a {c * 1e3:.2f} mm x {w * 1e3:.2f} mm mantle "
          f"(hub radius {tool.hub_radius * 1e3:.2f} mm), seed {tool.pattern.seed if args.seed is None else args.seed}, "
          f"params {shown or '{}'}, generated in {elapsed:.3f} s")
    print(_stats_table({args.model: uv}, c, w, tool.filament_diameter))
    print(f"wrote {args.out}")
    if args.plot:
        from brush_sim.tool.plots import plot_patterns

        plot_patterns(args.plot, {args.model: uv}, circumference=c, width=w,
                      filament_diameter=tool.filament_diameter, title=f"{args.model} pattern")
        print(f"wrote {args.plot}")
    return 0


def _load_csv(path: str, c: float, w: float):
    from brush_sim.tool.patterns import generate

    return generate("measured", count=None, circumference=c, width=w, file=path)


def run_compare(args) -> int:
    from brush_sim.tool import stats

    c, w, df = _mantle(args)
    a, b = _load_csv(args.a, c, w), _load_csv(args.b, c, w)
    cmp = stats.compare(a, b, circumference=c, width=w)
    print(_stats_table({f"A: {args.a}": a, f"B: {args.b}": b}, c, w, df))
    print()
    print(f"density ratio B/A          {cmp.density_ratio:.4f}")
    print(f"KS distance of NN distances {cmp.ks_nn:.4f}")
    print(f"g(r) difference, RMS        {cmp.g_rms_difference:.4f} (max {cmp.g_max_difference:.4f}) "
          f"over r <= {cmp.g_r[-1] * 1e3 + 0.5 * (cmp.g_r[1] - cmp.g_r[0]) * 1e3:.3f} mm")
    if args.plot:
        from brush_sim.tool.plots import plot_patterns

        plot_patterns(args.plot, {"A": a, "B": b}, circumference=c, width=w, filament_diameter=df,
                      title=f"A = {args.a}, B = {args.b}; KS(NN) = {cmp.ks_nn:.3f}")
        print(f"wrote {args.plot}")
    return 0


def run_fit(args) -> int:
    from brush_sim.bench._results import markdown_table
    from brush_sim.tool import stats
    from brush_sim.tool.patterns import generate

    c, w, df = _mantle(args)
    target = _load_csv(args.measured, c, w)
    models = [m.strip() for m in args.models.split(",") if m.strip()]
    rows, fitted = [], {"measured": target}
    for model in models:
        t0 = time.perf_counter()
        res = stats.fit(model, target, circumference=c, width=w, seed=args.seed)
        name, value = next(iter(res.params.items()))
        shown = f"{name}={value * 1e3:.4f} mm" if isinstance(value, float) else f"{name}={value}"
        rows.append([model, shown, res.objective, res.ks_nn, res.evaluations, time.perf_counter() - t0])
        fitted[model] = generate(model, count=len(target), circumference=c, width=w, seed=args.seed, **res.params)
    print(f"fit to {args.measured}: {len(target)} clamps on {c * 1e3:.2f} mm x {w * 1e3:.2f} mm")
    print(markdown_table(["model", "parameter", "W1(NN)/mean NN", "KS(NN)", "evaluations", "time [s]"], rows))
    if args.plot:
        from brush_sim.tool.plots import plot_patterns

        plot_patterns(args.plot, fitted, circumference=c, width=w, filament_diameter=df,
                      title=f"fits to {args.measured}")
        print(f"wrote {args.plot}")
    return 0 if all(math.isfinite(r[2]) for r in rows) else 1
