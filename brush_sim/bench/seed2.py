"""`brush-sim bench seed2 SUMMARY.json ...`: cup-brush runs at several speeds against seed 2's figures.

Reads the ``summary.json`` of `brush-sim run seed2_cup_brush` runs (e.g. the five of the GPU stage
``gpu_session.sh cup``, or short CPU runs), one per spindle speed, and compares what seed 2
reports for its process (docs/seeds.md): the total slipped length rising with rpm, its 300/900 rpm
ratio at the end of the first cleaning interval (0.627) and of the process (0.637); the total
contact area smallest at 450 rpm (about 4000 against about 6000 mm^2); rod-tip forces up to about
15 N normal and 6 N tangential. Prints a markdown table, puts it into its area of
docs/benchmarks.md (``--results``) and draws slipped length and total contact area over rpm
(``--plot``), each with the seed's values marked. The health status of every run is in the table:
a run past the rods' yield (``--keep-going``) is the elastic model outside its range.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

NAME = "seed2"
HELP = "compare cup-brush run summaries (300-900 rpm) with seed 2's slipped length, contact area and tip forces"

SEED2 = {"slip_ratio_pass_1": 0.627, "slip_ratio_end": 0.637, "area_min_rpm": 450, "area_min_mm2": 4000.0,
         "area_other_mm2": 6000.0, "tip_normal_max": 15.0, "tip_tangential_max": 6.0}


def add_arguments(p) -> None:
    p.add_argument("summaries", nargs="+", help="summary.json files of seed2_cup_brush runs, one per speed")
    p.add_argument("--plot", default="docs/img/seed2_comparison.png", help="plot file ('' for none)")
    p.add_argument("--title", default="Seed 2 (cup brush) comparison", help="section title in the results file")


def _rows(paths) -> list[dict]:
    from brush_sim.errors import UserError

    rows = []
    for p in paths:
        try:
            s = json.loads(Path(p).read_text())
        except (OSError, ValueError) as exc:
            raise UserError(f"{p}: not a readable summary.json ({exc})") from None
        omega = s.get("spindle_speed")
        if omega is None:  # older summaries: the scene in the provenance block
            omega = ((s.get("provenance") or {}).get("scene") or {}).get("process", {}).get("spindle_speed")
        if omega is None:
            raise UserError(f"{p}: no spindle speed in the summary or its provenance; expected a brush-sim run summary")
        s["spindle_speed"] = float(omega)
        w = s.get("windows") or {}

        def at(name, end="at_end", key="slipped_length"):
            v = ((w.get(name) or {}).get(end) or {}).get(key)
            return float("nan") if v is None else float(v)

        tip = s.get("tip_force_max") or {}
        rows.append({"rpm": s["spindle_speed"] * 60 / (2 * math.pi), "slip_pass_1": at("pass_1"),
                     "slip_pass_2": at("pass_2"), "slip_total": s.get("slipped_length") or float("nan"),
                     "area_pass_1": at("pass_1", key="total_contact_area"),
                     "area_total": s.get("total_contact_area") or float("nan"),
                     "tip_n": tip.get("normal", float("nan")), "tip_t": tip.get("tangential", float("nan")),
                     "sim_time": s.get("sim_time", float("nan")), "steps": s.get("steps", 0),
                     "us_per_step": s.get("wall_time", float("nan")) / max(s.get("steps", 1), 1) * 1e6,
                     "device": s.get("device", "?"), "health": (s.get("health") or {}).get("status", "?"),
                     "violations": len((s.get("health") or {}).get("violations", []))})
    return sorted(rows, key=lambda r: r["rpm"])


def _ratio(rows, key) -> float:
    lo = [r for r in rows if abs(r["rpm"] - 300) < 1]
    hi = [r for r in rows if abs(r["rpm"] - 900) < 1]
    if not lo or not hi or not hi[0][key]:
        return float("nan")
    return lo[0][key] / hi[0][key]


def run(args) -> int:
    from brush_sim.bench._results import append_section, markdown_table

    rows = _rows(args.summaries)
    header = ["rpm", "sim time [s]", "slipped, end pass 1 [m]", "slipped, end pass 2 [m]", "slipped, total [m]",
              "contact area, total [mm^2]", "tip F_n max [N]", "tip F_t max [N]", "us/step", "device", "health"]
    table = markdown_table(header, [[r["rpm"], r["sim_time"], r["slip_pass_1"], r["slip_pass_2"], r["slip_total"],
                                     r["area_total"] * 1e6, r["tip_n"], r["tip_t"], r["us_per_step"], r["device"],
                                     f"{r['health']} ({r['violations']} violations)"] for r in rows])
    cmp = markdown_table(["figure", "seed 2", "here"], [
        ["slipped length 300/900 rpm, end of pass 1", SEED2["slip_ratio_pass_1"], _ratio(rows, "slip_pass_1")],
        ["slipped length 300/900 rpm, end", SEED2["slip_ratio_end"], _ratio(rows, "slip_total")],
        ["rpm of the smallest total contact area", SEED2["area_min_rpm"],
         min(rows, key=lambda r: r["area_total"] if math.isfinite(r["area_total"]) else math.inf)["rpm"]],
        ["total contact area at its minimum / others [mm^2]", "~4000 / ~6000",
         " / ".join(f"{r['area_total'] * 1e6:.4g}" for r in rows)],
        ["tip force max, normal / tangential [N]", "~15 / ~6",
         f"{max(r['tip_n'] for r in rows):.4g} / {max(r['tip_t'] for r in rows):.4g}"]])
    body = table + "\n\n" + cmp
    print(body)
    if args.plot:
        _plot(rows, Path(args.plot))
        print(f"wrote {args.plot}")
        from brush_sim.bench._results import portable_command

        body += f"\n\nPlot: `{portable_command(str(Path(args.plot).resolve()))}`"
    devices = sorted({r["device"] for r in rows})
    path = append_section(args.title, body, command="brush-sim bench seed2 " + " ".join(args.summaries),
                          device=devices[0] if devices else "cpu", path=args.results, area="Seed 2 (cup brush)")
    print(f"appended to {path}")
    return 0


def _plot(rows, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from brush_sim.outputs import output_file

    output_file(path, what="--plot")
    rpm = [r["rpm"] for r in rows]
    fig, (a, b) = plt.subplots(1, 2, figsize=(9, 3.6))
    a.plot(rpm, [r["slip_total"] for r in rows], "o-", label="total")
    a.plot(rpm, [r["slip_pass_1"] for r in rows], "s--", label="end of pass 1")
    a.set_xlabel("spindle speed [rpm]")
    a.set_ylabel("total slipped length [m]")
    a.set_title(f"300/900 ratio: seed 2 {SEED2['slip_ratio_end']}, here {_ratio(rows, 'slip_total'):.3g}", fontsize=9)
    a.legend(fontsize=8)
    b.plot(rpm, [r["area_total"] * 1e6 for r in rows], "o-", label="here")
    b.plot([300, 450, 600, 750, 900], [6000, 4000, 6000, 6000, 6000], "x:", color="0.4",
           label="seed 2 (~, read from its text)")
    b.set_xlabel("spindle speed [rpm]")
    b.set_ylabel("total contact area [mm^2]")
    b.legend(fontsize=8)
    for ax in (a, b):
        ax.grid(alpha=0.3)
    t = sorted({round(r["sim_time"], 4) for r in rows})
    fig.suptitle(f"runs: {', '.join(f'{v:g}' for v in t)} s of sim time; seed 2: its whole process (~0.95 s)",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
