"""`brush-sim bench fidelity [--device cpu|cuda]`: what accuracy costs in time, from the realtime level to
the finest DEM.

The ladder: one factor at a time from a base DEM level (elements per filament, time-step safety
factor, contact geometry capsule vs sphere, inter-filament contact on/off), and the realtime level
(brush_sim.realtime), each run as a sector pass of the seed-1 round brush at full infeed
(brush_sim.dem.run, reduced tool). For every level: wall time, steps, F_n,mu and A_c, and their
change against the finest DEM level of that factor (the realtime level against 20 elements).

Then the realtime level against the stored DEM reference grid (``--reference``, default the seed-1
v_b x a_e grid in brush_sim/realtime/data/seed1_reduced_dem.json, with the command that made it):
errors of F_n,mu, F_t,mu and A_c per point, the calibration points marked; and the real-time factor
of the full tool. Prints the tables, appends them to docs/fidelity.md (``--fidelity-doc``) and the
ladder to docs/benchmarks.md, writes plots (``--plot``, default docs/img/seed1_fidelity.png, and
docs/img/realtime_grid.png). ``--skip-dem`` leaves the DEM ladder out (minutes of CPU).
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
    p.add_argument("--skip-dem", action="store_true", help="no DEM ladder: only the realtime grid and speed")
    p.add_argument("--reference", default=None, metavar="JSON",
                   help="stored DEM reference grid (default: the packaged seed-1 reduced-tool grid)")
    p.add_argument("--fidelity-doc", default="docs/fidelity.md", help="page the tables are appended to")
    p.add_argument("--rtf-time", type=float, default=0.1, help="sim time [s] of each full-tool speed run")
    p.add_argument("--cup", action="store_true",
                   help="only the cup brush: short DEM runs of seed2_cup_brush (--keep-going) against the realtime "
                        "level of the same program, at the penetrations of --cup-infeed")
    p.add_argument("--cup-infeed", default="0.001,0.0001,0.00002", metavar="M[,M...]",
                   help="cup: penetrations [m] (default 0.001,0.0001,0.00002)")
    p.add_argument("--cup-time", type=float, default=0.012,
                   help="cup: sim time [s] of each run (default 0.012: 1 mm at 0.2 m/s, 1 ms dwell, then pass 1)")


def _overrides(args, level: dict) -> list[str]:
    return (["model.fidelity=dem", f"tool.filament_count={args.filaments}",
             f"process.brushing_velocity={args.brushing_velocity}",
             f"process.infeed={args.infeed}", "model.contact_stiffness_factor=0.1", "outputs.contact_frequency=false"]
            + list(args.overrides) + [f"{k}={v}" for k, v in level.items()])


def run(args) -> int:
    from brush_sim.bench._results import append_section, markdown_table
    from brush_sim.dem.run import run_process
    from brush_sim.scene import load_scene

    if args.cup:
        return _cup_section(args)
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
    factors = {} if args.skip_dem else FACTORS
    for factor, (key, levels, finest) in factors.items():
        ref = measure({**BASE, key: finest})
        for lv in levels:
            m = measure({**BASE, key: lv})
            d_fn = (m["fn"] / ref["fn"] - 1.0) * 100 if ref["fn"] else float("nan")
            d_ac = (m["ac"] / ref["ac"] - 1.0) * 100 if ref["ac"] else float("nan")
            mark = " (finest)" if lv == finest else (" (base)" if lv == BASE[key] else "")
            rows.append([factor, f"{lv}{mark}", m["elements"], f"{m['dt'] * 1e9:.1f}", m["steps"], m["wall"],
                         m["wall"] / ref["wall"], m["fn"], d_fn, m["ac"] * 1e6, d_ac])
            plot_rows.append((factor, str(lv), m["wall"] / ref["wall"], d_fn, d_ac))
    if not args.skip_dem:
        from brush_sim.realtime import run_realtime

        ref = measure({**BASE, "model.elements_per_filament": 20})
        scene = load_scene(args.scene, overrides=_overrides(args, BASE))
        r = run_realtime(scene, sector_deg=args.sector, progress=False)
        m = r.summary
        d_fn = (m["mean_normal_force"] / ref["fn"] - 1.0) * 100
        d_ac = (m["contact_area"] / ref["ac"] - 1.0) * 100
        wall = m["wall_time"] + m["build_time"]
        rows.append(["fidelity level", "realtime (vs 20 elements)", "-", f"{m['time_step'] * 1e9:.1f}",
                     int(round(m["sim_time"] / m["time_step"])), wall, wall / ref["wall"], m["mean_normal_force"],
                     d_fn, m["contact_area"] * 1e6, d_ac])
        plot_rows.append(("realtime level", "realtime", wall / ref["wall"], d_fn, d_ac))
    header = ["factor", "level", "elements", "dt [ns]", "steps", "wall [s]", "wall / finest", "F_n,mu [N]",
              "dF_n vs finest [%]", "A_c [mm^2]", "dA_c vs finest [%]"]
    if args.skip_dem:
        return _realtime_sections(args)
    table = markdown_table(header, rows)
    print(table)
    body = (f"Sector {args.sector:g} deg of a {args.filaments}-filament seed-1 tool (same density as the "
            f"scene's pattern), v_b = {args.brushing_velocity:g} m/s, a_e = {args.infeed * 1e3:g} mm, "
            f"f_K = 0.1, one factor at a time from the base (10 elements, s = 0.2, capsule, inter-filament "
            f"on); changes are against the finest level of the same factor.\n\n{table}")
    cmd = f"brush-sim bench fidelity --device {args.device} --sector {args.sector:g} --filaments {args.filaments}"
    body += ("\n\nThe realtime row: brush_sim.realtime with the stored calibration of the scene, wall time "
             "including its construction (tables cached), against the 20-element DEM level. This point (1000 "
             "filaments, 30 m/s, 2 mm) is one of the realtime calibration points (its 10-element DEM run), so the "
             "row shows cost, not validation.")
    append_section("Fidelity: cost vs accuracy (DEM round brush)", body, command=cmd,
                   device=args.device, path=args.results)
    append_section("Ladder: the realtime level and the DEM levels", body, command=cmd, device=args.device,
                   path=args.fidelity_doc, area="Fidelity ladder and realtime level")
    if args.plot:
        _plot(plot_rows, Path(args.plot))
    return _realtime_sections(args)


def _realtime_sections(args) -> int:
    """The realtime level against the stored DEM grid, and its speed on the full tool."""
    import time

    from importlib import resources

    from brush_sim.bench._results import append_section, markdown_table
    from brush_sim.realtime import RealtimeBrush
    from brush_sim.realtime.calibration import DEFAULTS, resolve
    from brush_sim.realtime.fit import compare, load_reference, run_model_point
    from brush_sim.scene import load_scene

    path = args.reference or str(resources.files("brush_sim.realtime").joinpath("data/seed1_reduced_dem.json"))
    ref = load_reference(path)
    scene_name = ref.get("scene", args.scene)
    cal, _ = resolve(None, scene_name)
    cal_points = [tuple(sorted(p["point"].items())) for p in cal.source.get("points", [])]
    rows, worst, plot = [], {"F_n": 0.0, "F_t": 0.0, "A_c": 0.0}, []
    for p in ref["points"]:
        m = run_model_point(scene_name, ref["base_overrides"], p["point"], calibration=cal,
                            sector_deg=ref.get("sector_deg"))
        d = p["dem"]
        err = compare(m, d)
        raw = run_model_point(scene_name, ref["base_overrides"], p["point"], calibration=DEFAULTS,
                              sector_deg=ref.get("sector_deg"))
        err_raw = compare(raw, d)
        qs = run_model_point(scene_name, ref["base_overrides"], p["point"], calibration=cal.with_values(tip_mass=0.0),
                             sector_deg=ref.get("sector_deg"))
        err_qs = compare(qs, d)
        used = tuple(sorted(p["point"].items())) in cal_points
        v = p["point"].get("process.brushing_velocity")
        a = p["point"].get("process.infeed")
        nf = p["point"].get("tool.filament_count", load_scene(scene_name).tool.filament_count)
        rows.append([nf, f"{v:g}", f"{a * 1e3:g}", "calibration" if used else "validation",
                     d["mean_normal_force"], m["mean_normal_force"], err["mean_normal_force"] * 100,
                     d["mean_tangential_force"], m["mean_tangential_force"], err["mean_tangential_force"] * 100,
                     d["contact_area"] * 1e6, m["contact_area"] * 1e6, err["contact_area"] * 100,
                     err_qs["contact_area"] * 100, err_raw["mean_normal_force"] * 100,
                     d.get("wall_time", float("nan")), m["wall_time"] + m["build_time"]])
        if nf == load_scene(scene_name).tool.filament_count:
            plot.append((v, a, err))
        if not used:
            for k, key in (("F_n", "mean_normal_force"), ("F_t", "mean_tangential_force"), ("A_c", "contact_area")):
                worst[k] = max(worst[k], abs(err[key]) * 100)
        print(f"  v_b {v:g} m/s, a_e {a * 1e3:g} mm: F_n {err['mean_normal_force'] * 100:+.1f} %, "
              f"F_t {err['mean_tangential_force'] * 100:+.1f} %, A_c {err['contact_area'] * 100:+.1f} %", flush=True)
    header = ["tool filaments", "v_b [m/s]", "a_e [mm]", "role", "F_n,mu DEM [N]", "F_n,mu realtime [N]", "dF_n [%]",
              "F_t,mu DEM [N]", "F_t,mu realtime [N]", "dF_t [%]", "A_c DEM [mm^2]", "A_c realtime [mm^2]",
              "dA_c [%]", "dA_c without striking [%]", "dF_n uncalibrated [%]", "DEM wall [s]",
              "realtime wall incl. construction [s]"]
    grid_table = markdown_table(header, rows)
    print(grid_table)
    n_val = sum(1 for r in rows if r[3] == "validation")
    within = sum(1 for r in rows if r[3] == "validation" and abs(r[6]) <= 15 and abs(r[9]) <= 15 and abs(r[12]) <= 25)
    every = sum(1 for r in rows if abs(r[6]) <= 15 and abs(r[9]) <= 15 and abs(r[12]) <= 25)
    strike = (f"; striking: tip_mass {cal.tip_mass:.4g} (first mode), strike_restitution {cal.strike_restitution:.3g}, "
              f"strike_damping {cal.strike_damping:.3g} (fitted to A_c), strike_scatter {cal.strike_scatter:.3g}, "
              f"strike_damping_onset {cal.strike_damping_onset:.3g}" if cal.tip_mass > 0 else "; striking off")
    body = (f"Realtime level (brush_sim.realtime, calibration `{scene_name}.calibration.yaml`: force_scale "
            f"{cal.force_scale:.4g}, speed_exponent {cal.speed_exponent:.4g}, speed_exponent_packed "
            f"{cal.speed_exponent_packed:.4g}, stiffening {cal.stiffening:.4g}{strike}, fitted on the points marked "
            f"'calibration') against the stored DEM reference `{Path(path).name}` (made by "
            f"{'; '.join('`' + c + '`' for c in (ref.get('commands') or [ref.get('command')]))} on "
            f"{ref.get('machine')}, {ref.get('date')}), same reduced tool and window (sector "
            f"{ref.get('sector_deg')} deg, base overrides {' '.join(ref['base_overrides'])}).\n\n{grid_table}\n\n"
            f"Validation points within the targets (F_n,mu and F_t,mu 15 %, A_c 25 %): {within} of {n_val} "
            f"(all points: {every} of {len(rows)}); "
            f"largest validation errors: F_n,mu {worst['F_n']:.1f} %, F_t,mu {worst['F_t']:.1f} %, "
            f"A_c {worst['A_c']:.1f} %. 'dA_c without striking': the same calibration with tip_mass 0 (the tips "
            f"kept on the surface). 'dF_n uncalibrated': the quasi-static model with the documented defaults "
            f"(force_scale 1, no speed, packing or striking terms), i.e. the tabulated elastica alone.")
    cmd = "brush-sim bench fidelity" + (" --skip-dem" if args.skip_dem else "") + \
        (f" --reference {args.reference}" if args.reference else "")
    append_section("Realtime level vs DEM over the seed-1 grid (reduced tool)", body, command=cmd,
                   device="cpu", path=args.fidelity_doc, area="Fidelity ladder and realtime level")
    if any("previous" in p for p in ref["points"]):
        _reference_section(ref, path, cmd, args)
    # speed of the full tool
    srows = []
    for v, a in ((10.0, 0.001), (30.0, 0.001), (30.0, 0.003)):
        sc = load_scene(scene_name, overrides=[f"process.brushing_velocity={v}", f"process.infeed={a}"])
        t0 = time.perf_counter()
        b = RealtimeBrush(sc)
        build = time.perf_counter() - t0
        y = -(0.5 * sc.tool.outer_diameter - a)
        b.set_segment(0.0, 0.0, (0.0, y, 0.0), (0.0, y, 0.0))
        b.advance(0.002)
        chunks, t1 = 0, time.perf_counter()
        cpu0 = time.process_time()
        n = 0
        while b.sim_time < 0.002 + args.rtf_time - 1e-9:
            ts, f, q = b.advance(0.001)  # 1 ms chunks, as a live twin advances
            n += len(ts)
            chunks += 1
        wall = time.perf_counter() - t1
        cpu = time.process_time() - cpu0
        srows.append([f"{v:g}", f"{a * 1e3:g}", b.count, b.path, f"{b.dt * 1e6:.1f}", f"{n / args.rtf_time:.0f}",
                      build, wall, args.rtf_time / wall, args.rtf_time / cpu, b.maxima["filaments_in_contact"]])
        print(f"  full tool v_b {v:g}, a_e {a * 1e3:g} mm: RTF {args.rtf_time / wall:.3g}", flush=True)
    sheader = ["v_b [m/s]", "a_e [mm]", "filaments", "path", "dt [us]", "wrench [Hz]", "construction [s]",
               "wall [s]", "RTF (wall)", "RTF (CPU)", "filaments in contact (max)"]
    stable = markdown_table(sheader, srows)
    print(stable)
    import os

    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    sbody = (f"1-min load average at the end {load:.1f} on {os.cpu_count()} cores (shared machine). "
             f"Full {scene_name} tool, plate at full infeed, {args.rtf_time:g} s of sim time advanced in 1 ms chunks "
             f"after 2 ms of run-in; wrench at the scene's sample rate. RTF (CPU) divides by this process's CPU "
             f"time (other work on the shared cores does not inflate it). Construction includes the pattern "
             f"engine, the prebuilt profiles of the fast path and, on a cold cache only, the elastica tables.\n\n{stable}")
    append_section("Realtime level: speed on the full tool", sbody, command=cmd, device="cpu", path=args.fidelity_doc,
                   area="Fidelity ladder and realtime level")
    summary = (f"Realtime level vs DEM (seed-1 reduced grid): validation errors up to F_n,mu {worst['F_n']:.1f} %, "
               f"F_t,mu {worst['F_t']:.1f} %, A_c {worst['A_c']:.1f} % ({within} of {n_val} points within 15/15/25 %); "
               f"full tool RTF {min(r[8] for r in srows):.3g}-{max(r[8] for r in srows):.3g} (wall). Details: "
               f"docs/fidelity.md.")
    append_section("Fidelity: the realtime level (summary)", summary, command=cmd, device="cpu", path=args.results)
    if args.plot:
        _plot_grid(plot, Path(args.plot).with_name("realtime_grid.png"))
    return 0


def _reference_section(ref: dict, path, cmd: str, args) -> None:
    """The stored DEM reference against its previous figures (made before a fix of the DEM)."""
    from brush_sim.bench._results import append_section, markdown_table
    from brush_sim.realtime.fit import FIGURES

    from brush_sim.scene import load_scene

    rows, worst = [], 0.0
    n_scene = load_scene(ref.get("scene", args.scene)).tool.filament_count
    for p in ref["points"]:
        if "previous" not in p:
            continue
        pt, d, o = p["point"], p["dem"], p["previous"]
        ch = [(d[k] / o[k] - 1.0) * 100 for k in FIGURES]
        worst = max(worst, *(abs(c) for c in ch))
        rows.append([pt.get("tool.filament_count", n_scene), f"{pt['process.brushing_velocity']:g}",
                     f"{pt['process.infeed'] * 1e3:g}", o["mean_normal_force"], d["mean_normal_force"], ch[0],
                     o["mean_tangential_force"], d["mean_tangential_force"], ch[1], o["contact_area"] * 1e6,
                     d["contact_area"] * 1e6, ch[2], d.get("wall_time", float("nan"))])
    header = ["tool filaments", "v_b [m/s]", "a_e [mm]", "F_n,mu before [N]", "F_n,mu now [N]", "change [%]",
              "F_t,mu before [N]", "F_t,mu now [N]", "change [%]", "A_c before [mm^2]", "A_c now [mm^2]",
              "change [%]", "DEM wall now [s]"]
    body = (f"The DEM reference `{Path(path).name}` rerun with the commands it records (`--jobs 1`; commit "
            f"{ref.get('git_commit', '?')[:7]}, {ref.get('machine')}, {ref.get('date')}) against its figures from "
            f"before the friction fix (commit {ref.get('previous_commit')}: the contact law's tangential stiffness, "
            f"brush_sim/dem/contacts.py `tangential_stiffness`). Largest change {worst:.1f} %: the references were "
            f"not stale; the rerun figures are the reference now.\n\n{markdown_table(header, rows)}")
    append_section("DEM reference before and after the friction fix", body, command=cmd, device="cpu",
                   path=args.fidelity_doc, area="Fidelity ladder and realtime level")


def _cup_section(args) -> int:
    """The cup brush on the DEM (--keep-going) and on the realtime level, same program (one command path)."""
    import time

    from brush_sim.bench._results import append_section, markdown_table
    from brush_sim.dem.run import run_process
    from brush_sim.scene import load_scene

    # seed 2's brass-steel friction (the scene slides its tips at 0.15: docs/stability.md)
    base = ["outputs.force_map=true", "process.feed_rate=0.2", "process.start_gap=0", "process.dwell=0.001",
            "model.friction_workpiece=0.44"]
    rows, pairs = [], []
    for pen in [float(v) for v in args.cup_infeed.split(",")]:
        for inter in ("on", "off"):
            out = {}
            for level in ("dem", "realtime"):
                if level == "realtime" and inter == "off":
                    out[level] = pairs[-1][1]  # the realtime level has no element-element contact: same run
                    continue
                ov = base + [f"process.infeed={pen}", f"effects.inter_filament_contact={inter}",
                             f"model.fidelity={level}"]
                t0 = time.perf_counter()
                import warnings

                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    r = run_process(load_scene("seed2_cup_brush", overrides=ov), max_time=args.cup_time, progress=False,
                                    keep_going=level == "dem")
                s = r.summary
                h = s["health"]
                out[level] = {"fn": s["mean_normal_force"], "ft": s["mean_tangential_force"],
                              "ac": s.get("contact_area"), "wall": s["wall_time"], "total": time.perf_counter() - t0,
                              "window": s["window"], "rtf": s["real_time_factor"],
                              "violations": len(h.get("violations", [])), "status": h["status"],
                              "stress": (h.get("maxima") or {}).get("stress"), "steps": s["steps"]}
                print(f"  cup {pen * 1e3:g} mm, inter-filament {inter}, {level}: F_n {s['mean_normal_force']:.4g} N, "
                      f"F_t {s['mean_tangential_force']:.4g} N, A_c {(s.get('contact_area') or 0) * 1e6:.4g} mm^2",
                      flush=True)
            pairs.append((out["dem"], out["realtime"]))
            d, m = out["dem"], out["realtime"]
            for level, v in (("DEM", d), ("realtime", m)):
                rows.append([f"{pen * 1e3:g}", inter, level, f"{v['window'][0] * 1e3:.3g}", v["fn"], v["ft"],
                             v["ft"] / v["fn"], v["ac"] * 1e6,
                             f"{v['stress'] / 1e6:.4g}" if v.get("stress") else "-",
                             f"{v['status']} ({v['violations']} violations)" if level == "DEM" else
                             "no calibration (defaults)", v["steps"], v["wall"], v["rtf"]])
            rows.append([f"{pen * 1e3:g}", inter, "realtime / DEM", "", m["fn"] / d["fn"], m["ft"] / d["ft"],
                         (m["ft"] / m["fn"]) / (d["ft"] / d["fn"]), m["ac"] / d["ac"], "", "", "", "", ""])
    header = ["penetration [mm]", "inter-filament contact", "level", "window from [ms]", "F_n,mu [N]", "F_t,mu [N]",
              "F_t/F_n", "A_c [mm^2]", "max rod stress [MPa]", "health", "steps", "wall [s]", "RTF"]
    table = markdown_table(header, rows)
    print(table)
    scales = [d["fn"] / m["fn"] for d, m in pairs]
    body = (f"seed2_cup_brush (36 brass rods, 300 rpm, 0.15 m/s pass) with `--set {' --set '.join(base)}` and the "
            f"penetration, {args.cup_time * 1e3:g} ms of sim time: down at 0.2 m/s from the surface, 1 ms dwell, then "
            f"the start of pass 1; means over pass 1 from its start ('window from') to the end (`--max-time` cuts the "
            f"window); wall: the run's, without the build. DEM with `--keep-going` (its health guard records the rods past the brass yield strength of "
            f"450 MPa, docs/stability.md), the realtime level (general path, documented defaults: the cup has no "
            f"stored calibration) through the same `run_process` with `model.fidelity=realtime`. The realtime level "
            f"has no element-element contact, so its row is the same for both settings.\n\n{table}\n\n"
            f"DEM over realtime F_n,mu: {min(scales):.3g} to {max(scales):.3g}.")
    cmd = f"brush-sim bench fidelity --cup --cup-infeed {args.cup_infeed} --cup-time {args.cup_time:g}"
    append_section("Realtime level vs DEM: the cup brush (seed 2)", body, command=cmd, device="cpu",
                   path=args.fidelity_doc, area="Fidelity ladder and realtime level")
    return 0


def _plot_grid(points, path: Path) -> None:
    """Errors of the realtime level per grid point: F_n,mu, F_t,mu, A_c, with the target bands."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path.parent.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.8), sharey=False)
    for ax, key, label, band in ((axes[0], "mean_normal_force", "F_n,mu", 15), (axes[1], "mean_tangential_force",
                                  "F_t,mu", 15), (axes[2], "contact_area", "A_c", 25)):
        for v in sorted({p[0] for p in points}):
            pts = sorted((a, e[key] * 100) for vv, a, e in points if vv == v)
            ax.plot([a * 1e3 for a, _ in pts], [e for _, e in pts], "o-", label=f"v_b {v:g} m/s")
        ax.axhspan(-band, band, color="C2", alpha=0.12, label=f"target +-{band} %")
        ax.axhline(0, color="k", lw=0.5)
        ax.set_xlabel("a_e [mm]")
        ax.set_ylabel(f"{label}: realtime vs DEM [%]")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle("Realtime level vs DEM, seed-1 grid (reduced tool)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _plot(rows, path: Path) -> None:
    """Two panels: |change of F_n,mu| and |change of A_c| vs finest, over relative wall time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path.parent.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharex=True)
    names = list(FACTORS) + ["realtime level"]
    style = {f: (m, c) for f, m, c in zip(names, "osD^*", ("C0", "C1", "C2", "C3", "C4"))}
    for ax, col, label in ((axes[0], 3, "|F_n,mu change vs finest| [%]"), (axes[1], 4, "|A_c change vs finest| [%]")):
        for factor in names:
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
    fig.suptitle("Fidelity: cost vs accuracy (DEM factors one at a time, and the realtime level)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
