"""`brush-sim bench contacts`: the contact step of the seed-1 tool, per kernel, before and after.

For each variant (``csr``: the CSR pair list, :class:`brush_sim.dem.contacts.FilamentContacts`;
``slots``: the per-element slot table it replaced, ``SlotFilamentContacts``; ``off``:
inter-filament contact off) the scene is built (construction time), the motion program runs
through the approach and ``--warm-dwell`` s of dwell (the contact phase is then populated), and
then ``--steps`` substeps are timed with graphs (median of none: one long run, synchronized) and
``--profile-steps`` without graphs under ``wp.timing_begin`` (CUDA only) for the per-kernel
breakdown. A device-to-device copy measures the memory bandwidth for the floor: the bytes a step
must move (every array a kernel touches read once, written once: see `step_bytes`) over it.

Prints markdown tables and appends a dated section to docs/benchmarks.md. On a GPU machine:
``PYTHONPATH=<warp site>:$PWD python -m brush_sim.bench.contacts --device cuda`` (docs/gpu.md).
"""

from __future__ import annotations

import json
import time
from collections import defaultdict

import numpy as np

NAME = "contacts"
HELP = "contact step of the seed-1 tool: us/step and per-kernel time, pair list vs slot table"

VARIANTS = ("csr", "slots", "off")


def add_arguments(p) -> None:
    p.add_argument("--device", default="cpu", help="cpu or cuda (default cpu)")
    p.add_argument("--variants", default="csr,slots,off", help="comma list of csr, slots, off")
    p.add_argument("--velocity", type=float, default=30.0, help="v_b [m/s] (default 30)")
    p.add_argument("--infeed", type=float, default=0.001, help="a_e [m] (default 0.001)")
    p.add_argument("--steps", type=int, default=20000, help="timed substeps with graphs (default 20000)")
    p.add_argument("--profile-steps", type=int, default=256, help="substeps under wp.timing (CUDA, default 256)")
    p.add_argument("--warm-dwell", type=float, default=0.001, help="dwell simulated before timing [s]")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="extra scene override")
    p.add_argument("--json", default=None, help="also write the rows as JSON here")


def _scene(args, variant):
    from brush_sim.scene import load_scene

    ov = [f"process.brushing_velocity={args.velocity:g}", f"process.infeed={args.infeed:g}", *args.set]
    if variant == "off":
        ov.append("effects.inter_filament_contact=off")
    return load_scene("seed1_round_brush", overrides=ov)


def _simulation(scene, variant, device):
    from brush_sim.dem.contacts import SlotFilamentContacts
    from brush_sim.dem.run import Simulation

    if variant != "slots":
        return Simulation(scene, device=device)

    class SlotSimulation(Simulation):
        def _filament_contacts(self, cls):
            return super()._filament_contacts(SlotFilamentContacts)

    return SlotSimulation(scene, device=device)


def _filament_contacts(sim):
    from brush_sim.dem.contacts import FilamentContacts, SlotFilamentContacts

    for ev in sim.evaluators:
        if isinstance(ev, (FilamentContacts, SlotFilamentContacts)):
            return ev
    return None


def step_bytes(sim, listed_pairs: int, touching_pairs: float) -> dict[str, float]:
    """Bytes one substep must move through device memory if every array a kernel touches is read
    once and written once (float32/int32, vec3 12 B, quat 16 B): the count behind the floor."""
    n = sim.model.element_count
    state = 12 + 12 + 16 + 12 + 12  # x, x_residual, q, v, w
    rod = 4 + 4 + 12 + 12 + 4 + 12 + 16 + 16 + 16  # flags, inv mass, inertia, inv inertia, h, rest x/q, k, c
    out = {"step_filaments": n * (state + 24 + rod + state + 24)}  # + f, t read and cleared
    shape = 12 + 16 + 12 + 12 + 4 + 4 + 4 + 4  # x, q, v, w, r, h, m, tip flag
    out["workpiece_contact"] = n * (shape + 4 + 4 + 4 + 12 + 24)  # + filament id, active, delta0, xi, f/t
    fc = _filament_contacts(sim)
    if fc is not None:
        out["pair_check"] = n * (12 + 16 + 4 + 24)  # x, q, h, refs
        per_touch = 4 + 12 + 4  # delta0, xi, touch stamp (read + write)
        out["pair_contact"] = (n * (shape + 24) + listed_pairs * 8 + touching_pairs * 2 * per_touch)
    return out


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


def measure(args, variant: str) -> dict:
    import warp as wp

    dev = args.device
    scene = _scene(args, variant)
    t0 = time.perf_counter()
    sim = _simulation(scene, variant, dev)
    build = time.perf_counter() - t0
    prog = sim.program
    sim.driver.set_keyframes(prog.times, prog.positions)
    w0, _ = prog.dwell_window
    t0 = time.perf_counter()
    sim.advance_steps(sim.steps_for(w0))
    sim.sensors.set_window(True)
    sim.advance_steps(sim.steps_for(args.warm_dwell))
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
    fc = _filament_contacts(sim)
    rebuild_ms = float("nan")
    listed = 0
    if fc is not None:
        for _ in range(2):
            fc._rebuild(sim.model, sim.state)  # warm (first launch may load a module)
        wp.synchronize_device(dev)
        t1 = time.perf_counter()
        for _ in range(5):
            fc._rebuild(sim.model, sim.state)
        wp.synchronize_device(dev)
        rebuild_ms = (time.perf_counter() - t1) / 5 * 1e3
        if hasattr(fc, "pairs"):
            listed = len(fc.pairs()[0])
        else:
            listed = int(fc.nbr_count.numpy().sum())
    touching = (c1["element_contact_steps"] - c0["element_contact_steps"]) / max(args.steps, 1)
    prof = _profile(sim, args.profile_steps)
    bytes_ = step_bytes(sim, listed, touching)
    return {"variant": variant, "elements": sim.model.element_count, "dt": sim.dt, "build_s": build,
            "warm_s": warm, "steps": args.steps, "us_per_step": wall / args.steps * 1e6,
            "element_steps_per_s": sim.model.element_count * args.steps / wall,
            "rebuilds": c1["neighbor_rebuilds"] - c0["neighbor_rebuilds"], "rebuild_ms": rebuild_ms,
            "listed_pairs": listed, "pinned_pairs": sim.pinned.get("pinned_pairs", 0),
            "touching_pairs_per_step": touching,
            "onsets_per_s": (c1["onsets"] - c0["onsets"]) / (args.steps * sim.dt),
            "overflow": c1["neighbor_overflow"] + c1["slot_overflow"], "kernels_us": prof,
            "bytes_per_step": bytes_, "graphs": sim.solver.use_graphs, "normal_force": fn}


def run(args) -> int:
    from brush_sim.bench._results import append_section, markdown_table
    from brush_sim.errors import UserError

    variants = [v.strip() for v in args.variants.split(",") if v.strip()]
    bad = [v for v in variants if v not in VARIANTS]
    if bad:
        raise UserError(f"--variants {args.variants}: {', '.join(bad)} unknown; allowed: {', '.join(VARIANTS)}")
    rows = []
    for v in variants:
        r = measure(args, v)
        rows.append(r)
        print(f"{v}: {r['us_per_step']:.2f} us/step, build {r['build_s']:.1f} s, rebuilds {r['rebuilds']}", flush=True)
    bw = bandwidth(args.device)
    head = ["variant", "elements", "build [s]", "steps", "us/step", "element-steps/s", "rebuilds",
            "rebuild [ms]", "listed pairs", "pinned", "touching pairs/step", "overflow", "F_n (timed) [N]",
            "bytes/step [MB]", "floor [us]"]
    table = []
    for r in rows:
        mb = sum(r["bytes_per_step"].values()) / 1e6
        table.append([r["variant"], r["elements"], r["build_s"], r["steps"], r["us_per_step"],
                      r["element_steps_per_s"], r["rebuilds"], r["rebuild_ms"], r["listed_pairs"],
                      r["pinned_pairs"], r["touching_pairs_per_step"], r["overflow"], r["normal_force"], mb,
                      mb * 1e6 / bw * 1e6 if bw == bw else "n/a"])
    body = (f"Seed-1 tool, v_b {args.velocity:g} m/s, a_e {args.infeed * 1e3:g} mm, after the approach and "
            f"{args.warm_dwell * 1e3:g} ms of dwell; {args.steps} substeps timed with graphs; dt "
            f"{rows[0]['dt'] * 1e9:.2f} ns. Copy bandwidth {bw / 1e12:.3g} TB/s (floor = bytes/step over it).\n\n"
            + markdown_table(head, table))
    names = sorted({k for r in rows for k in r["kernels_us"]})
    if names:
        kt = [[k] + [r["kernels_us"].get(k, 0.0) for r in rows] for k in names]
        kt.append(["sum"] + [sum(r["kernels_us"].values()) for r in rows])
        body += (f"\n\nPer kernel [us/step], {args.profile_steps} substeps without graphs (wp.timing):\n\n"
                 + markdown_table(["kernel"] + [r["variant"] for r in rows], kt))
    print(body)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"rows": rows, "bandwidth": bw}, fh, indent=1, default=float)
    cmd = (f"brush-sim bench contacts --device {args.device} --variants {args.variants} --velocity {args.velocity:g} "
           f"--infeed {args.infeed:g} --steps {args.steps}")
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
