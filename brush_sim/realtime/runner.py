"""`run_realtime`: a scene's motion program on the realtime level, summarized as the DEM's run_process does.

Same program, reduced-tool plan (``sector_deg``: the sector's filaments, the plate at full infeed
from t = 0, means while the sector covers the contact zone; brush_sim.dem.run.sector_plan), window
and summary keys as :func:`brush_sim.dem.run.run_process`, so the two levels compare point by point.
"""

from __future__ import annotations

import time as _time

import numpy as np

__all__ = ["run_realtime", "CHUNK"]

CHUNK = 0.002  #: [s] sim time per advance call (progress bar granularity)

_LAYOUTS: dict = {}  # the scene's full clamp layout by tool settings (pattern generation takes seconds)


def _scene_clamps(scene, base_dir):
    """(positions, directions) of the scene's full tool, memoized per tool settings in this process."""
    import json

    from brush_sim.dem.brush import tool_layout

    key = (json.dumps(scene.tool.model_dump(mode="json"), sort_keys=True), str(base_dir))
    if key not in _LAYOUTS:
        if len(_LAYOUTS) > 8:
            _LAYOUTS.clear()
        lay = tool_layout(scene, base_dir=base_dir)
        _LAYOUTS[key] = (lay.positions, lay.directions)
    return _LAYOUTS[key]


def run_realtime(scene, *, sector_deg: float | None = None, clamps=None, calibration=None, base_dir=None,
                 progress: bool = True, max_time: float | None = None):
    """Run ``scene``'s program (or the reduced sector pass) on the realtime level; a
    :class:`brush_sim.dem.run.RunResult` with ``summary['fidelity'] = 'realtime'``."""
    from brush_sim.dem.brush import tool_layout
    from brush_sim.runs import RunResult, check_max_time, sector_plan
    from brush_sim.dem.sensors import contact_metrics
    from brush_sim.process import MotionProgram, program_from_scene
    from brush_sim.realtime.model import RealtimeBrush

    check_max_time(max_time)
    full = program_from_scene(scene)
    plan = sector_plan(scene, sector_deg) if sector_deg else None
    if plan is not None:
        t0, _ = full.dwell_window
        p = full.position(t0)
        prog = MotionProgram(name="sector_pass_at_full_infeed", times=(0.0, plan.end_time),
                             positions=(tuple(p), tuple(p)), phases=("dwell",),
                             spindle_speed_rad_s=full.spindle_speed_rad_s, surface_normal=full.surface_normal,
                             orientation_xyzw=full.orientation_xyzw, tip_envelope=full.tip_envelope,
                             analysis_windows=(("dwell",) + plan.window,))
        lay = tool_layout(scene, clamps=clamps if clamps is not None else _scene_clamps(scene, base_dir),
                          sector=plan.sector, base_dir=base_dir)
        clamps = (lay.positions, lay.directions)
        full_count = lay.full_count
    else:
        prog = full
        if clamps is None:
            clamps = _scene_clamps(scene, base_dir)
        full_count = len(clamps[0])
    wall0 = _time.perf_counter()
    brush = RealtimeBrush(scene, clamps=clamps, calibration=calibration, base_dir=base_dir)
    build = _time.perf_counter() - wall0
    brush.set_spindle_speed(prog.spindle_speed_rad_s)
    w0, w1, end, notes, early = prog.run_window(max_time)
    times = np.asarray(prog.times, float)
    edges = sorted({0.0, min(w0, end), w1, end} | {float(t) for t in times if t < end})
    bar = None
    if progress:
        try:
            from tqdm import tqdm

            bar = tqdm(total=end, unit="s(sim)", bar_format="{l_bar}{bar}| {n:.4f}/{total:.4f} s sim "
                                                            "[{elapsed}<{remaining}{postfix}]")
        except ImportError:
            bar = None
    ts, fs, qs = [], [], []
    wall_run = 0.0
    for a, b in zip(edges[:-1], edges[1:]):
        i = int(np.clip(np.searchsorted(times, a, side="right") - 1, 0, max(len(times) - 2, 0)))
        if len(times) > 1:
            brush.set_segment(times[i], times[i + 1], prog.positions[i], prog.positions[i + 1])
        else:
            brush.set_segment(0.0, 0.0, prog.positions[0], prog.positions[0])
        brush.set_window(w0 <= a < w1)
        while brush.sim_time < b - 0.5 * brush.dt:
            step = min(CHUNK, b - brush.sim_time)
            c0 = _time.perf_counter()
            t, f, q = brush.advance(step)
            wall = _time.perf_counter() - c0
            wall_run += wall
            ts.append(t), fs.append(f), qs.append(q)
            if bar is not None:
                bar.update(min(step, bar.total - bar.n))
                bar.set_postfix_str(f"RTF {step / max(wall, 1e-9):.2f}")
    if bar is not None:
        bar.close()
    if not ts:  # a run shorter than half a step
        ts, fs, qs = [np.zeros(0)], [np.zeros((0, 3))], [np.zeros((0, 3))]
    times_s, force, torque = np.concatenate(ts), np.concatenate(fs), np.concatenate(qs)
    in_win = (times_s > w0) & (times_s <= w1 + 1e-12)
    sign = 1.0 if brush.omega >= 0 else -1.0
    fn, ft = -force[:, 1], sign * force[:, 0]
    fmap = brush.force_map() if brush.map_on else None
    metrics = contact_metrics(fmap, brush.grid.node_area) if fmap is not None else {}
    sim_time = brush.sim_time
    n_win = int(in_win.sum())
    undefined = {}
    if not n_win:
        why = early or f"no wrench sample fell in the averaging window [{w0:.6g}, {w1:.6g}] s"
        undefined.update(mean_normal_force=why, mean_tangential_force=why)
    health = brush.health
    health.setdefault("violations", [])  # the DEM guard's key: none here (the model stops on a non-finite result)
    summary = {
        "scene": scene.name,
        "fidelity": "realtime",
        "device": "cpu",
        "mean_normal_force": float(fn[in_win].mean()) if n_win else float("nan"),
        "mean_tangential_force": float(ft[in_win].mean()) if n_win else float("nan"),
        "contact_area": metrics.get("contact_area"),
        "pressure_max": metrics.get("pressure_max"),
        "pressure_mean": metrics.get("pressure_mean"),
        "time_step": brush.dt,
        "steps": int(brush._k),
        "sim_time": sim_time,
        "wall_time": wall_run,
        "build_time": build,
        "real_time_factor": sim_time / max(wall_run, 1e-12),
        "filament_evaluations": brush.eval_count,
        "window": [w0, w1],
        "window_samples": n_win,
        "wrench_sample_rate": 1.0 / brush.sample_interval,
        "program": prog.name,
        "spindle_speed": float(prog.spindle_speed_rad_s),
        "path": brush.path,
        "filament_count": brush.count,
        "calibration": brush.calibration.as_dict(),
        "health": health,
        "notes": notes,
        "undefined": undefined,
        "reduced": None if plan is None else {
            "sector_deg": float(sector_deg), "filaments": brush.count, "of_full_tool": full_count,
            "note": "sector of the full pattern (same density); plate at full infeed from t=0 (approach "
                    "skipped), means while the sector covers the whole contact zone"},
    }
    return RunResult(summary=summary, times=times_s, force=force, torque=torque, force_map=fmap,
                     grid=brush.grid, extra={"brush": brush})
