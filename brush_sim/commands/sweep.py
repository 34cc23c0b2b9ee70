"""`brush-sim sweep SCENE DESIGN --out DIR [--engine pool|ray]`: a parameter study (docs/studies.md).

DESIGN is a full grid (``--grid KEY=V1,V2,...``, repeatable), a Latin hypercube or Sobol sample
(``--lhs N`` / ``--sobol N`` with ``--range KEY=LOW:HIGH``, repeatable, and ``--seed``), or explicit
points (``--points FILE.csv``). Every point is one ``brush-sim run`` (outputs and ``point.json`` in
``DIR/run_NN``), on a local process pool (default, ``--jobs``) or on Ray (``--engine ray``, local or
``--address`` of a cluster; ``--device cuda`` gives each point one GPU). A rerun with the same
``--out`` skips the points already stored with the same scene hash and options; a point that fails
is recorded with its reason while the others go on, and the sweep then exits 1 naming it.

Writes ``sweep.json`` (provenance, design, engine, every point's record), ``sweep.csv``,
``sweep.md`` (one table) and plots of ``F_n,mu`` and ``A_c`` (the seed's Figures 5 and 7: x = the
last key, one line per value of the first key of a grid).
"""

from __future__ import annotations

import sys
from pathlib import Path

from brush_sim.study.design import parse_grid
from brush_sim.study.table import COLUMNS, plot_sweep

__all__ = ["register", "parse_grid", "plot_sweep", "COLUMNS", "design_from_args"]


def register(sub) -> None:
    p = sub.add_parser("sweep", help="run a parameter study (grid, LHS, Sobol, CSV points) on a local pool or Ray; "
                                     "table and plots of F_n,mu and A_c")
    p.add_argument("scene", help="scene YAML file or packaged scene name (e.g. seed1_round_brush)")
    d = p.add_argument_group("design (one kind)")
    d.add_argument("--grid", action="append", default=[], metavar="KEY=V1,V2,...",
                   help="a scene key and its values (repeatable; all combinations run), "
                        "e.g. --grid process.infeed=1e-3,2e-3")
    d.add_argument("--lhs", type=int, default=None, metavar="N", help="N Latin hypercube points over the --range boxes")
    d.add_argument("--sobol", type=int, default=None, metavar="N",
                   help="N (a power of 2) scrambled Sobol points over the --range boxes")
    d.add_argument("--range", dest="ranges", action="append", default=[], metavar="KEY=LOW:HIGH",
                   help="a sampled key and its bounds (repeatable), e.g. --range process.infeed=0.001:0.003; "
                        "integer bounds give integers")
    d.add_argument("--seed", type=int, default=0, help="random seed of --lhs / --sobol (default 0)")
    d.add_argument("--points", default=None, metavar="CSV",
                   help="explicit points: a CSV file, header row = scene keys, one point per row")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scene key for every run (repeatable), e.g. --set tool.filament_count=800")
    p.add_argument("--device", default="cpu", help="cpu or cuda (default cpu); with --engine ray each point gets one GPU")
    p.add_argument("--out", required=True, help="output directory (the points in DIR/run_NN); reruns resume in it")
    e = p.add_argument_group("engine")
    e.add_argument("--engine", default="pool", choices=("pool", "ray"),
                   help="pool: local processes (default); ray: Ray tasks (pip install 'brush-cell[ray]')")
    e.add_argument("--address", default=None, metavar="ADDR",
                   help="Ray cluster to join (e.g. auto, or HEAD_IP:6379); default: a local Ray instance")
    e.add_argument("--jobs", type=int, default=None,
                   help="parallel points on this machine (pool processes, or the CPUs of a local Ray instance; "
                        "default: half the CPU cores on cpu, 1 on cuda for the pool)")
    e.add_argument("--retries", type=int, default=1,
                   help="Ray: times a point is retried when its worker is lost (default 1)")
    e.add_argument("--no-resume", action="store_true", help="run every point again, also those already stored")
    p.add_argument("--sector", type=float, default=None, metavar="DEG", help="reduced tool, see brush-sim run")
    p.add_argument("--max-time", type=float, default=None, metavar="S",
                   help="stop each run after S seconds of sim time (S > 0)")
    p.add_argument("--clamps", default=None, metavar="NPZ",
                   help="tool clamps instead of the scene's pattern for every point, see brush-sim run")
    p.add_argument("--no-plots", action="store_true", help="no per-run plots (the sweep plots are still made)")
    p.add_argument("--results", default=None, metavar="MD",
                   help="also append the table as a dated section to this results file (e.g. docs/benchmarks.md)")
    p.set_defaults(func=_sweep)


def design_from_args(args):
    """The study design the options ask for (exactly one kind); `UserError` otherwise."""
    from brush_sim.errors import UserError
    from brush_sim.study.design import csv_design, grid_design, sampled_design

    kinds = [name for name, given in (("--grid", args.grid), ("--lhs", args.lhs is not None),
                                      ("--sobol", args.sobol is not None), ("--points", args.points)) if given]
    if len(kinds) != 1:
        raise UserError(("no design given" if not kinds else f"{' and '.join(kinds)} given together") +
                        ": expected exactly one of --grid KEY=V1,V2 ..., --lhs N / --sobol N with --range "
                        "KEY=LOW:HIGH ..., or --points FILE.csv")
    if args.ranges and kinds[0] not in ("--lhs", "--sobol"):
        raise UserError(f"--range {args.ranges[0]}: only with --lhs N or --sobol N")
    if args.grid:
        return grid_design(args.grid)
    if args.points:
        return csv_design(args.points)
    kind = "lhs" if args.lhs is not None else "sobol"
    return sampled_design(kind, args.lhs if kind == "lhs" else args.sobol, args.ranges, seed=args.seed)


def _load_clamps(path):
    import numpy as np

    from brush_sim.errors import UserError

    try:
        data = np.load(path)
        return (np.asarray(data["positions"]), np.asarray(data["directions"]))
    except (OSError, KeyError, ValueError) as exc:
        raise UserError(f"--clamps {path}: expected an .npz with 'positions' and 'directions' ({exc})") from None


def _jobs(args, design) -> list[dict]:
    """One job per point, every point validated first: a bad key or value fails at once with the
    scene's message, not in a worker after the earlier runs."""
    from brush_sim.dem.run import sector_plan
    from brush_sim.plan import refused_with_sector
    from brush_sim.scene import load_scene, scene_to_dict
    from brush_sim.study.store import point_name, resume_key

    clamps = _load_clamps(args.clamps) if args.clamps else None
    base = str(Path(args.scene).parent) if Path(args.scene).exists() else None
    jobs = []
    for n, point in enumerate(design.points):
        overrides = list(args.overrides) + [f"{k}={v}" for k, v in point.items()]
        scene = load_scene(args.scene, overrides=overrides)
        if args.sector:
            sector_plan(scene, args.sector)
            refused_with_sector(overrides, args.sector)  # e.g. process.dwell, which a sector pass ignores
        jobs.append({"index": n, "name": point_name(n, len(design.points)), "point": point,
                     "key": resume_key(scene, device=args.device, sector=args.sector, max_time=args.max_time,
                                       clamps=clamps),
                     # the resolved scene travels with the job: a worker on another machine needs
                     # no copy of the scene file (files the scene names: at base_dir there)
                     "scene": scene_to_dict(scene), "overrides": overrides, "device": args.device, "sector": args.sector,
                     "max_time": args.max_time, "base_dir": base, "clamps": clamps, "plots": not args.no_plots})
    return jobs


def _print_plan(args, jobs: list[dict]) -> None:
    """The study's cost before it starts: the sum of the points' estimated run times (brush_sim.plan)."""
    from brush_sim.plan import format_duration, plan_run
    from brush_sim.scene import load_scene

    plans = [plan_run(load_scene(j["scene"]), device=args.device, sector_deg=args.sector, max_time=args.max_time)
             for j in jobs]
    total = sum(p.estimated_wall_time for p in plans)

    def span(values, fmt="{:,}"):
        lo, hi = min(values), max(values)
        return fmt.format(lo) if lo == hi else f"{fmt.format(lo)} to {fmt.format(hi)}"

    levels = sorted({p.fidelity for p in plans})
    what = (f"{span([p.elements for p in plans])} elements" if levels == ["dem"] else
            f"level {' and '.join(levels)} (model.fidelity), {span([p.filaments for p in plans])} filaments")
    print(f"plan: {len(jobs)} point{'s' if len(jobs) != 1 else ''} on {args.device}, "
          f"{what}, {span([p.steps for p in plans])} steps each; "
          f"estimated run time {format_duration(total)} summed over the points (workers run them in parallel; "
          f"stored points are skipped)", flush=True)


def _command(args) -> str:
    parts = ["brush-sim sweep", args.scene]
    parts += [f"--grid {g}" for g in args.grid]
    if args.lhs is not None:
        parts.append(f"--lhs {args.lhs}")
    if args.sobol is not None:
        parts.append(f"--sobol {args.sobol}")
    parts += [f"--range {r}" for r in args.ranges]
    if args.lhs is not None or args.sobol is not None:
        parts.append(f"--seed {args.seed}")
    if args.points:
        parts.append(f"--points {args.points}")
    parts += [f"--set {o}" for o in args.overrides]
    for opt, val in (("--sector", args.sector), ("--max-time", args.max_time), ("--clamps", args.clamps)):
        if val is not None:
            parts.append(f"{opt} {val:g}" if isinstance(val, float) else f"{opt} {val}")
    if args.device != "cpu":
        parts.append(f"--device {args.device}")
    if args.engine != "pool":
        parts.append(f"--engine {args.engine}" + (f" --address {args.address}" if args.address else ""))
    if args.jobs:
        parts.append(f"--jobs {args.jobs}")
    return " ".join(parts)


def _sweep(args) -> int:
    from brush_sim.dem.model import warp_device
    from brush_sim.dem.run import check_max_time
    from brush_sim.errors import Failure, UserError
    from brush_sim.outputs import output_dir, output_file
    from brush_sim.study.engines import default_jobs, make_engine
    from brush_sim.study.runner import point_label, run_study

    check_max_time(args.max_time)
    if args.jobs is not None and args.jobs < 1:
        raise UserError(f"--jobs {args.jobs}: expected at least 1")
    if args.retries < 0:
        raise UserError(f"--retries {args.retries}: expected 0 or more")
    if args.results:
        output_file(args.results, what="--results file")  # not after the whole study
    design = design_from_args(args)
    jobs = _jobs(args, design)
    cuda = str(args.device).startswith("cuda")
    if not (args.engine == "ray" and cuda):
        warp_device(args.device)  # a Ray driver need not have the cluster's GPUs itself
    _print_plan(args, jobs)
    engine = make_engine(args.engine, jobs=args.jobs or default_jobs(args.device), device=args.device,
                         address=args.address, retries=args.retries)
    try:
        if args.engine == "ray":
            engine.start()  # a cluster without the GPUs asked for fails here, before the folder is made
        out = output_dir(args.out)
        run = run_study(jobs, engine, out, resume=not args.no_resume)
        desc = engine.describe()
    finally:
        if hasattr(engine, "close"):
            engine.close()
    _report(args, design, run, desc, out)
    if run.failed:
        for r in run.failed:
            print(f"  {r['name']} ({point_label(r['point'])}): {r['error']['type']}: {r['error']['message']}",
                  file=sys.stderr)
        raise Failure(f"{len(run.failed)} of {len(run.records)} points failed ({', '.join(r['name'] for r in run.failed)}; "
                      f"reasons above and in their point.json); a rerun with the same --out runs only those")
    return 0


def _report(args, design, run, desc: dict, out: Path) -> None:
    """The table (md, CSV, JSON with provenance), the plots, the timing line and the results section."""
    from brush_sim.provenance import provenance
    from brush_sim.scene import load_scene
    from brush_sim.study.table import write_tables

    records, keys = run.records, list(design.keys)
    command = _command(args)
    prov = provenance(scene=load_scene(args.scene, overrides=args.overrides), overrides=args.overrides,
                      device=args.device, include_scene=False, extra={"command": command})
    md = write_tables(out, records, keys, provenance=prov, design=design.as_dict(), engine=desc,
                      wall_time=run.wall_time, cards=str(args.device).startswith("cuda"))
    print(md)
    ok = [r for r in records if r["status"] == "ok"]
    if ok:
        try:
            plot_sweep(ok, keys, out, kind=design.kind)
            plotted = ", fn.png, ac.png"
        except ImportError:
            plotted = " (matplotlib is not installed: no plots)"
    else:
        plotted = ""
    timing = (f"{len(run.ran)} points run in {run.wall_time:.1f} s on {desc['engine']} ({desc.get('workers')} workers"
              + (f", Ray start {desc['startup_s']:.1f} s" if desc["engine"] == "ray" else "") + ")"
              + (f", {len(run.reused)} reused from {out}" if run.reused else ""))
    print(timing)
    if args.results:
        from brush_sim.bench._results import append_section

        first = (ok[0]["summary"] if ok else {}) or {}
        dts = sorted({r["summary"].get("time_step") for r in ok if r["summary"].get("time_step")})
        dt_text = "" if not dts else (f", dt {dts[0]:.3g} s" if len(dts) == 1
                                      else f", dt {dts[0]:.3g} to {dts[-1]:.3g} s (varies over the points)")
        note = ""
        if first:
            note = (f"{first.get('filament_count')} filaments x "
                    f"{first.get('element_count') // max(first.get('filament_count'), 1)} elements{dt_text}"
                    + (f"; reduced: {first['reduced']['note']}" if first.get("reduced") else "") + "\n\n")
        append_section(f"Sweep {', '.join(keys)} ({args.scene}, {design.kind})", f"{note}{timing}\n\n{md}",
                       command=command, device=args.device, path=args.results)
    print(f"wrote {out}/sweep.md, sweep.csv, sweep.json{plotted}")
