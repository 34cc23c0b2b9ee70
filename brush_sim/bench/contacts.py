"""`brush-sim bench contacts`: the DEM substep, per kernel, before and after.

Variants: ``csr`` (the seed-1 tool with the CSR pair list, :class:`brush_sim.dem.contacts.FilamentContacts`),
``slots`` (the per-element slot table it replaced, ``SlotFilamentContacts``), ``off`` (the seed-1 tool
with inter-filament contact off: plate only) and ``cup`` (the seed-2 cup brush, launch-latency
bound). Each runs in every ``--sequences`` entry: ``folded`` (the substep now: per-element terms in
the rod kernels, one one-thread step-end kernel, docs/gpu.md) and ``separate`` (one kernel per term,
the sequence before), so one GPU session times before and after side by side.

Per row: the scene is built (construction time), the motion program runs through the approach
(``--skip-approach``: not, for dry runs) and ``--warm-dwell`` s of dwell (the contact phase is then
populated), then ``--steps`` substeps are timed with graphs (one long run, synchronized; the
health guard's check per chunk is part of it) and ``--profile-steps`` without graphs under
``wp.timing_begin`` (CUDA only) for the per-kernel breakdown. Also: the kernel launches per substep
in the captured graph (`launches_per_step`, counted from the outside), the health check's own cost
per chunk, and the floor: the bytes a step must move (every array a kernel touches read once,
written once: `step_bytes`) over the device-to-device copy bandwidth.

Prints markdown tables and appends a dated section to docs/benchmarks.md. On a GPU machine:
``PYTHONPATH=<warp site>:$PWD python -m brush_sim.bench.contacts --device cuda`` (docs/gpu.md).
"""

from __future__ import annotations

import json
import time
from collections import defaultdict

import numpy as np

NAME = "contacts"
HELP = "DEM substep of the seed-1 tool and the cup brush: us/step, launches, per-kernel time, folded vs separate"

VARIANTS = ("csr", "csr-gather", "csr-scan", "slots", "off", "cup", "sector", "sector-gather", "sector-scan")
SEQUENCES = ("folded", "separate")


def add_arguments(p) -> None:
    p.add_argument("--device", default="cpu", help="cpu or cuda (default cpu)")
    p.add_argument("--variants", default="csr,off,cup",
                   help="comma list of csr, csr-gather, csr-scan, slots, off, cup, sector, sector-gather, "
                        "sector-scan (default csr,off,cup); csr/sector: the pair list with the refresh rebuild, "
                        "-gather: full one-pass rebuilds, -scan: the two-pass rebuild before; sector: a --sector "
                        "deg sector of the seed-1 tool passing the plate at full infeed (CPU-sized, no approach)")
    p.add_argument("--sector", type=float, default=40.0, help="sector variants: sector [deg] (default 40)")
    p.add_argument("--refresh-fraction", type=float, default=None,
                   help="refresh route: re-reference elements that moved more than this fraction of the rebuild "
                        "trigger (default: FilamentContacts.refresh_fraction)")
    p.add_argument("--rebuild-steps", type=int, default=256,
                   help="substeps without graphs whose pair-list rebuilds are timed one by one (default 256)")
    p.add_argument("--sequences", default="folded,separate",
                   help="comma list of folded (the substep now), separate (one kernel per term, before)")
    p.add_argument("--skip-approach", action="store_true", help="time from t = 0 (a dry run; no contact phase)")
    p.add_argument("--block-dim", type=int, default=256, help="threads per block of the rod kernels (default 256)")
    p.add_argument("--velocity", type=float, default=30.0, help="v_b [m/s] (default 30)")
    p.add_argument("--infeed", type=float, default=0.001, help="a_e [m] (default 0.001)")
    p.add_argument("--steps", type=int, default=20000, help="timed substeps with graphs (default 20000)")
    p.add_argument("--profile-steps", type=int, default=256, help="substeps under wp.timing (CUDA, default 256)")
    p.add_argument("--warm-dwell", type=float, default=0.001, help="dwell simulated before timing [s]")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="extra scene override")
    p.add_argument("--json", default=None, help="also write the rows as JSON here")


def _scene(args, variant):
    from brush_sim.scene import load_scene

    variant = variant.split("-")[0]
    if variant == "cup":  # seed 2's own process (brush_sim/scenes/seed2_cup_brush.yaml)
        return load_scene("seed2_cup_brush", overrides=list(args.set))
    ov = [f"process.brushing_velocity={args.velocity:g}", f"process.infeed={args.infeed:g}", *args.set]
    if variant == "off":
        ov.append("effects.inter_filament_contact=off")
    return load_scene("seed1_round_brush", overrides=ov)


def sector_pass(scene, sector_deg: float):
    """Sector and program of a reduced run of ``scene`` (brush_sim.runs.sector_plan): the sector's
    leading edge at the contact-zone entry at t = 0, the plate held at full infeed."""
    from brush_sim.process import MotionProgram, program_from_scene
    from brush_sim.runs import sector_plan

    plan = sector_plan(scene, sector_deg)
    full = program_from_scene(scene)
    p = tuple(full.position(full.dwell_window[0]))
    prog = MotionProgram(name="sector_pass_at_full_infeed", times=(0.0, plan.end_time), positions=(p, p),
                         phases=("dwell",), spindle_speed_rad_s=full.spindle_speed_rad_s,
                         surface_normal=full.surface_normal, orientation_xyzw=full.orientation_xyzw,
                         tip_envelope=full.tip_envelope, analysis_windows=(("dwell",) + plan.window,))
    return plan.sector, prog


def _simulation(scene, variant, device, sequence="folded", sector_deg: float = 40.0):
    from brush_sim.dem.contacts import GatherFilamentContacts, ScanFilamentContacts, SlotFilamentContacts
    from brush_sim.dem.run import Simulation

    # the cup's rods pass the brass yield at first contact (docs/stability.md): recorded, not stopped
    kw = dict(device=device, fold=sequence == "folded", keep_going=variant == "cup")
    if variant.startswith("sector"):
        kw["sector"], kw["program"] = sector_pass(scene, sector_deg)
    cls = {"slots": SlotFilamentContacts, "scan": ScanFilamentContacts,
           "gather": GatherFilamentContacts}.get(variant.split("-")[-1])
    if cls is None:
        return Simulation(scene, **kw)

    class VariantSimulation(Simulation):
        def _filament_contacts(self, _cls):
            return super()._filament_contacts(cls)

    return VariantSimulation(scene, **kw)




_CENSUS = None


def _census_kernel():
    """Warp kernel counting what one rebuild's grid walk tests (built on first use)."""
    global _CENSUS
    if _CENSUS is not None:
        return _CENSUS
    import warp as wp

    from brush_sim.dem import kernels_contact as kc

    @wp.kernel
    def pair_census_kernel(grid: wp.uint64, element_filament: wp.array(dtype=wp.int32),
                           element_index: wp.array(dtype=wp.int32), element_kinematic: wp.array(dtype=wp.int32),
                           centers_hub: wp.array(dtype=wp.vec3), query_radius: float, cell_inv: float,
                           shell: int, moved: wp.array(dtype=wp.int32), pair_mask: int, out: wp.array(dtype=wp.int32)):
        tid = wp.tid()
        per = 27
        if shell == 1:
            per = 14
        i = tid / per
        k = tid - per * i
        if shell == 2:  # refresh: the walks of the moved elements
            if moved[i] == 0:
                return
        c_i = centers_hub[i]
        walk = kc.grid_cell(c_i, cell_inv)
        query = kc.cell_query(grid, c_i, query_radius, k)
        if shell == 1:
            k = k + 13
            walk = walk + wp.vec3i(k % 3 - 1, (k / 3) % 3 - 1, k / 9 - 1)
            cell = 1.0 / cell_inv
            at = wp.vec3(float(walk[0]) + 0.5, float(walk[1]) + 0.5, float(walk[2]) + 0.5) * cell
            query = wp.hash_grid_query(grid, at, 0.25 * cell)
        j = int(0)
        visits = int(0)
        upper = int(0)
        sphere = int(0)
        segment = int(0)
        while wp.hash_grid_query_next(query, j):
            visits += 1
            if shell == 2:
                if j == i or (j < i and moved[j] != 0):
                    continue
            elif shell == 0 or k == 13:
                if j <= i:
                    continue
            if shell == 1:
                cj = kc.grid_cell(centers_hub[j], cell_inv)
                if cj[0] != walk[0] or cj[1] != walk[1] or cj[2] != walk[2]:
                    continue
            upper += 1
            if wp.length(c_i - centers_hub[j]) > query_radius:
                continue
            sphere += 1
            if element_filament[j] == element_filament[i]:
                if (pair_mask & 2) == 0 or wp.abs(element_index[j] - element_index[i]) <= 1:
                    continue
            elif (pair_mask & 1) == 0:
                continue
            if element_kinematic[i] != 0 and element_kinematic[j] != 0:
                continue
            segment += 1
        wp.atomic_add(out, 0, visits)
        wp.atomic_add(out, 1, upper)
        wp.atomic_add(out, 2, sphere)
        wp.atomic_add(out, 3, segment)

    _CENSUS = pair_census_kernel
    return _CENSUS


def rebuild_census(fc, model) -> dict[str, int]:
    """What the grid walk of one rebuild of ``fc`` (a FilamentContacts, grid built) tests, from the
    state of its last rebuild: candidates visited in the 27 cells of every element (``visits``),
    of them with j > i (``upper``; gather route: its 14-cell half shell, ``upper`` the candidates
    it owns; refresh route: the walks of the elements the last rebuild re-referenced, ``upper``
    the candidates each pair's walk takes), within the query radius of the centres (``sphere``: the
    segment test and the pair kinds' loads follow only for these in the one-pass route; the
    two-pass route loads the kinds first), of the kinds searched (``segment``: segment distances
    computed), and the pairs listed."""
    import warp as wp

    route = getattr(fc, "rebuild_route", "scan")
    shell = {"scan": 0, "gather": 1, "refresh": 2}[route]
    per = 14 if shell == 1 else 27
    moved = fc.moved if shell == 2 else wp.zeros(1, dtype=wp.int32, device=fc.device)
    out = wp.zeros(4, dtype=wp.int32, device=fc.device)
    wp.launch(_census_kernel(), dim=per * fc.n,
              inputs=[fc.grid.id, model.element_filament, model.element_index, model.element_kinematic,
                      fc.centers_hub, float(fc.query_radius), float(np.float32(1.0) / np.float32(fc.query_radius)),
                      shell, moved, int(fc.settings.pair_mask)],
              outputs=[out], device=fc.device)
    v = out.numpy()
    return {"visits": int(v[0]), "upper": int(v[1]), "sphere": int(v[2]), "segment": int(v[3]),
            "listed": len(fc.pairs()[0]) - fc.pinned,
            "walk_threads": 27 * fc.moved_stride if shell == 2 else per * fc.n,
            "walks": 2 if shell == 0 else 1, "scan_length": (27 if shell == 0 else 1) * fc.n}


def rebuild_profile(sim, fc, steps: int = 256) -> dict[str, float]:
    """Wall time [us] of the pair-list rebuilds of ``fc`` (a FilamentContacts of ``sim``) that
    happen in ``steps`` further substeps run without graphs (so that each rebuild is a host call),
    and of each operation in them (kernel name, grid build, scan): medians over those rebuilds,
    each operation timed alone between device synchronizes (on CUDA a kernel then carries its
    launch latency; the per-kernel table from wp.timing has the kernels' own time). A rebuild
    from the state reached is added if none happened. ``moved``: elements re-referenced per
    rebuild (the refresh route; all of them in the others)."""
    import warp as wp

    dev = fc.device
    ops: dict[str, list[float]] = defaultdict(list)
    totals: list[float] = []
    moved: list[int] = []
    launch, scan, build, rebuild = wp.launch, wp.utils.array_scan, fc.grid.build, fc._rebuild

    def timed(name, fn, *a, **k):
        wp.synchronize_device(dev)
        t0 = time.perf_counter()
        r = fn(*a, **k)
        wp.synchronize_device(dev)
        ops[name].append(time.perf_counter() - t0)
        return r

    def t_launch(kernel, *a, **k):
        return timed(getattr(kernel, "key", str(kernel)), launch, kernel, *a, **k)

    def t_rebuild(model, state):
        wp.synchronize_device(dev)
        t0 = time.perf_counter()
        try:
            wp.launch = t_launch
            wp.utils.array_scan = lambda *a, **k: timed("array_scan", scan, *a, **k)
            fc.grid.build = lambda *a, **k: timed("hash_grid_build", build, *a, **k)
            rebuild(model, state)
            wp.synchronize_device(dev)
        finally:
            wp.launch, wp.utils.array_scan = launch, scan
            del fc.grid.build
        totals.append(time.perf_counter() - t0)
        moved.append(int(fc.moved.numpy().sum()) if fc.rebuild_route == "refresh" else fc.n)

    for _ in range(2):  # warm: load the modules
        rebuild(sim.model, sim.state)
    use = sim.solver.use_graphs
    try:
        fc._rebuild = t_rebuild
        sim.solver.use_graphs = False
        sim.advance_steps(steps)
        if not totals:
            t_rebuild(sim.model, sim.state)
    finally:
        sim.solver.use_graphs = use
        del fc._rebuild
    out = {k: float(np.median(v)) * 1e6 for k, v in ops.items()}
    out["rebuild"] = float(np.median(totals)) * 1e6
    out["profiled_rebuilds"] = len(totals)
    out["moved"] = float(np.mean(moved))
    return out


_NOT_OPS = ("rebuild", "profiled_rebuilds", "moved")


def rebuild_line(r: dict) -> str:
    """One line per row: rebuilds per 1000 substeps, tests and us per rebuild, us per substep."""
    c, ops = r["rebuild_census"], r["rebuild_ops_us"]
    per_k = 1000.0 * r["rebuilds"] / max(r["steps"], 1)
    walk = ", ".join(f"{k.split('_kernel')[0]} {v:.0f}" for k, v in ops.items() if k not in _NOT_OPS)
    return (f"  rebuild [{r['rebuild_route']}]: {per_k:.1f} rebuilds/1000 steps, {ops['rebuild']:.0f} us/rebuild "
            f"({walk}), {per_k * ops['rebuild'] / 1000.0:.2f} us/step amortized; per rebuild "
            f"{c['walks']} x {c['walk_threads']} walk threads, {c['visits']} visits, {c['upper']} with j > i, "
            f"{c['sphere']} in the centre sphere, {c['segment']} segment tests, {c['listed']} listed; scan over "
            f"{c['scan_length']}; {ops['moved']:.0f} elements re-referenced per rebuild ({ops['profiled_rebuilds']} "
            f"rebuilds timed)")


def rebuild_table(rows: list[dict], markdown_table) -> str:
    head = ["variant", "route", "rebuilds/1000 steps", "us/rebuild", "us/step (amortized)", "walks x threads",
            "visits", "j > i", "in sphere", "segment tests", "listed", "scan length", "moved/rebuild",
            "rebuilds timed", "operations [us]"]
    t = []
    for r in rows:
        c, ops = r["rebuild_census"], r["rebuild_ops_us"]
        per_k = 1000.0 * r["rebuilds"] / max(r["steps"], 1)
        t.append([r["variant"], r["rebuild_route"], per_k, ops["rebuild"], per_k * ops["rebuild"] / 1000.0,
                  f"{c['walks']} x {c['walk_threads']}", c["visits"], c["upper"], c["sphere"], c["segment"],
                  c["listed"], c["scan_length"],
                  ops["moved"], ops["profiled_rebuilds"],
                  "; ".join(f"{k.split('_kernel')[0]} {v:.0f}" for k, v in ops.items() if k not in _NOT_OPS)])
    return markdown_table(head, t)


def step_bytes(sim, listed_pairs: int, touching_pairs: float) -> dict[str, float]:
    """Bytes one substep must move through device memory if every array a kernel touches is read
    once and written once (float32/int32, vec3 12 B, quat 16 B): the count behind the floor.

    Separate sequence: the rod kernel, the plate kernel (which reads the element state again and
    adds into f/t), the rebuild check (the state again) and the pair kernels. Folded: the plate
    term and the check read what the rod kernel loads anyway; they add the radius, mass (read by
    the few touching elements only, counted for all), the workpiece history and the check's
    reference ends; nothing is added into f/t for them, and when nothing else adds into f/t either
    (plate only) the rod kernel neither reads nor clears them (``Solver.terms.accumulate``)."""
    n = sim.model.element_count
    state = 12 + 12 + 16 + 12 + 12  # x, x_residual, q, v, w
    rod = 4 + 4 + 12 + 12 + 4 + 12 + 16 + 16 + 16  # flags, inv mass, inertia, inv inertia, h, rest x/q, k, c
    shape = 12 + 16 + 12 + 12 + 4 + 4 + 4 + 4  # x, q, v, w, r, h, m, tip flag
    history = 4 + 4 + 12  # workpiece contact: active, delta0, xi
    fc = sim.filament_contacts
    folded = getattr(sim, "fold", False)
    out = {"step_filaments": n * (state + rod + state)}
    if sim.solver.terms.accumulate:
        out["step_filaments"] += n * (24 + 24)  # f, t read and cleared
    if folded:
        out["step_filaments"] += n * (4 + 4 + history)  # radius, mass, workpiece history
        if fc is not None and getattr(fc, "folded", False):
            out["step_filaments"] += n * 24  # reference ends of the rebuild check
    else:
        out["workpiece_contact"] = n * (shape + 4 + history + 24)  # + filament id, f/t
    if fc is not None:
        if not getattr(fc, "folded", False):
            out["pair_check"] = n * (12 + 16 + 4 + 24)  # x, q, h, refs
        per_touch = 4 + 12 + 4  # delta0, xi, touch stamp (read + write)
        out["pair_contact"] = (n * (shape + 24) + listed_pairs * 8 + touching_pairs * 2 * per_touch)
    return out


def launches_per_step(sim) -> dict[str, float]:
    """Kernel launches per substep in the graph the solver replays (kernel name -> count), counted
    from the outside (brush_sim.dem.solver.count_launches) while one graph is captured again.
    ``capture_if`` and ``memset`` entries are CPU graph nodes only (on CUDA the rebuild check is
    read between graph replays and nothing is cleared per substep)."""
    from brush_sim.dem.solver import count_launches

    solver = sim.solver
    if not solver.use_graphs:
        return {}
    with count_launches() as counts:
        solver._graphs.clear()
        if solver._graph(sim.state, sim.control) is None:
            return {}
    return {k: v / solver.graph_steps for k, v in sorted(counts.items())}


def kernel_count(launches: dict[str, float]) -> float:
    """Kernels per substep of a `launches_per_step` record (conditional and memset nodes aside)."""
    return sum(v for k, v in launches.items() if k not in ("capture_if", "memset"))


def health_check_ms(sim, repeats: int = 5) -> float:
    """Wall time [ms] of one health check (one device reduction and a few host reads), as the run
    does it after every chunk of brush_sim.dem.run.CHECK_STEPS substeps."""
    import warp as wp

    empty_t, empty_f = np.zeros(0), np.zeros((0, 3))
    sim.guard.check(empty_t, empty_f)  # warm
    wp.synchronize_device(sim.device)
    t0 = time.perf_counter()
    for _ in range(repeats):
        sim.guard.check(empty_t, empty_f)
    wp.synchronize_device(sim.device)
    return (time.perf_counter() - t0) / repeats * 1e3


def bandwidth(device) -> float:
    """Device-to-device copy bandwidth [B/s]: bytes read plus written over the median time."""
    import warp as wp

    if not wp.get_device(device).is_cuda:
        return float("nan")
    n = 64 * 1024 * 1024  # 256 MB of float32
    a = wp.zeros(n, dtype=float, device=device)
    b = wp.zeros(n, dtype=float, device=device)
    a.fill_(1.0)
    times = []
    for _ in range(12):
        wp.synchronize_device(device)
        t0 = time.perf_counter()
        wp.copy(b, a)
        wp.synchronize_device(device)
        times.append(time.perf_counter() - t0)
    return 2.0 * n * 4 / float(np.median(times[2:]))


def _profile(sim, steps: int) -> dict[str, float]:
    """us per substep per kernel name, from wp.timing without graphs (CUDA only)."""
    import warp as wp

    if not wp.get_device(sim.device).is_cuda or steps <= 0:
        return {}
    use = sim.solver.use_graphs
    sim.solver.use_graphs = False
    wp.synchronize_device(sim.device)
    wp.timing_begin(cuda_filter=wp.TIMING_KERNEL)
    sim.advance_steps(steps)
    wp.synchronize_device(sim.device)
    res = wp.timing_end()
    sim.solver.use_graphs = use
    acc = defaultdict(float)
    for r in res:
        name = r.name.split("kernel ")[-1] if isinstance(r.name, str) else str(r.name)
        acc[name] += r.elapsed  # ms
    return {k: v * 1e3 / steps for k, v in sorted(acc.items(), key=lambda kv: -kv[1])}


def measure(args, variant: str, sequence: str = "folded") -> dict:
    import warp as wp

    from brush_sim.dem.run import CHECK_STEPS

    from brush_sim.dem.contacts import FilamentContacts

    dev = args.device
    if getattr(args, "refresh_fraction", None) is not None:
        FilamentContacts.refresh_fraction = float(args.refresh_fraction)
    scene = _scene(args, variant)
    t0 = time.perf_counter()
    sim = _simulation(scene, variant, dev, sequence, sector_deg=getattr(args, "sector", 40.0))
    sim.solver.block_dim = int(getattr(args, "block_dim", 256))
    build = time.perf_counter() - t0
    prog = sim.program
    sim.driver.set_keyframes(prog.times, prog.positions)
    w0, _ = prog.dwell_window
    t0 = time.perf_counter()
    if not getattr(args, "skip_approach", False) and not variant.startswith("sector"):  # sector: plate in place
        sim.advance_steps(sim.steps_for(w0))
    sim.sensors.set_window(True)
    # at least one graph captured before the clock starts
    sim.advance_steps(max(sim.steps_for(args.warm_dwell), sim.solver.graph_steps + 2))
    wp.synchronize_device(dev)
    warm = time.perf_counter() - t0
    c0 = sim.sensors.counters()
    wp.synchronize_device(dev)
    t0 = time.perf_counter()
    _, force, _ = sim.advance_steps(args.steps)
    wp.synchronize_device(dev)
    wall = time.perf_counter() - t0
    fn = float(-force[:, 1].mean()) if len(force) else float("nan")
    c1 = sim.sensors.counters()
    fc = sim.filament_contacts
    rebuild_ms = float("nan")
    listed = 0
    ops, census = {}, {}
    if fc is not None:
        if hasattr(fc, "pairs"):
            ops = rebuild_profile(sim, fc, steps=getattr(args, "rebuild_steps", 256))
            rebuild_ms = ops["rebuild"] * 1e-3
            census = rebuild_census(fc, sim.model)
            listed = len(fc.pairs()[0])
        else:
            for _ in range(2):
                fc._rebuild(sim.model, sim.state)  # warm (first launch may load a module)
            wp.synchronize_device(dev)
            t1 = time.perf_counter()
            for _ in range(5):
                fc._rebuild(sim.model, sim.state)
            wp.synchronize_device(dev)
            rebuild_ms = (time.perf_counter() - t1) / 5 * 1e3
            listed = int(fc.nbr_count.numpy().sum())
    touching = (c1["element_contact_steps"] - c0["element_contact_steps"]) / max(args.steps, 1)
    launches = launches_per_step(sim)
    health_ms = health_check_ms(sim)
    prof = _profile(sim, args.profile_steps)
    bytes_ = step_bytes(sim, listed, touching)
    return {"variant": variant, "sequence": sequence, "elements": sim.model.element_count, "dt": sim.dt,
            "build_s": build, "launches": launches, "kernels_per_step": kernel_count(launches),
            "health_check_ms": health_ms, "health_us_per_step": health_ms * 1e3 / CHECK_STEPS,
            "warm_s": warm, "steps": args.steps, "us_per_step": wall / args.steps * 1e6,
            "element_steps_per_s": sim.model.element_count * args.steps / wall,
            "rebuilds": c1["neighbor_rebuilds"] - c0["neighbor_rebuilds"], "rebuild_ms": rebuild_ms,
            "rebuild_route": getattr(fc, "rebuild_route", "") if fc is not None else "",
            "rebuild_ops_us": ops, "rebuild_census": census,
            "listed_pairs": listed, "pinned_pairs": sim.pinned.get("pinned_pairs", 0),
            "touching_pairs_per_step": touching,
            "onsets_per_s": (c1["onsets"] - c0["onsets"]) / (args.steps * sim.dt),
            "overflow": c1["neighbor_overflow"] + c1["slot_overflow"], "kernels_us": prof,
            "bytes_per_step": bytes_, "graphs": sim.solver.use_graphs, "normal_force": fn}


def run(args) -> int:
    from brush_sim.bench._results import append_section, markdown_table
    from brush_sim.errors import UserError
    from brush_sim.dem.run import CHECK_STEPS

    variants = [v.strip() for v in args.variants.split(",") if v.strip()]
    bad = [v for v in variants if v not in VARIANTS]
    if bad:
        raise UserError(f"--variants {args.variants}: {', '.join(bad)} unknown; allowed: {', '.join(VARIANTS)}")
    sequences = [v.strip() for v in getattr(args, "sequences", "folded").split(",") if v.strip()]
    bad = [v for v in sequences if v not in SEQUENCES]
    if bad or not sequences:
        raise UserError(f"--sequences {args.sequences}: {', '.join(bad) or 'none given'}; allowed: "
                        f"{', '.join(SEQUENCES)}")
    rows = []
    for v in variants:
        for seq in sequences:
            r = measure(args, v, seq)
            rows.append(r)
            print(f"{v} ({seq}): {r['us_per_step']:.2f} us/step, {r['kernels_per_step']:g} kernels/step, build "
                  f"{r['build_s']:.1f} s, rebuilds {r['rebuilds']}", flush=True)
            if r["rebuild_census"]:
                print(rebuild_line(r), flush=True)
    bw = bandwidth(args.device)
    head = ["variant", "sequence", "elements", "build [s]", "steps", "us/step", "kernels/step", "element-steps/s",
            "rebuilds", "rebuild [ms]", "listed pairs", "pinned", "touching pairs/step", "overflow",
            "F_n (timed) [N]", "health check [ms]", "health [us/step]", "bytes/step [MB]", "floor [us]"]
    table = []
    for r in rows:
        mb = sum(r["bytes_per_step"].values()) / 1e6
        table.append([r["variant"], r["sequence"], r["elements"], r["build_s"], r["steps"], r["us_per_step"],
                      r["kernels_per_step"], r["element_steps_per_s"], r["rebuilds"], r["rebuild_ms"],
                      r["listed_pairs"], r["pinned_pairs"], r["touching_pairs_per_step"], r["overflow"],
                      r["normal_force"], r["health_check_ms"], r["health_us_per_step"], mb,
                      mb * 1e6 / bw * 1e6 if bw == bw else "n/a"])
    where = ("after the approach and" if not getattr(args, "skip_approach", False) else "from t = 0 (no approach),")
    body = (f"Seed-1 tool (csr, slots, off), v_b {args.velocity:g} m/s, a_e {args.infeed * 1e3:g} mm; cup: seed 2's "
            f"process; {where} {args.warm_dwell * 1e3:g} ms of dwell; {args.steps} substeps timed with graphs "
            f"(health check every {CHECK_STEPS} substeps included; its own cost in the health columns); rod kernels "
            f"in blocks of {getattr(args, 'block_dim', 256)} threads; dt "
            f"{rows[0]['dt'] * 1e9:.2f} ns (first row). Kernels/step: launches in the replayed graph per substep. "
            f"Copy bandwidth {bw / 1e12:.3g} TB/s (floor = bytes/step over it).\n\n"
            + markdown_table(head, table))
    reb = [r for r in rows if r["rebuild_census"]]
    if reb:
        body += ("\n\nPair-list rebuild per row (`rebuild_profile`, `rebuild_census`: one rebuild from the state at "
                 "the end of the timed run, each operation timed alone between device synchronizes; tests counted "
                 "by a census kernel over the same grid walk):\n\n" + rebuild_table(reb, markdown_table))
    names = sorted({k for r in rows for k in r["kernels_us"]})
    if names:
        kt = [[k] + [r["kernels_us"].get(k, 0.0) for r in rows] for k in names]
        kt.append(["sum"] + [sum(r["kernels_us"].values()) for r in rows])
        body += (f"\n\nPer kernel [us/step], {args.profile_steps} substeps without graphs (wp.timing):\n\n"
                 + markdown_table(["kernel"] + [f"{r['variant']} ({r['sequence']})" for r in rows], kt))
    print(body)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"rows": rows, "bandwidth": bw}, fh, indent=1, default=float)
    cmd = (f"brush-sim bench contacts --device {args.device} --variants {args.variants} --sequences "
           f"{args.sequences} --velocity {args.velocity:g} --infeed {args.infeed:g} --steps {args.steps} "
           f"--block-dim {getattr(args, 'block_dim', 256)} --warm-dwell {args.warm_dwell:g}"
           + (f" --sector {args.sector:g}" if any(v.startswith("sector") for v in variants) else ""))
    path = append_section("Contact step per kernel (DEM seed-1 tool)", body, command=cmd, device=args.device,
                          path=args.results, area="GPU" if args.device.startswith("cuda") else None)
    print(f"appended to {path}")
    return 0


if __name__ == "__main__":  # `python -m brush_sim.bench.contacts --device cuda` (no CLI discovery)
    import argparse

    parser = argparse.ArgumentParser(prog="python -m brush_sim.bench.contacts")
    add_arguments(parser)
    parser.add_argument("--results", default=None, help="results file (default docs/benchmarks.md)")
    raise SystemExit(run(parser.parse_args()))
