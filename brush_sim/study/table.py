"""The results table of a study: ``sweep.md``, ``sweep.csv``, ``sweep.json`` and the plots.

One row per point in design order: run folder, the point's values, status, the summary columns
(:data:`COLUMNS`, scaled to the units in their names), and the reason of a failed point. The CSV is
written by the csv module with the header names as they are (``"F_n,mu [N]"`` quoted). ``sweep.json``
holds the provenance of the sweep, the design, the engine and every point's record (with the
provenance of the worker that ran it).
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

__all__ = ["COLUMNS", "column_names", "table", "write_tables", "plot_sweep"]

#: (summary key, column header with unit, scale from SI to that unit)
COLUMNS = (("mean_normal_force", "F_n,mu [N]", 1.0), ("mean_tangential_force", "F_t,mu [N]", 1.0),
           ("contact_area", "A_c [mm^2]", 1e6), ("pressure_max", "p_max [mN/mm^2]", 1e-3),
           ("pressure_mean", "p_mean [mN/mm^2]", 1e-3), ("contact_frequency", "f_cp [kHz]", 1e-3),
           ("contact_slot_overflow", "slot overflow", 1), ("steps", "steps", 1), ("wall_time", "wall [s]", 1.0))


def column_names(keys: list[str]) -> list[str]:
    """Short column names of the scene keys (last part) unless two keys share it (then the key)."""
    short = [k.split(".")[-1] for k in keys]
    return [s if short.count(s) == 1 else k for s, k in zip(short, keys)]


def _us_per_step(s: dict) -> float | None:
    if s.get("wall_time") is None or not s.get("steps"):
        return None
    return s["wall_time"] / s["steps"] * 1e6


def table(records: list[dict], keys: list[str], *, cards: bool = False) -> tuple[list[str], list[list]]:
    """Header and rows (module doc); ``cards`` adds the card each point ran on (GPU studies)."""
    header = ["run", *column_names(keys), "status", *[c[1] for c in COLUMNS], "us/step"]
    if cards:
        header.append("card")
    header.append("error")
    rows = []
    for r in records:
        s = r.get("summary") or {}
        row = [r["name"], *[r["point"].get(k) for k in keys], r["status"]]
        row += [None if s.get(c) is None else s[c] * f for c, _, f in COLUMNS]
        row.append(_us_per_step(s))
        if cards:
            p = r.get("provenance") or {}
            row.append(" ".join(str(v) for v in (p.get("host"), p.get("cuda_visible_devices"), p.get("gpu")) if v))
        e = r.get("error")
        row.append(f"{e['type']}: {e['message']}" if e else "")
        rows.append(row)
    return header, rows


def write_tables(out: Path, records: list[dict], keys: list[str], *, provenance: dict, design: dict,
                 engine: dict, wall_time: float, cards: bool = False) -> str:
    """Write sweep.md, sweep.csv and sweep.json into ``out``; returns the markdown table."""
    from brush_sim.bench._results import markdown_table

    header, rows = table(records, keys, cards=cards)
    # a reason may hold '|', which would split its markdown cell
    md = markdown_table(header, [["" if v is None else v.replace("|", "\\|") if isinstance(v, str) else v
                                  for v in row] for row in rows])
    (out / "sweep.md").write_text(md + "\n")
    with open(out / "sweep.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows([["" if v is None else v for v in row] for row in rows])
    doc = {"provenance": provenance, "design": design, "engine": engine, "wall_time": wall_time,
           "failed": [r["name"] for r in records if r["status"] != "ok"],
           "points": [{k: v for k, v in r.items()} for r in records]}
    (out / "sweep.json").write_text(json.dumps(doc, indent=2, default=str) + "\n")
    return md


def plot_sweep(rows: list[dict], keys: list[str], out: Path, *, prefix: str = "", kind: str = "grid") -> list[Path]:
    """F_n,mu and A_c over the study's points (the seed's Figures 5 and 7), x = last key. A grid has
    one line per value of the first key; sampled and explicit points are dots coloured by the first
    key. Rows are point records (``point``, ``summary``); failed points are left out."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [r for r in rows if r.get("summary")]
    xk = keys[-1]
    lk = keys[0] if len(keys) > 1 else None

    def xs_of(sel):
        return [r["point"][xk] * (1e3 if "infeed" in xk else 1) for r in sel]

    files = []
    for col, label, scale, fname in (("mean_normal_force", "mean normal force F_n,mu [N]", 1.0, "fn"),
                                     ("contact_area", "contact area A_c [mm^2]", 1e6, "ac")):
        fig, ax = plt.subplots(figsize=(5, 3.6))
        if kind == "grid" or lk is None:
            groups = sorted({r["point"][lk] for r in rows}) if lk else [None]
            for g in groups:
                sel = sorted((r for r in rows if lk is None or r["point"][lk] == g), key=lambda r: r["point"][xk])
                ys = [(r["summary"].get(col) or 0.0) * scale for r in sel]
                ax.plot(xs_of(sel), ys, "o-" if kind == "grid" else "o",
                        label=f"{lk.split('.')[-1]} = {g}" if lk else None)
            if lk:
                ax.legend(fontsize=8)
        else:
            ys = [(r["summary"].get(col) or 0.0) * scale for r in rows]
            cs = [r["point"][lk] for r in rows]
            numeric = all(isinstance(c, (int, float)) and not isinstance(c, bool) for c in cs)
            sc = ax.scatter(xs_of(rows), ys, c=cs if numeric else None, cmap="viridis", s=18)
            if numeric and rows:
                fig.colorbar(sc, ax=ax, label=lk.split(".")[-1])
        ax.set_xlabel(f"{xk.split('.')[-1]}" + (" [mm]" if "infeed" in xk else ""))
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        fig.tight_layout()
        files.append(out / f"{prefix}{fname}.png")
        fig.savefig(files[-1], dpi=120)
        plt.close(fig)
    return files
