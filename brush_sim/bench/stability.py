"""`brush-sim bench stability`: the hard-case suite. Every case runs to its end inside the health
guard's bounds (brush_sim.dem.health) or is refused with a reason (a scene/user error before it
starts, or the guard's one line when a bound is crossed).

Cases (``CASES``): brushing velocity 10-100 m/s x infeed 0-10 mm, time-step safety factor 0.9,
joint damping zeta 0 and 1, restitution 0.05 and 0.99 (both contact laws), mu 0 and 2, a step
jump of the commanded infeed, a workpiece with a hole and a groove (sharp edges), the dense
interlocked pattern, the cup brush (seed 2's process with its root overlaps pinned, and the
scene), and a filament bent past 90 degrees released in the running brush. Each case is a short run of a small tool (a 60 degree
sector of a 200-filament round brush, 4 elements per filament, plate at full infeed from t = 0,
the same reduced set-up as the tests) for ``--duration`` of sim time: the suite probes robustness,
not accuracy. ``--quick`` runs the CI-sized subset (the tests run it). Prints a markdown table
and puts it into its area of docs/benchmarks.md (``--results``); docs/stability.md explains it.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

NAME = "stability"
HELP = "the hard-case suite: each case ends inside the health bounds or is refused with a reason"

BASE = ["tool.filament_count=200", "model.elements_per_filament=4", "model.contact_stiffness_factor=0.1",
        "outputs.wrench_sample_rate=20000", "model.node_pitch=0.0005", "outputs.force_map=false",
        "outputs.contact_frequency=false"]


@dataclass(frozen=True, kw_only=True)
class Case:
    name: str
    overrides: tuple[str, ...] = ()
    scene: str = "seed1_round_brush"
    quick: bool = False
    setup: str = ""  #: "" | "infeed_step" | "bend_past_90" | "cup"
    extra: dict = field(default_factory=dict)


def _cases() -> list[Case]:
    c = []
    for vb in (10, 30, 100):
        for ae in (0.0, 0.001, 0.003, 0.010):
            c.append(Case(name=f"v_b {vb} m/s, a_e {ae * 1e3:g} mm",
                          overrides=(f"process.brushing_velocity={vb}", f"process.infeed={ae}"),
                          quick=(vb, ae) in ((30, 0.001), (100, 0.010))))
    c += [
        Case(name="safety factor 0.9", overrides=("model.safety_factor=0.9", "process.infeed=0.001")),
        Case(name="zeta 0", overrides=("model.damping_ratio=0", "process.infeed=0.001")),
        Case(name="zeta 1", overrides=("model.damping_ratio=1", "process.infeed=0.001")),
        Case(name="e 0.05 hysteretic", overrides=("model.restitution=0.05", "process.infeed=0.001"), quick=True),
        Case(name="e 0.99 hysteretic", overrides=("model.restitution=0.99", "process.infeed=0.001")),
        Case(name="e 0.05 spring-dashpot", overrides=("model.restitution=0.05", "model.contact_law=spring_dashpot",
                                                      "process.infeed=0.001")),
        Case(name="e 0.99 spring-dashpot", overrides=("model.restitution=0.99", "model.contact_law=spring_dashpot",
                                                      "process.infeed=0.001")),
        Case(name="mu 0", overrides=("model.friction_workpiece=0", "model.friction_filament=0", "process.infeed=0.001")),
        Case(name="mu 2", overrides=("model.friction_workpiece=2", "model.friction_filament=2", "process.infeed=0.001")),
        Case(name="infeed step 0 -> 1 mm in one step", overrides=("process.infeed=0.001",), setup="infeed_step",
             quick=True),
        Case(name="plate with a hole and a groove", overrides=(
            "workpiece.kind=heightfield", "workpiece.heightfield.pitch=0.0005",
            "workpiece.heightfield.features=[{kind: hole, center: [0.0, 0.0], width: 0.004, depth: 0.002}, "
            "{kind: groove, center: [0.004, 0.0], width: 0.002, depth: 0.001}]", "process.infeed=0.001")),
        Case(name="dense interlocked pattern (4094 filaments, on)", overrides=(
            "tool.filament_count=4094", "effects.inter_filament_contact=on", "process.infeed=0.001")),
        Case(name="filament bent past 90 deg, released", overrides=("process.infeed=0.001",), setup="bend_past_90"),
        # seed 2's own process: 1 mm at 0.01 m/s, brass-steel mu 0.44, the overlapping tufts pinned
        Case(name="cup brush, published (1 mm, mu 0.44, root overlaps pinned)", scene="seed2_cup_brush",
             setup="cup", overrides=("process.start_gap=0", "process.infeed=0.001", "model.friction_workpiece=0.44",
                                     "model.initial_overlaps=pin"), quick=True, extra={"duration": 2e-3}),
        Case(name="cup brush, 2 um at mu 0.44 (tufts excluded)", scene="seed2_cup_brush", setup="cup",
             overrides=("process.start_gap=0", "model.friction_workpiece=0.44"), extra={"duration": 2e-3}),
        Case(name="cup brush, the scene (2 um, mu 0.15, tufts excluded)", scene="seed2_cup_brush", setup="cup",
             overrides=("process.start_gap=0",), extra={"duration": 2e-3}),
    ]
    return c


CASES = _cases()


def add_arguments(p) -> None:
    p.add_argument("--quick", action="store_true", help="the CI-sized subset only")
    p.add_argument("--duration", type=float, default=1.0e-3, help="sim time per case [s] (default 1 ms)")
    p.add_argument("--device", default="cpu", help="cpu or cuda")
    p.add_argument("--case", action="append", default=[], help="run only cases whose name contains this text")


def run_case(case: Case, *, duration: float, device: str = "cpu") -> dict:
    """One case: ``{case, outcome: in bounds|stopped|refused, reason, maxima, sim_time, wall}``."""
    from brush_sim.dem.brush import Sector
    from brush_sim.dem.health import HealthError
    from brush_sim.dem.run import Simulation
    from brush_sim.errors import UserError
    from brush_sim.process import hold
    from brush_sim.scene import load_scene

    t0 = time.perf_counter()
    row = {"case": case.name, "outcome": "in bounds", "reason": "", "maxima": {}, "sim_time": 0.0}
    sim = None
    try:
        if case.setup == "cup":
            scene = load_scene(case.scene, overrides=list(case.overrides))
            sim = Simulation(scene, device=device)
            sim.driver.set_keyframes(sim.program.times, sim.program.positions)
            # from the start of the descent (tips touching): the first contact
            t_end = case.extra.get("duration", duration)
        else:
            scene = load_scene(case.scene, overrides=BASE + list(case.overrides))
            r = scene.tool.tip_radius
            a_e = scene.process.infeed
            omega = scene.process.omega(r)
            pos = (0.0, -(r - a_e), 0.0)
            prog = hold(position=(0.0, -r, 0.0) if case.setup == "infeed_step" else pos, spindle_speed=omega,
                        surface_normal=(0, 1, 0), orientation_xyzw=(0, 0, 0, 1), tip_envelope=r)
            # the sector's leading edge enters the contact zone at t = 0
            phi = math.acos(max(-1.0, (r - a_e) / r)) if a_e > 0 else 0.05
            sector = Sector(start=-math.pi / 2 - phi - math.radians(60 + 3), angle=math.radians(60))
            sim = Simulation(scene, device=device, sector=sector, program=prog)
            t_end = duration
            if case.setup == "infeed_step":
                dt = sim.dt
                sim.driver.set_keyframes([0.0, 2e-4, 2e-4 + dt], [(0.0, -r, 0.0), (0.0, -r, 0.0), pos])
            if case.setup == "bend_past_90":
                n = sim.model.host["filament_element_count"][0]
                axis = np.cross(sim.model.host["filament_direction"][0], [0.0, 0.0, 1.0])
                sim.state.bend_filament(sim.model, 0, np.linspace(0.4, 1.0, n) * math.radians(100), axis=axis)
                sim.guard.energy0 = None  # the bent pose is the initial energy
        sim.advance(sim.steps_for(t_end))
    except HealthError as exc:
        row["outcome"], row["reason"] = "stopped", str(exc)
    except UserError as exc:
        row["outcome"], row["reason"] = "refused", str(exc)
    if sim is not None:
        h = sim.health
        row["maxima"] = h["maxima"]
        row["bounds"] = h["bounds"]
        row["sim_time"] = sim.sim_time
        if row["outcome"] == "in bounds" and h["warnings"]:
            row["reason"] = "; ".join(h["warnings"])
    row["wall"] = time.perf_counter() - t0
    return row


def run(args) -> int:
    from tqdm import tqdm

    from brush_sim.bench._results import append_section, markdown_table
    from brush_sim.errors import UserError

    cases = [c for c in CASES if (c.quick or not args.quick) and (not args.case or any(s in c.name for s in args.case))]
    if not cases:
        raise UserError(f"--case {args.case}: no case matches; cases: {', '.join(c.name for c in CASES)}")
    rows = []
    for case in tqdm(cases, unit="case"):
        rows.append(run_case(case, duration=args.duration, device=args.device))
    table = markdown_table(
        ["case", "outcome", "sim time [ms]", "max speed [m/s]", "max stress [MPa]", "max force [N]", "wall [s]",
         "reason"],
        [[r["case"], r["outcome"], r["sim_time"] * 1e3, r["maxima"].get("speed", float("nan")),
          r["maxima"].get("stress", float("nan")) / 1e6, r["maxima"].get("force", float("nan")), r["wall"],
          r["reason"].replace("|", "/")] for r in rows])
    print(table)
    cmd = "brush-sim bench stability" + (" --quick" if args.quick else "") + f" --duration {args.duration:g}"
    path = append_section("Stability suite", table + "\n\nwall [s]: per case on the machine above (compiles included).",
                          command=cmd, device=args.device, path=args.results, area="Stability (hard-case suite)")
    print(f"appended to {path}")
    return 0
