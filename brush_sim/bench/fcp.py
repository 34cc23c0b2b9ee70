"""`brush-sim bench fcp`: the contact frequency f_cp counted per element pair and per filament pair.

The DEM's sensor counts collision onsets per *element* pair under the separation rule
(docs/contacts.md). Seed 1 reports 129 kHz for the whole tool, Rocky's count of its particle
collisions. Several element pairs of two filaments touch together when the filaments meet, so
the element count can be a multiple of the filament-filament collisions. This benchmark runs the
reduced tool (sector pass, brush_sim.dem.run) one substep at a time and reads the pairs touching
after every substep (`FilamentContacts.touching`). It counts onsets in the analysis window
under three rules:

- ``element pairs``: an element pair touches and has not touched for ``separation_time``;
- ``filament pairs``: a pair of filaments has any element pair touching, after no touch of the
  two filaments for ``separation_time``;
- ``filament pairs, first touch``: only the first touch of a filament pair in the run.

The sensor's own rates are printed beside them: its f_cp counts filament pairs under the same rule
in the pair force kernel (brush_sim.dem.kernels_fpairs), so the two agree exactly (test), and its
element-pair rate uses the gap and time rule. Touches within one filament
(self-contact) are left out of the filament counts. Prints a table and files it in
docs/benchmarks.md.
"""

from __future__ import annotations

import json
import time

import numpy as np

NAME = "fcp"
HELP = "f_cp per element pair vs per filament pair on the reduced seed-1 tool (seed: 129 kHz)"

SEED_FCP = 129e3  #: seed 1, whole tool, Rocky [1/s] (docs/seeds.md)


def add_arguments(p) -> None:
    p.add_argument("--points", default="30:0.001,30:0.003,10:0.003",
                   help="v_b:a_e pairs [m/s]:[m], comma list (default 30:0.001,30:0.003,10:0.003)")
    p.add_argument("--sector", type=float, default=60.0, help="sector [deg] (default 60)")
    p.add_argument("--elements", type=int, default=10, help="elements per filament (default 10)")
    p.add_argument("--stiffness-factor", type=float, default=0.1, help="f_K (default 0.1, the CPU grid's)")
    p.add_argument("--device", default="cpu", help="cpu or cuda (default cpu)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="extra scene override")
    p.add_argument("--json", default=None, help="also write the rows as JSON here")


class OnsetCounter:
    """Installed as the filament contacts' ``post_step`` hook (brush_sim.dem.solver.Solver.step):
    after every substep it reads the touching pairs and counts onsets while the window is on."""

    def __init__(self, sim, contacts):
        self.sim, self.fc = sim, contacts
        self.filament = sim.model.element_filament.numpy().astype(np.int64)
        self.tau = contacts.steps_apart(sim.dt)
        self.step = 0
        self.last_e: dict[int, int] = {}
        self.last_f: dict[int, int] = {}
        self.counts = {"element_pairs": 0, "filament_pairs": 0, "filament_first": 0, "window_steps": 0}
        self.touching_filament_pairs = 0  # summed over window steps

    def __call__(self, model, state_out) -> None:
        self.step += 1
        fc = self.fc
        p = fc.touching()
        i = fc.live["i"].numpy()[p].astype(np.int64)
        j = fc.live["j"].numpy()[p].astype(np.int64)
        win = bool(self.sim.sensors.arrays.window_on.numpy()[0])
        fa, fb = self.filament[i], self.filament[j]
        other = fa != fb
        ekeys = (np.minimum(i, j) << 32) | np.maximum(i, j)
        fkeys = np.unique((np.minimum(fa, fb)[other] << 32) | np.maximum(fa, fb)[other])
        s, tau, c = self.step, self.tau, self.counts
        last = self.last_e
        for k in ekeys.tolist():
            prev = last.get(k)
            if win and (prev is None or s - prev > tau):
                c["element_pairs"] += 1
            last[k] = s
        last = self.last_f
        for k in fkeys.tolist():
            prev = last.get(k)
            if win:
                if prev is None:
                    c["filament_first"] += 1
                if prev is None or s - prev > tau:
                    c["filament_pairs"] += 1
            last[k] = s
        if win:
            c["window_steps"] += 1
            self.touching_filament_pairs += len(fkeys)


def measure(scene, *, sector_deg: float, device: str = "cpu") -> dict:
    """One reduced-tool pass with the onset counter; returns the row (rates per second)."""
    from brush_sim.dem.run import run_process

    holder = {}

    def attach(sim):
        fc = sim.filament_contacts
        sim.solver.use_graphs = False  # every substep through Solver.step, so the hook sees each one
        holder["counter"] = fc.post_step = OnsetCounter(sim, fc)

    t0 = time.perf_counter()
    res = run_process(scene, device=device, sector_deg=sector_deg, progress=True, on_simulation=attach)
    wall = time.perf_counter() - t0
    s, cnt = res.summary, holder["counter"]
    sim = res.extra["simulation"]
    w = cnt.counts["window_steps"] * sim.dt
    rev_rate = abs(sim.omega) / (2 * np.pi)  # revolutions per second
    full = s.reduced["of_full_tool"] if s.reduced else sim.model.filament_count
    rates = {k: cnt.counts[k] / w for k in ("element_pairs", "filament_pairs", "filament_first")}
    return {"v_b": scene.process.brushing_velocity, "a_e": scene.process.infeed,
            "filaments": sim.model.filament_count, "full_tool": full, "window_s": w,
            "sensor_fcp": s.contact_frequency, "rules": s.contact_frequency_rules,
            **{f"fcp_{k}": v for k, v in rates.items()},
            "mean_touching_filament_pairs": cnt.touching_filament_pairs / max(cnt.counts["window_steps"], 1),
            # the sector covers the whole contact zone during the window, as the full tool does, so
            # its rate stands for the whole tool's; per filament per revolution over the full tool
            "per_filament_rev": rates["filament_pairs"] / rev_rate / full if w > 0 else float("nan"),
            "separation_time_steps": cnt.tau, "F_n_mu": s.mean_normal_force, "A_c_mm2": (s.contact_area or 0) * 1e6,
            "steps": s.steps, "wall_s": wall}


def run(args) -> int:
    from brush_sim.scene import load_scene

    rows = []
    for point in [x for x in args.points.split(",") if x.strip()]:
        try:
            v, a = (float(t) for t in point.split(":"))
        except ValueError:
            raise SystemExit(f"--points: {point!r} is not V_B:A_E (e.g. 30:0.001)") from None
        ov = [f"process.brushing_velocity={v:g}", f"process.infeed={a:g}",
              f"model.elements_per_filament={args.elements}", f"model.contact_stiffness_factor={args.stiffness_factor:g}",
              *args.set]
        rows.append(measure(load_scene("seed1_round_brush", overrides=ov), sector_deg=args.sector, device=args.device))
    table = format_table(rows)
    print(table)
    cmd = (f"brush-sim bench fcp --points {args.points} --sector {args.sector:g} "
           f"--elements {args.elements} --stiffness-factor {args.stiffness_factor:g}")
    out = file_rows(rows, command=cmd, sector=args.sector, elements=args.elements, stiffness_factor=args.stiffness_factor,
                    device=args.device, path=getattr(args, "results", None))
    print(f"results appended to {out}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1, default=float)
    return 0


def format_table(rows) -> str:
    head = ("| v_b [m/s] | a_e [mm] | sensor f_cp [1/s] | sensor element pairs (gap + time) [1/s] | element pairs, time rule [1/s] | "
            "filament pairs, time rule [1/s] | filament pairs, first touch [1/s] | filament pairs / seed | "
            "element / filament | collisions per filament per rev | touching filament pairs (mean) | "
            "F_n,mu [N] | A_c [mm^2] | steps | wall [s] |\n" + "| --- " * 15 + "|\n")
    lines = []
    for r in rows:
        ratio = r["fcp_element_pairs"] / r["fcp_filament_pairs"] if r["fcp_filament_pairs"] else float("nan")
        el = (r.get("rules") or {}).get("element_pairs", float("nan"))
        lines.append(f"| {r['v_b']:g} | {r['a_e'] * 1e3:g} | {r['sensor_fcp']:.3g} | {el:.3g} | {r['fcp_element_pairs']:.3g} | "
                     f"{r['fcp_filament_pairs']:.3g} | {r['fcp_filament_first']:.3g} | "
                     f"{r['fcp_filament_pairs'] / SEED_FCP:.3g} | {ratio:.3g} | {r['per_filament_rev']:.3g} | "
                     f"{r['mean_touching_filament_pairs']:.0f} | {r['F_n_mu']:.4g} | {r['A_c_mm2']:.4g} | "
                     f"{r['steps']} | {r['wall_s']:.0f} |")
    return head + "\n".join(lines) + "\n"


def file_rows(rows, *, command: str, sector: float, elements: int, stiffness_factor: float, device: str = "cpu",
              path=None):
    """The section of docs/benchmarks.md for these rows (brush_sim.bench._results)."""
    from brush_sim.bench._results import append_section

    r0 = rows[0]
    body = (f"Reduced seed-1 tool: {sector:g} deg sector ({r0['filaments']} of {r0['full_tool']} filaments, same "
            f"density), {elements} elements per filament, f_K {stiffness_factor:g}, one sector pass at "
            f"full infeed (brush_sim.dem.run); onsets counted in the analysis window after every substep, "
            f"separation time {r0['separation_time_steps']} steps (1/(4 f1)). The seed's figure is Rocky's for the "
            f"whole tool: 129 kHz (0.5 collisions per filament per revolution at 30 m/s).\n\n" + format_table(rows))
    return append_section("f_cp per element pair and per filament pair (reduced seed-1 tool)", body,
                          command=command, device=device, path=path)


def main(argv=None) -> int:  # python -m brush_sim.bench.fcp
    import argparse

    parser = argparse.ArgumentParser(prog="brush-sim bench fcp", description=HELP)
    add_arguments(parser)
    parser.add_argument("--results", default=None, help="results file (default docs/benchmarks.md)")
    return run(parser.parse_args(argv))


if __name__ == "__main__":
    raise SystemExit(main())
