"""`brush-sim bench fidelity [--device cpu|cuda]`: what accuracy costs in time.

One factor at a time from a base level (elements per filament, time-step safety factor, contact
geometry capsule vs sphere, inter-filament contact on/off), each run a sector pass of the seed-1
round brush at full infeed (brush_sim.dem.run, reduced tool). For every level: wall time, steps,
F_n,mu and A_c, and their change against the finest level of that factor. Prints a markdown
table, appends it to docs/benchmarks.md and writes a plot (``--plot``, default
docs/img/seed1_fidelity.png).
"""

from __future__ import annotations

from pathlib import Path

NAME = "fidelity"
HELP = "cost vs accuracy of elements per filament, safety factor, contact geometry, inter-filament contact"

#: factor -> (scene key, levels, finest level); the base level of each factor is BASE[key]
FACTORS = {
    "elements per filament": ("model.elements_per_filament", [5, 10, 20], 20),
    "safety factor": ("model.safety_factor", [0.1, 0.2, 0.4], 0.1),
    "contact geometry": ("model.contact_geometry", ["capsule", "sphere"], "capsule"),
    "inter-filament contact": ("effects.inter_filament_contact", ["on", "off"], "on"),
}
BASE = {"model.elements_per_filament": 10, "model.safety_factor": 0.2, "model.contact_geometry": "capsule",
        "effects.inter_filament_contact": "on"}


def add_arguments(p) -> None:
    p.add_argument("--device", default="cpu", help="cpu or cuda")
    p.add_argument("--scene", default="seed1_round_brush")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="extra scene overrides (e.g. tool.filament_count=4094 on a GPU)")
    p.add_argument("--sector", type=float, default=60.0, help="sector of the tool [deg] (default 60)")
    p.add_argument("--filaments", type=int, default=1000,
                   help="filaments of the whole tool the sector is cut from (default 1000; seed 1: 4094)")
    p.add_argument("--brushing-velocity", type=float, default=30.0, help="v_b [m/s] (default 30)")
    p.add_argument("--infeed", type=float, default=0.002, help="a_e [m] (default 0.002)")
    p.add_argument("--plot", default="docs/img/seed1_fidelity.png", help="plot file ('' for none)")


def _overrides(args, level: dict) -> list[str]:
    return ([f"tool.filament_count={args.filaments}", f"process.brushing_velocity={args.brushing_velocity}",
             f"process.infeed={args.infeed}", "model.contact_stiffness_factor=0.1", "outputs.contact_frequency=false"]
            + list(args.overrides) + [f"{k}={v}" for k, v in level.items()])


def run(args) -> int:
    from brush_sim.bench._results import append_section, markdown_table
    from brush_sim.dem.run import run_process
    from brush_sim.scene import load_scene

    cache: dict = {}

    def measure(level: dict) -> dict:
        key = tuple(sorted(level.items()))
        if key not in cache:
            scene = load_scene(args.scene, overrides=_overrides(args, level))
            r = run_process(scene, device=args.device, sector_deg=args.sector, progress=False)
            s = r.summary
            cache[key] = {"wall": s["wall_time"], "steps": s["steps"], "fn": s["mean_normal_force"],
                          "ac": s["contact_area"], "elements": s["element_count"], "dt": s["time_step"]}
            print(f"  {dict(level)}: F_n,mu {s['mean_normal_force']:.4g} N, A_c {s['contact_area'] * 1e6:.4g} mm^2, "
                  f"{s['steps']} steps, {s['wall_time']:.1f} s", flush=True)
        return cache[key]

    rows, plot_rows = [], []
    for factor, (key, levels, finest) in FACTORS.items():
        ref = measure({**BASE, key: finest})
        for lv in levels:
            m = measure({**BASE, key: lv})
            d_fn = (m["fn"] / ref["fn"] - 1.0) * 100 if ref["fn"] else float("nan")
            d_ac = (m["ac"] / ref["ac"] - 1.0) * 100 if ref["ac"] else float("nan")
            mark = " (finest)" if lv == finest else (" (base)" if lv == BASE[key] else "")
            rows.append([factor, f"{lv}{mark}", m["elements"], f"{m['dt'] * 1e9:.1f}", m["steps"], m["wall"],
                         m["wall"] / ref["wall"], m["fn"], d_fn, m["ac"] * 1e6, d_ac])
            plot_rows.append((factor, str(lv), m["wall"] / ref["wall"], d_fn, d_ac))
    header = ["factor", "level", "elements", "dt [ns]", "steps", "wall [s]", "wall / finest", "F_n,mu [N]",
              "dF_n vs finest [%]", "A_c [mm^2]", "dA_c vs finest [%]"]
    table = markdown_table(header, rows)
    print(table)
    body = (f"Sector {args.sector:g} deg of a {args.filaments}-filament seed-1 tool (same density as the "
            f"scene's pattern), v_b = {args.brushing_velocity:g} m/s, a_e = {args.infeed * 1e3:g} mm, "
            f"f_K = 0.1, one factor at a time from the base (10 elements, s = 0.2, capsule, inter-filament "
            f"on); changes are against the finest level of the same factor.\n\n{table}")
    cmd = f"brush-sim bench fidelity --device {args.device} --sector {args.sector:g} --filaments {args.filaments}"
    append_section("Fidelity: cost vs accuracy (DEM round brush)", body, command=cmd, device=args.device,
                   path=args.results)
    if args.plot:
        _plot(plot_rows, Path(args.plot))
    return 0


def _plot(rows, path: Path) -> None:
    """Two panels: |change of F_n,mu| and |change of A_c| vs finest, over relative wall time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path.parent.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharex=True)
    style = {f: (m, c) for f, m, c in zip(FACTORS, "osD^", ("C0", "C1", "C2", "C3"))}
    for ax, col, label in ((axes[0], 3, "|F_n,mu change vs finest| [%]"), (axes[1], 4, "|A_c change vs finest| [%]")):
        for factor in FACTORS:
            pts = [r for r in rows if r[0] == factor]
            m, c = style[factor]
            ax.scatter([r[2] for r in pts], [abs(r[col]) for r in pts], marker=m, color=c, s=50, label=factor)
            for r in pts:
                ax.annotate(r[1], (r[2], abs(r[col])), textcoords="offset points", xytext=(4, 4), fontsize=7)
        ax.set_xscale("log")
        ax.set_xlabel("wall time / wall time of the finest level")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle("DEM fidelity: cost vs accuracy (one factor at a time)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
