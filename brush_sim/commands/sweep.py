"""`brush-sim sweep SCENE.yaml --grid KEY=v1,v2,... [--grid ...] --out DIR`: a process-parameter grid.

Every combination of the grid values is one ``brush-sim run`` (its outputs in ``DIR/run_NN``),
run in a local process pool (``--jobs``, default 1). Writes ``sweep.json``, ``sweep.csv``,
``sweep.md`` (one table) and plots of ``F_n,mu`` and ``A_c`` over the grid (the seed's Figures 5
and 7: one line per value of the first grid key, the last key on the x axis).
"""

from __future__ import annotations

import itertools
import json
from pathlib import Path

__all__ = ["register", "parse_grid", "plot_sweep"]

COLUMNS = (("mean_normal_force", "F_n,mu [N]", 1.0), ("mean_tangential_force", "F_t,mu [N]", 1.0),
           ("contact_area", "A_c [mm^2]", 1e6), ("pressure_max", "p_max [mN/mm^2]", 1e-3),
           ("pressure_mean", "p_mean [mN/mm^2]", 1e-3), ("contact_frequency", "f_cp [kHz]", 1e-3),
           ("contact_slot_overflow", "slot overflow", 1), ("steps", "steps", 1), ("wall_time", "wall [s]", 1.0))


def register(sub) -> None:
    p = sub.add_parser("sweep", help="run a grid of process parameters; table and plots of F_n,mu and A_c")
    p.add_argument("scene", help="scene YAML file or packaged scene name (e.g. seed1_round_brush)")
    p.add_argument("--grid", action="append", required=True, metavar="KEY=V1,V2,...",
                   help="a scene key and its values (repeatable; all combinations run), "
                        "e.g. --grid process.infeed=1e-3,2e-3")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scene key for every run (repeatable), e.g. --set tool.filament_count=800")
    p.add_argument("--device", default="cpu", help="cpu or cuda (default cpu)")
    p.add_argument("--out", required=True, help="output directory (the runs in DIR/run_NN)")
    p.add_argument("--jobs", type=int, default=None,
                   help="parallel processes of the local pool (default: half the CPU cores on cpu, 1 on cuda)")
    p.add_argument("--sector", type=float, default=None, metavar="DEG", help="reduced tool, see brush-sim run")
    p.add_argument("--max-time", type=float, default=None, metavar="S",
                   help="stop each run after S seconds of sim time (S > 0)")
    p.add_argument("--no-plots", action="store_true", help="no per-run plots (the sweep plots are still made)")
    p.add_argument("--results", default=None, metavar="MD",
                   help="also append the table as a dated section to this results file (e.g. docs/benchmarks.md)")
    p.set_defaults(func=_sweep)


def parse_grid(items: list[str]) -> list[tuple[str, list]]:
    """``["a.b=1,2"]`` -> ``[("a.b", [1, 2])]`` (values parsed as the scene's ``--set`` values are:
    YAML scalars, ``1e-3`` a float)."""
    from brush_sim.errors import UserError
    from brush_sim.scene import parse_override

    grid = []
    for item in items:
        if "=" not in item:
            raise UserError(f"--grid {item!r}: expected KEY=V1,V2,...")
        key, vals = item.split("=", 1)
        if not key.strip():
            raise UserError(f"--grid {item!r}: empty key; expected KEY=V1,V2,...")
        values = [parse_override(f"{key}={v}")[1] for v in vals.split(",") if v.strip()]
        if not values:
            raise UserError(f"--grid {item!r}: no values")
        grid.append((key.strip(), values))
    return grid


def _one(job: dict) -> dict:
    from brush_sim.commands.run import write_outputs
    from brush_sim.dem.run import run_process
    from brush_sim.scene import load_scene

    scene = load_scene(job["scene"], overrides=job["overrides"])
    result = run_process(scene, device=job["device"], sector_deg=job["sector"], max_time=job["max_time"],
                         progress=False, base_dir=job["base_dir"])
    s = write_outputs(result, Path(job["out"]), plots=job["plots"])
    return {"point": job["point"], "summary": s}


def plot_sweep(rows: list[dict], keys: list[str], out: Path, *, prefix: str = "") -> list[Path]:
    """F_n,mu and A_c over the grid: x = last key, one line per value of the first key."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    xk = keys[-1]
    lk = keys[0] if len(keys) > 1 else None
    files = []
    for col, label, scale, fname in (("mean_normal_force", "mean normal force F_n,mu [N]", 1.0, "fn"),
                                     ("contact_area", "contact area A_c [mm^2]", 1e6, "ac")):
        fig, ax = plt.subplots(figsize=(5, 3.6))
        groups = sorted({r["point"][lk] for r in rows}) if lk else [None]
        for g in groups:
            sel = sorted((r for r in rows if lk is None or r["point"][lk] == g), key=lambda r: r["point"][xk])
            xs = [r["point"][xk] for r in sel]
            ys = [(r["summary"].get(col) or 0.0) * scale for r in sel]
            ax.plot([x * (1e3 if "infeed" in xk else 1) for x in xs], ys, "o-", label=f"{lk.split('.')[-1]} = {g}" if lk else None)
        ax.set_xlabel(f"{xk.split('.')[-1]}" + (" [mm]" if "infeed" in xk else ""))
        ax.set_ylabel(label)
        if lk:
            ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
        fig.tight_layout()
        files.append(out / f"{prefix}{fname}.png")
        fig.savefig(files[-1], dpi=120)
        plt.close(fig)
    return files


def _sweep(args) -> int:
    from concurrent.futures import ProcessPoolExecutor
    import multiprocessing as mp

    from brush_sim.bench._results import markdown_table
    from brush_sim.dem.model import warp_device
    from brush_sim.dem.run import check_max_time, sector_plan
    from brush_sim.errors import UserError
    from brush_sim.outputs import output_dir
    from brush_sim.scene import load_scene

    grid = parse_grid(args.grid)
    keys = [k for k, _ in grid]
    check_max_time(args.max_time)
    if args.jobs is not None and args.jobs < 1:
        raise UserError(f"--jobs {args.jobs}: expected at least 1")
    base = str(Path(args.scene).parent) if Path(args.scene).exists() else None
    jobs = []
    for n, values in enumerate(itertools.product(*[v for _, v in grid])):
        point = dict(zip(keys, values))
        overrides = list(args.overrides) + [f"{k}={v}" for k, v in point.items()]
        # every grid point is validated before anything is made or started: a bad key or value
        # fails at once with the scene's message, not in a worker after the earlier runs
        scene = load_scene(args.scene, overrides=overrides)
        if args.sector:
            sector_plan(scene, args.sector)
        jobs.append({"scene": args.scene, "overrides": overrides,
                     "device": args.device, "sector": args.sector, "max_time": args.max_time, "base_dir": base,
                     "out": str(Path(args.out) / f"run_{n:02d}"), "plots": not args.no_plots, "point": point})
    warp_device(args.device)
    out = output_dir(args.out)
    from tqdm import tqdm

    rows = []
    if args.jobs is None:
        import os

        args.jobs = 1 if str(args.device).startswith("cuda") else max(1, (os.cpu_count() or 2) // 2)
    if args.jobs > 1 and len(jobs) > 1:
        with ProcessPoolExecutor(max_workers=args.jobs, mp_context=mp.get_context("spawn")) as pool:
            for r in tqdm(pool.map(_one, jobs), total=len(jobs), unit="run"):
                rows.append(r)
    else:
        for job in tqdm(jobs, unit="run"):
            rows.append(_one(job))
    header = [k.split(".")[-1] for k in keys] + [c[1] for c in COLUMNS]
    table = [[r["point"][k] for k in keys] + [None if r["summary"].get(c) is None else r["summary"][c] * s
                                              for c, _, s in COLUMNS] for r in rows]
    md = markdown_table(header, table)
    print(md)
    (out / "sweep.md").write_text(md + "\n")
    (out / "sweep.json").write_text(json.dumps(rows, indent=2))
    with open(out / "sweep.csv", "w") as fh:
        fh.write(",".join(h.replace(",", "") for h in header) + "\n")
        for row in table:
            fh.write(",".join("" if v is None else str(v) for v in row) + "\n")
    plot_sweep(rows, keys, out)
    if args.results:
        from brush_sim.bench._results import append_section

        cmd = "brush-sim sweep " + args.scene + "".join(f" --grid {g}" for g in args.grid) + \
            "".join(f" --set {o}" for o in args.overrides) + (f" --sector {args.sector:g}" if args.sector else "")
        first = rows[0]["summary"]
        dts = sorted({r["summary"].get("time_step") for r in rows if r["summary"].get("time_step")})
        dt_text = f"dt {dts[0]:.3g} s" if len(dts) == 1 else f"dt {dts[0]:.3g} to {dts[-1]:.3g} s (varies over the grid)"
        note = (f"{first.get('filament_count')} filaments x {first.get('element_count') // max(first.get('filament_count'), 1)} "
                f"elements, {dt_text}" + (f"; reduced: {first['reduced']['note']}" if first.get("reduced") else ""))
        append_section(f"Sweep {', '.join(keys)} ({args.scene})", f"{note}\n\n{md}", command=cmd,
                       device=args.device, path=args.results)
    print(f"wrote {out}/sweep.md, sweep.csv, sweep.json, fn.png, ac.png")
    return 0
