"""`brush-sim bench grid RUN_DIR...`: the seed-1 grid from finished runs, beside the seed's figures.

Reads ``summary.json`` of each `brush-sim run` output folder (the points of the seed-1 grid, e.g.
from stage ``grid`` / ``grid-patterns`` of brush_sim/bench/gpu_session.sh), takes v_b, a_e and the
pattern model from the run's provenance overrides, and tabulates F_n,mu, F_t,mu, A_c, p_n max and
mean and f_cp per point with the seed's figures beside them (docs/seeds.md: p_n at 10 m/s, 3 mm
and 30 m/s, 1 mm; the trends of Fig. 5 and 7; square vs interlocked, Fig. 10). Plots F_n,mu over
a_e and A_c over v_b (one line per value of the other), files the section in docs/benchmarks.md.
"""

from __future__ import annotations

import json
from pathlib import Path

NAME = "grid"
HELP = "the seed-1 grid from finished runs (summary.json), with the seed's figures beside it"

#: seed 1 (docs/seeds.md): p_n max / mean [mN/mm^2] at (v_b [m/s], a_e [mm])
SEED_PRESSURE = {(10.0, 3.0): (752.0, 273.0), (30.0, 1.0): (1008.0, 227.0)}
SEED_SQUARE = {"F_n": 0.36, "A_c": -0.45}  #: square vs interlocked, relative (Fig. 10)


def add_arguments(p) -> None:
    p.add_argument("runs", nargs="+", help="output folders of brush-sim run (summary.json)")
    p.add_argument("--plot", default=None, help="write the two plots into this PNG")
    p.add_argument("--title", default="Seed-1 grid on the full tool", help="section title")
    p.add_argument("--no-file", action="store_true", help="print only; do not file a section")


def point(run: Path) -> dict:
    """One run's row: v_b [m/s], a_e [mm], pattern, the means and the cost."""
    from brush_sim.errors import UserError
    from brush_sim.provenance import recorded_overrides

    f = run / "summary.json"
    if not f.exists():
        raise UserError(f"{f}: no summary.json (not a finished brush-sim run)")
    s = json.loads(f.read_text())
    ov = recorded_overrides(s)
    v = float(ov.get("process.brushing_velocity", "nan"))
    a = float(ov.get("process.infeed", "nan")) * 1e3
    rules = s.get("contact_frequency_rules") or {}
    return {"run": run.name, "v_b": v, "a_e": a, "pattern": ov.get("tool.pattern.model", "scene (random)"),
            "F_n": s["mean_normal_force"], "F_t": s["mean_tangential_force"],
            "A_c": (s.get("contact_area") or 0.0) * 1e6, "p_max": (s.get("pressure_max") or 0.0) / 1e3,
            "p_mean": (s.get("pressure_mean") or 0.0) / 1e3, "f_cp": s.get("contact_frequency"),
            "f_cp_rule": "filament pairs" if "filament_pairs" in rules else "element pairs (before filament pairs)",
            "window": (s["window"][1] - s["window"][0]) if s.get("window") else None, "steps": s["steps"],
            "us_per_step": s["wall_time"] / max(s["steps"], 1) * 1e6, "device": s.get("device"),
            "health": (s.get("health") or {}).get("status"), "filaments": s.get("filament_count")}


def _fmt(x, spec=".4g"):
    return "-" if x is None else format(x, spec)


def table(rows: list[dict]) -> str:
    head = ("| v_b [m/s] | a_e [mm] | pattern | F_n,mu [N] | F_t,mu [N] | A_c [mm^2] | p_n max / mean [mN/mm^2] | "
            "seed p_n max / mean | f_cp [1/s] | window [s] | steps | us/step | health |\n" + "| --- " * 13 + "|\n")
    out = []
    for r in sorted(rows, key=lambda r: (r["pattern"], r["v_b"], r["a_e"])):
        seed = SEED_PRESSURE.get((r["v_b"], r["a_e"]))
        seed_s = f"{seed[0]:g} / {seed[1]:g}" if seed else "-"
        out.append(f"| {r['v_b']:g} | {r['a_e']:g} | {r['pattern']} | {r['F_n']:.4g} | {r['F_t']:.4g} | {r['A_c']:.4g} | "
                   f"{r['p_max']:.4g} / {r['p_mean']:.4g} | {seed_s} | {_fmt(r['f_cp'], '.3g')} ({r['f_cp_rule']}) | "
                   f"{_fmt(r['window'])} | {r['steps']} | {r['us_per_step']:.1f} | {r['health']} |")
    return head + "\n".join(out) + "\n"


def trends(rows: list[dict]) -> list[str]:
    """The seed's trends checked where the points exist (RSA/scene pattern only)."""
    base = [r for r in rows if r["pattern"] == "scene (random)"]
    lines = []
    for v in sorted({r["v_b"] for r in base}):
        pts = sorted((r["a_e"], r["F_n"]) for r in base if r["v_b"] == v)
        if len(pts) >= 2:
            ok = all(b[1] > a[1] for a, b in zip(pts, pts[1:]))
            lines.append(f"F_n,mu rises with a_e at v_b {v:g} m/s ({', '.join(f'{a:g} mm: {f:.4g} N' for a, f in pts)}): "
                         f"{'yes' if ok else 'NO'}")
    for a in sorted({r["a_e"] for r in base}):
        pts = sorted((r["v_b"], r["A_c"]) for r in base if r["a_e"] == a)
        if len(pts) >= 2:
            ok = all(b[1] < x[1] for x, b in zip(pts, pts[1:]))
            lines.append(f"A_c falls with v_b at a_e {a:g} mm ({', '.join(f'{v:g} m/s: {c:.4g} mm^2' for v, c in pts)}): "
                         f"{'yes' if ok else 'NO'}")
    by = {(r["pattern"], r["v_b"], r["a_e"]): r for r in rows}
    for (pat, v, a), r in by.items():
        ref = by.get(("scene (random)", v, a))
        if ref and pat != "scene (random)":
            dfn = r["F_n"] / ref["F_n"] - 1
            dac = r["A_c"] / ref["A_c"] - 1
            seed = (f"; seed square vs interlocked: F_n,mu {SEED_SQUARE['F_n']:+.0%}, A_c {SEED_SQUARE['A_c']:+.0%}"
                    if pat == "square" else "")
            lines.append(f"{pat} vs random at {v:g} m/s, {a:g} mm: F_n,mu {dfn:+.1%}, A_c {dac:+.1%}, "
                         f"p_n max {r['p_max'] / ref['p_max'] - 1:+.1%}{seed}")
    return lines


def plot(rows: list[dict], path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    base = [r for r in rows if r["pattern"] == "scene (random)"]
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
    for v in sorted({r["v_b"] for r in base}):
        pts = sorted((r["a_e"], r["F_n"]) for r in base if r["v_b"] == v)
        ax1.plot(*zip(*pts), "o-", label=f"v_b {v:g} m/s")
    ax1.set(xlabel="a_e [mm]", ylabel="F_n,mu [N]", title="F_n,mu over a_e (seed Fig. 5)")
    for a in sorted({r["a_e"] for r in base}):
        pts = sorted((r["v_b"], r["A_c"]) for r in base if r["a_e"] == a)
        ax2.plot(*zip(*pts), "s-", label=f"a_e {a:g} mm")
    for r in rows:
        if r["pattern"] != "scene (random)":
            ax2.plot(r["v_b"], r["A_c"], "x", ms=9, label=f"{r['pattern']}, a_e {r['a_e']:g} mm")
    ax2.set(xlabel="v_b [m/s]", ylabel="A_c [mm^2]", title="A_c over v_b (seed Fig. 7)")
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run(args) -> int:
    rows = [point(Path(r)) for r in args.runs]
    body = table(rows) + "\n" + "\n".join(f"- {t}" for t in trends(rows)) + "\n"
    print(body)
    if args.plot:
        plot(rows, args.plot)
        print(f"wrote {args.plot}")
    if not args.no_file:
        from brush_sim.bench._results import append_section

        dev = rows[0]["device"] or "cpu"
        out = append_section(args.title, body, command="brush-sim bench grid " + " ".join(Path(r).name for r in args.runs),
                             device=dev, path=getattr(args, "results", None))
        print(f"results appended to {out}")
    return 0
