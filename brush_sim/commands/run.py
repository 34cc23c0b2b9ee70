"""`brush-sim run SCENE.yaml [--set k=v ...] [--device cpu|cuda] --out DIR`: one process run.

The scene's ``model.fidelity`` picks the level (brush_sim.dem.run.run_process): ``dem`` (default)
runs the DEM, ``realtime`` the reduced-order realtime level (brush_sim.realtime) with the same
outputs; the plan line and summary.json (``fidelity``) say which ran. Options the realtime level
cannot do (``--device cuda``, ``--keep-going``) are refused in one line before anything runs.

Writes ``summary.json`` (SI keys: mean_normal_force, mean_tangential_force, contact_area,
pressure_max, pressure_mean, contact_frequency, slipped_length, time_step, steps, wall_time,
device, effects, contact_slot_overflow, ...), ``wrench.npz`` (times [s], force [N], torque [N m]
in the dynamometer frame), ``maps.npz`` (force_map [N], pressure [Pa], contact_frequency [Hz],
pitch [m], origin [m]) and PNG plots (force over time, node force map, pressure, contact-frequency
map: the seed's Figures 5-9 kinds).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

__all__ = ["register", "write_outputs", "plot_run", "summary_lines"]


def register(sub) -> None:
    p = sub.add_parser("run", help="run a scene's process (DEM or realtime level, model.fidelity) and write summary, "
                                   "series, maps and plots")
    p.add_argument("scene", help="scene YAML file or packaged scene name (e.g. seed1_round_brush)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scene key (repeatable), e.g. --set process.infeed=0.002")
    p.add_argument("--device", default="cpu", help="cpu or cuda (default cpu)")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--sector", type=float, default=None, metavar="DEG",
                   help="reduced tool: simulate only a sector of DEG degrees of the round brush (same density), "
                        "one pass through the contact zone at full infeed")
    p.add_argument("--max-time", type=float, default=None, metavar="S", help="stop after S seconds of sim time")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.add_argument("--keep-going", action="store_true",
                   help="record health-guard violations in summary.json (health) instead of stopping the run")
    p.add_argument("--clamps", default=None, metavar="NPZ",
                   help="tool clamps instead of the scene's pattern: .npz with positions (N, 3) [m] and directions "
                        "(N, 3) in brush_tool (e.g. made on a machine with the pattern engine's scipy)")
    p.add_argument("--save-clamps", default=None, metavar="NPZ", help="write the tool's clamps to this .npz and exit")
    p.set_defaults(func=_run)


def _jsonable(v, path: str = "", non_finite: dict | None = None):
    """Plain JSON data; a NaN/inf becomes null and its key path goes into ``non_finite`` (path -> "nan"/"inf")."""
    if isinstance(v, dict):
        return {k: _jsonable(x, f"{path}.{k}" if path else str(k), non_finite) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x, f"{path}.{i}", non_finite) for i, x in enumerate(v)]
    if isinstance(v, (np.floating, float)):
        if not math.isfinite(float(v)):
            if non_finite is not None:
                non_finite[path] = str(float(v))
            return None
        return float(v)
    if isinstance(v, np.integer):
        return int(v)
    return v


def summary_json(summary) -> dict:
    """summary.json data of a RunSummary (or dict): every NaN/inf written as null is listed under
    ``undefined`` with its reason (the run's own, else "nan"/"inf"), never silently."""
    d = summary.as_dict() if hasattr(summary, "as_dict") else dict(summary)
    bad: dict = {}
    out = _jsonable(d, non_finite=bad)
    why = dict(out.get("undefined") or {})
    for k, val in bad.items():
        why.setdefault(k, f"non-finite value ({val})")
    if why:
        out["undefined"] = why
    return out


def write_outputs(result, out: Path, *, plots: bool = True, written: list | None = None,
                  provenance: dict | None = None) -> dict:
    """Write summary.json, wrench.npz, maps.npz and (optionally) the plots of a RunResult.

    ``provenance`` (:func:`brush_sim.provenance.provenance`) goes into summary.json under that key.
    The paths of the files written are appended to ``written`` when given."""
    out.mkdir(parents=True, exist_ok=True)
    files = [out / "summary.json", out / "wrench.npz"]
    summary = summary_json(result.summary)
    if provenance is not None:
        summary["provenance"] = _jsonable(provenance)
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    np.savez_compressed(out / "wrench.npz", times=result.times, force=result.force, torque=result.torque)
    maps = {}
    g = result.grid
    if result.force_map is not None:
        maps["force_map"] = result.force_map.astype(np.float32)
        maps["pressure"] = (result.force_map / g.node_area).astype(np.float32)
    if result.contact_frequency_map is not None:
        maps["contact_frequency"] = result.contact_frequency_map.astype(np.float32)
    if maps:
        np.savez_compressed(out / "maps.npz", pitch=g.pitch, origin=np.asarray(g.origin), **maps)
        files.append(out / "maps.npz")
    if plots:
        files += plot_run(result, out)
    if written is not None:
        written.extend(files)
    return summary


#: console summary: key, scale from SI, unit shown
_CONSOLE = (("mean_normal_force", 1.0, "N"), ("mean_tangential_force", 1.0, "N"), ("contact_area", 1e6, "mm^2"),
            ("pressure_max", 1e-3, "mN/mm^2"), ("pressure_mean", 1e-3, "mN/mm^2"),
            ("contact_frequency", 1e-3, "kHz"), ("time_step", 1e9, "ns"), ("steps", 1, ""),
            ("wall_time", 1.0, "s"), ("contact_slot_overflow", 1, "slots"), ("window_samples", 1, "samples"))


def summary_lines(summary: dict) -> list[tuple[str, str]]:
    """(name, value with its unit) of the run summary's main figures, for the console."""
    out = []
    for key, scale, unit in _CONSOLE:
        v = summary.get(key)
        if v is None:
            text = "n/a"
        elif isinstance(v, int) or scale == 1 and unit in ("", "slots"):
            text = f"{v} {unit}".strip()
        else:
            text = f"{v * scale:.4g} {unit}"
        out.append((key, text))
    return out


def _crop(grid, *maps, pad: int = 8):
    """Row/col slices around the non-zero part of the maps (the contact zone), with padding."""
    nz = np.zeros(maps[0].shape, bool)
    for m in maps:
        if m is not None:
            nz |= m > 0
    if not nz.any():
        return slice(None), slice(None)
    r, c = np.nonzero(nz)
    return (slice(max(r.min() - pad, 0), r.max() + pad + 1), slice(max(c.min() - pad, 0), c.max() + pad + 1))


def _workpiece_axes(ax) -> None:
    """Axis labels of a map on the workpiece: mm, the origin stated in a caption under the figure."""
    from matplotlib.ticker import MaxNLocator

    ax.set_xlabel("x_b on the plate [mm]")
    ax.set_ylabel("x_a on the plate [mm]")
    ax.xaxis.set_major_locator(MaxNLocator(3))  # a narrow contact zone: few ticks, no overlap
    ax.figure.text(0.01, 0.01, "x_b: brushing direction, x_a: tool axis (round brush); origin: the plate centre "
                   "(round brush: below the spindle axis, in its mid-plane)", fontsize=7, wrap=True)


def plot_run(result, out: Path, *, prefix: str = "") -> list[Path]:
    """PNG plots of a run: force over time, node force map, pressure, contact-frequency map."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = result.summary
    files = []
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.plot(result.times * 1e3, -result.force[:, 1], label="F_n (normal, into the plate) [N]")
    ax.plot(result.times * 1e3, result.force[:, 0], label="F_t (brushing direction) [N]", alpha=0.8)
    w0, w1 = s["window"]
    ax.axvspan(w0 * 1e3, w1 * 1e3, color="0.9", label="averaging window")
    ax.set_xlabel("sim time [ms]")
    ax.set_ylabel("force on the workpiece [N]")
    ax.set_title(f"{s['scene']}: F_n,mu = {s['mean_normal_force']:.3g} N")
    ax.legend(fontsize=8)
    fig.tight_layout()
    files.append(out / f"{prefix}force.png")
    fig.savefig(files[-1], dpi=120)
    plt.close(fig)
    g = result.grid
    if result.force_map is not None:
        rs, cs = _crop(g, result.force_map)
        x0 = g.origin[0] + (cs.start or 0) * g.pitch
        z0 = g.origin[1] + (rs.start or 0) * g.pitch
        sub = result.force_map[rs, cs]
        ext = [x0 * 1e3, (x0 + sub.shape[1] * g.pitch) * 1e3, z0 * 1e3, (z0 + sub.shape[0] * g.pitch) * 1e3]
        for name, data, label in (("force_map", sub * 1e3, "mean node force [mN]"),
                                  ("pressure", sub / g.node_area * 1e-3, "normal pressure p_n [mN/mm^2]")):
            fig, ax = plt.subplots(figsize=(6, 4))
            im = ax.imshow(np.ma.masked_less_equal(data, 0), origin="lower", extent=ext, cmap="viridis",
                           aspect="equal")
            fig.colorbar(im, ax=ax, label=label)
            _workpiece_axes(ax)
            ax.set_title(f"A_c = {(s['contact_area'] or 0) * 1e6:.1f} mm^2\np_max = {(s['pressure_max'] or 0) * 1e-3:.0f} "
                         f"mN/mm^2" if name == "pressure" else "node force map\n(time average)", fontsize=9, loc="left")
            fig.tight_layout(rect=(0, 0.06, 1, 1))  # room for the caption
            files.append(out / f"{prefix}{name}.png")
            fig.savefig(files[-1], dpi=120)
            plt.close(fig)
        if result.contact_frequency_map is not None:
            cf = result.contact_frequency_map[rs, cs]
            fig, ax = plt.subplots(figsize=(6, 4))
            im = ax.imshow(np.ma.masked_less_equal(cf * 1e-3, 0), origin="lower", extent=ext, cmap="magma",
                           aspect="equal")
            fig.colorbar(im, ax=ax, label="contact onsets per node [kHz]")
            _workpiece_axes(ax)
            ax.set_title(f"element-element contact frequency\ntotal {s['contact_frequency'] * 1e-3:.1f} kHz", fontsize=9,
                         loc="left")
            fig.tight_layout(rect=(0, 0.06, 1, 1))
            files.append(out / f"{prefix}contact_frequency.png")
            fig.savefig(files[-1], dpi=120)
            plt.close(fig)
    return files


def _run(args) -> int:
    from brush_sim.dem.model import warp_device
    from brush_sim.dem.run import check_max_time, run_process
    from brush_sim.outputs import output_dir
    from brush_sim.scene import load_scene

    scene = load_scene(args.scene, overrides=args.overrides)
    check_max_time(args.max_time)
    base = Path(args.scene).parent if Path(args.scene).exists() else None
    if args.save_clamps:
        from brush_sim.dem.brush import tool_layout

        lay = tool_layout(scene, base_dir=base)
        np.savez(args.save_clamps, positions=lay.positions, directions=lay.directions)
        print(f"wrote {lay.count} clamps to {args.save_clamps}")
        return 0
    clamps = None
    if args.clamps:
        from brush_sim.errors import UserError

        try:
            data = np.load(args.clamps)
            clamps = (data["positions"], data["directions"])
        except (OSError, KeyError, ValueError) as exc:
            raise UserError(f"--clamps {args.clamps}: expected an .npz with 'positions' and 'directions' ({exc})") from None
    if args.sector:
        from brush_sim.dem.run import sector_plan

        sector_plan(scene, args.sector)  # a too-small sector fails now, not after building the tool
    from brush_sim.dem.run import check_level_options
    from brush_sim.plan import plan_run, refused_with_sector

    refused_with_sector(args.overrides, args.sector)  # e.g. process.dwell, which a sector pass ignores
    realtime = scene.model.fidelity == "realtime"
    if realtime:
        check_level_options(scene, device=args.device, keep_going=args.keep_going)
    else:
        warp_device(args.device)  # an unknown or missing device fails now, before the output folder is made
    out = output_dir(args.out)  # an unusable --out fails now, not after the whole simulation
    plan = plan_run(scene, device=args.device, sector_deg=args.sector, max_time=args.max_time)
    print("\n".join(plan.lines()), flush=True)
    print("building the realtime level (pattern, elastica tables from the cache or the package, else tabulated: "
          "about a minute) ..." if realtime else
          "building the tool and the model (Warp compiles its kernels on the first run on a machine) ...", flush=True)
    from brush_sim.dem.health import HealthError

    try:
        result = run_process(scene, device=args.device, sector_deg=args.sector, max_time=args.max_time,
                             base_dir=base, clamps=clamps, keep_going=args.keep_going)
    except HealthError as exc:  # nothing lost: the guard's report goes where the summary would
        (out / "summary.json").write_text(json.dumps(summary_json({"scene": scene.name, "error": str(exc),
                                                                   "health": exc.report}), indent=2))
        raise
    plots = scene.outputs.plots and not args.no_plots
    if plots:
        try:
            import matplotlib  # noqa: F401
        except ImportError:
            print("matplotlib is not installed: plots skipped")
            plots = False
    written: list[Path] = []
    from brush_sim.provenance import provenance

    prov = provenance(scene=scene, overrides=args.overrides, device=args.device,
                      extra={"command": "brush-sim run", "sector_deg": args.sector, "max_time": args.max_time,
                             "clamps_file": args.clamps, "estimated_wall_time": plan.estimated_wall_time,
                             "keep_going": args.keep_going})
    s = write_outputs(result, out, plots=plots, written=written, provenance=prov)
    for name, value in summary_lines(s):
        print(f"{name:>24}: {value}" + (f"\n{'':>26}({s['undefined'][name]})" if name in s.get("undefined", {}) else ""))
    h = s["health"]
    print(f"{'health':>24}: {h['status']}"
          + "".join(f"\n{'':>26}{w}" for w in h.get("warnings", []) + h.get("violations", [])))
    print(f"{'fidelity':>24}: {s.get('fidelity', 'dem')}"
          + (f" ({s.get('path')} path, real-time factor {s['real_time_factor']:.3g})" if realtime else ""))
    for n in s.get("notes", []):
        print(f"{'note':>24}: {n}")
    print(f"wrote {out}/" + ", ".join(p.name for p in written))
    return 0
