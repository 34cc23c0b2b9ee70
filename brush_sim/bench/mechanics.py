"""`brush-sim bench mechanics`: discretization error vs element count, and rod throughput.

Part 1 (accuracy): one clamped PA 6.12 filament (l = 25 mm, d = 1.1 mm) at n = 5, 10, 20, 40
elements: small tip load vs ``P l^3/(3EI) + P l/(kappa G A)``, elastica ``P l^2/EI = 10`` vs a
scipy ``solve_bvp`` (Reissner rod), first frequency (free vibration, zero crossings) vs
Euler-Bernoulli; wall time per case. Part 2 (speed): element-steps per second for 1, 36 and 4094
radial filaments x 20 elements on a 50 mm hub in steady rotation, no contacts (the rod kernels
alone), after a warm-up; on CPU also per CPU second of this process (what one core does while
other processes share the machine). Prints markdown and appends a dated section to
docs/benchmarks.md. On a GPU machine without the full environment:
``PYTHONPATH=$PWD/.gpu/site:$PWD python -m brush_sim.bench.mechanics --device cuda --skip-accuracy`` (docs/gpu.md).
"""

from __future__ import annotations

import math
import os
import time

import numpy as np

NAME = "mechanics"
HELP = "filament mechanics: error vs element count, element-steps per second"

ELEMENT_COUNTS = (5, 10, 20, 40)
FILAMENT_COUNTS = (1, 36, 4094)


def add_arguments(p) -> None:
    p.add_argument("--device", default="cpu", help="cpu or cuda (default cpu)")
    p.add_argument("--quick", action="store_true", help="n = 5, 10 and 1, 36 filaments only (smoke run)")
    p.add_argument("--skip-accuracy", action="store_true", help="only the throughput part")
    p.add_argument("--plot", default=None, help="write the convergence plot (PNG) here")


def accuracy_rows(counts, device: str) -> list[list]:
    """Relative errors [-] and wall times [s] per element count (see module doc)."""
    from brush_sim.dem.clamped import clamped_filament, release, settle
    from brush_sim.dem.references import elastica_tip_load, zero_crossing_frequency

    L, d = 0.025, 1.1e-3
    rows = []
    for n in counts:
        def make(zeta):
            return clamped_filament(length=L, diameter=d, elements=n, damping_ratio=zeta,
                                    safety_factor=0.5, device=device)

        t0 = time.perf_counter()
        fil = make(0.1)
        P = fil.reference.load_for_parameter(0.03)
        fil.control.set_tip_loads(force=(0.0, P, 0.0))
        settle(fil)
        e_small = fil.tip()[1] / fil.reference.tip_deflection(P) - 1.0
        t1 = time.perf_counter()
        fil = make(0.1)
        P = fil.reference.load_for_parameter(10.0)
        fil.control.set_tip_loads(force=(0.0, P, 0.0))
        settle(fil, max_periods=60.0)
        ref = elastica_tip_load(fil.reference, P).tip
        u_ref = ref - (L, 0.0)
        e_ela = float(np.linalg.norm(fil.tip()[:2] - ref) / np.linalg.norm(u_ref))
        t2 = time.perf_counter()
        fil = make(0.0)
        t, y = release(fil, deflection=0.01 * L, periods=4.0)
        e_f = zero_crossing_frequency(t, y, center=0.0) / fil.reference.first_frequency() - 1.0
        t3 = time.perf_counter()
        rows.append([n, float(e_small), t1 - t0, e_ela, t2 - t1, float(e_f), t3 - t2])
    return rows


def brush_model(filaments: int, device: str, elements: int = 20):
    """Radial filaments on a 50 mm hub, 20 mm wide, random positions (seeded), PA 6.12."""
    from brush_sim.dem import FilamentBuilder

    rng = np.random.default_rng(0)
    ang = rng.uniform(0.0, 2.0 * math.pi, filaments)
    z = rng.uniform(-0.01, 0.01, filaments)
    dirs = np.stack([np.cos(ang), np.sin(ang), 0.0 * ang], 1)
    roots = 0.05 * dirs + np.stack([0.0 * z, 0.0 * z, z], 1)
    b = FilamentBuilder(damping_ratio=0.05)
    b.add_filaments(roots=roots, directions=dirs, length=0.025, diameter=1.1e-3,
                    element_count=elements, material="pa612_sic")
    return b.finalize(device)


def throughput_rows(counts, device: str, repeats: int = 3) -> list[list]:
    """Per filament count: elements, launch plan, us/step, element-steps/s (wall and CPU)."""
    import warp as wp

    from brush_sim.dem import Solver

    rows = []
    for nf in counts:
        model = brush_model(nf, device)
        solver = Solver(model)
        omega = 20.0 / 0.075
        state, ctl = model.state(hub_speed=omega), model.control(hub_speed=omega)
        steps = max(64, int(2e6 / model.element_count) // 64 * 64)  # ~2e6 element-steps a repeat
        solver.simulate(state, ctl, 2 * solver.graph_steps)  # compile, capture, warm up
        wp.synchronize_device(device)
        walls, cpus = [], []
        for _ in range(repeats):
            w0, c0 = time.perf_counter(), time.process_time()
            solver.simulate(state, ctl, steps)
            wp.synchronize_device(device)
            walls.append(time.perf_counter() - w0)
            cpus.append(time.process_time() - c0)
        wall, cpu = float(np.median(walls)), float(np.median(cpus))
        per_cpu = model.element_count * steps / cpu if device == "cpu" else "n/a"
        rows.append([nf, model.element_count, solver.plan, steps, 1e6 * wall / steps,
                     model.element_count * steps / wall, per_cpu])
    return rows


def run(args) -> int:
    import warp as wp

    from brush_sim.bench._results import append_section, markdown_table

    wp.config.log_level = wp.LOG_WARNING
    device = args.device
    counts = ELEMENT_COUNTS[:2] if args.quick else ELEMENT_COUNTS
    fcounts = FILAMENT_COUNTS[:2] if args.quick else FILAMENT_COUNTS
    load = os.getloadavg()[0]
    parts = []
    if not args.skip_accuracy:
        try:
            import scipy  # noqa: F401  (the elastica reference; GPU machines may lack it)
        except ImportError:
            print("scipy is not installed: skipping the accuracy part (use --skip-accuracy)")
            args.skip_accuracy = True
    if not args.skip_accuracy:
        acc = accuracy_rows(counts, device)
        parts.append("Accuracy, one clamped PA 6.12 filament l = 25 mm, d = 1.1 mm, dt = 0.5 dt_crit "
                     "(relative errors; wall times include settling and the reference solves):\n\n"
                     + markdown_table(["n", "tip load error", "wall [s]", "elastica PL^2/EI=10 error",
                                       "wall [s]", "f1 error vs Euler-Bernoulli", "wall [s]"], acc))
        if args.plot:
            _plot(acc, args.plot)
    thr = throughput_rows(fcounts, device)
    cpu_note = (" `element-steps/s per CPU s` divides by this process's CPU time (one core)."
                if device == "cpu" else "")
    parts.append(f"Throughput, radial filaments x 20 elements, steady rotation, no contacts, "
                 f"dt = 0.2 dt_crit, CUDA/CPU graphs of 32 substeps; 1-min load average at start "
                 f"{load:.2f} on {os.cpu_count()} cores.{cpu_note}\n\n"
                 + markdown_table(["filaments", "elements", "plan", "steps", "us/step",
                                   "element-steps/s (wall)", "element-steps/s per CPU s"], thr))
    body = "\n\n".join(parts)
    print(body)
    path = append_section(f"Filament mechanics ({device})", body,
                          command=f"brush-sim bench mechanics --device {device}"
                          + (" --quick" if args.quick else ""), device=device, path=args.results)
    print(f"\nappended to {path}")
    return 0


def _plot(rows, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = np.array([r[0] for r in rows], float)
    fig, ax = plt.subplots(figsize=(5, 3.5))
    for col, label in ((1, "small tip load"), (3, "elastica PL^2/EI = 10"), (5, "first frequency")):
        ax.loglog(n, np.maximum(np.abs([r[col] for r in rows]), 1e-7), "o-", label=label)
    ax.loglog(n, 0.5 / n**2, "k--", lw=0.8, label="1/(2 n^2)")
    ax.set_xlabel("elements per filament n")
    ax.set_ylabel("|relative error|")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":  # `python -m brush_sim.bench.mechanics --device cuda` (no CLI discovery)
    import argparse
    import sys

    parser = argparse.ArgumentParser(prog="python -m brush_sim.bench.mechanics", description=HELP)
    parser.add_argument("--results", default=None, help="results file (default docs/benchmarks.md)")
    add_arguments(parser)
    sys.exit(run(parser.parse_args()))
