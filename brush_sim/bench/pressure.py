"""`brush-sim bench pressure RUN_DIR...`: the pressure peak of finished runs at coarser node pitches.

Reads ``maps.npz`` (force map, pitch) and ``summary.json`` of each `brush-sim run` output folder
and tabulates A_c, p_max, p_99 and p_mean at 1, 2 and 4 times the node pitch
(brush_sim.dem.pressure): whether a peak is carried by isolated strike traces (it falls with the
pitch) or by a broad contact region (it does not). Prints the tables and files them in
docs/benchmarks.md.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

NAME = "pressure"
HELP = "pressure peak of finished runs at 1, 2, 4 x the node pitch (is the peak node averaging?)"


def add_arguments(p) -> None:
    p.add_argument("runs", nargs="+", help="output folders of brush-sim run (maps.npz, summary.json)")
    p.add_argument("--factors", default="1,2,4", help="block sizes in nodes (default 1,2,4)")
    p.add_argument("--title", default="Pressure peak vs node pitch", help="section title")
    p.add_argument("--no-file", action="store_true", help="print only; do not file a section")


def _label(run: Path) -> str:
    from brush_sim.provenance import recorded_overrides

    s = json.loads((run / "summary.json").read_text()) if (run / "summary.json").exists() else {}
    keys = ("brushing_velocity", "infeed", "dwell", "pattern.model")
    picked = [f"{k.split('.', 1)[1] if k.startswith('process.') else k}={v}"
              for k, v in recorded_overrides(s).items() if any(w in k for w in keys)]
    win = s.get("window")
    extra = f", window {win[1] - win[0]:.4g} s" if win else ""
    return f"{run.name} ({', '.join(picked) or 'scene defaults'}{extra})"


def run(args) -> int:
    from brush_sim.dem.pressure import peak_by_pitch, table
    from brush_sim.errors import UserError

    factors = tuple(int(x) for x in args.factors.split(","))
    parts = []
    for r in args.runs:
        run_dir = Path(r)
        f = run_dir / "maps.npz"
        if not f.exists():
            raise UserError(f"{f}: no maps.npz (was the force map sensor on? brush-sim run writes it)")
        d = np.load(f)
        if "force_map" not in d:
            raise UserError(f"{f}: no force_map in it (outputs.force_map off?)")
        parts.append(f"**{_label(run_dir)}**\n\n" + table(peak_by_pitch(d["force_map"], float(d["pitch"]), factors)))
    body = ("Force maps of finished runs summed over k x k node blocks (brush_sim.dem.pressure): total force "
            "kept; a peak carried by isolated strike traces falls with the pitch, a broad contact's does not.\n\n"
            + "\n".join(parts))
    print(body)
    if not args.no_file:
        from brush_sim.bench._results import append_section

        out = append_section(args.title, body, command="brush-sim bench pressure " + " ".join(args.runs),
                             path=getattr(args, "results", None))
        print(f"results appended to {out}")
    return 0
