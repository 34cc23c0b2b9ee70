"""The folded substep (docs/gpu.md) against the separate one it replaced (``Simulation(fold=False)``).

Folded: gravity, air drag, the workpiece contact and the pair list's rebuild check run inside the
rod kernels, the sensor tick moves the workpiece for the next step. It must compute the same:

1. bit for bit without element-element pairs (every plan, plate and height-field workpiece,
   keyframes changed between chunks): the terms enter each element's force sum in the order the
   separate kernels added them;
2. with pairs, the same up to float32 rounding (the pair forces are summed before, not after, the
   folded terms) and the same rebuilds;
3. with fewer launches per substep (counted from the outside, `count_launches`), and nothing
   launched for what is off; the health guard reduces once per chunk, never per substep.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

HOLE = "[{kind: hole, center: [0.0, 0.0], width: 0.004, depth: 0.001}]"
CUP = ["outputs.force_map=true", "outputs.wrench_sample_rate=1000000", "model.node_pitch=0.0005"]


def _cup(*extra, fold, plan=None):
    """The seed-2 cup brush (gravity and air drag on) with its plate 2 um short of the tips,
    feeding in at 0.05 m/s while it moves sideways at 0.15 m/s."""
    from brush_sim.dem.run import Simulation
    from brush_sim.scene import load_scene

    sim = Simulation(load_scene("seed2_cup_brush", overrides=CUP + list(extra)), fold=fold, plan=plan,
                     keep_going=True)
    p = sim.program
    n = np.asarray(p.surface_normal, float)
    start = np.asarray(p.position(p.dwell_window[0])) - n * (sim.scene.process.infeed - 2e-6)
    sim.driver.set_keyframes([0.0, 1.0], [start, start + 0.05 * n + np.array([0.15, 0.0, 0.0])])
    sim.sensors.set_window(True)
    return sim, start, n


def _outputs(sim, series):
    st = sim.state.numpy()
    return {**{k: st[k] for k in ("x", "q", "v", "w")}, "series": np.concatenate(series),
            "force_map": sim.sensors.arrays.force_map.numpy(), "tips": sim.sensors.tip_forces(),
            "slip": sim.sensors.slipped_length(), "area": sim.sensors.total_contact_area(),
            "work": sim.sensors.arrays.work_acc.numpy(), "pose": sim.workpiece.pose.numpy(),
            **sim.sensors.counters()}


@pytest.mark.parametrize("plan, workpiece", [("walk", "plate"), ("fused", "plate"), ("split", "plate"),
                                             ("walk", "heightfield")])
def test_folded_step_is_bit_for_bit_the_separate_one_without_pairs(plan, workpiece):
    from brush_sim.dem.kernels_rod import ROD_KERNELS

    extra = ["effects.inter_filament_contact=off", "effects.self_contact=off"]
    if workpiece == "heightfield":
        extra += ["workpiece.kind=heightfield", "workpiece.heightfield.pitch=0.0005",
                  f"workpiece.heightfield.features={HOLE}"]
    out = {}
    for fold in (False, True):
        sim, start, n = _cup(*extra, fold=fold, plan=plan)
        assert sim.solver.plan == plan
        # the mesh query is compiled only into the variant a folded mesh workpiece needs
        variant = ("mesh" if workpiece == "heightfield" else "plane") if fold else "none"
        assert sim.solver.rod_kernels is ROD_KERNELS[variant]
        series = [sim.advance(150)[1]]
        # a new segment between chunks (as the twin sets them): the next step must use it
        sim.driver.set_keyframes([0.0, 1.0], [start + 1e-5 * n, start + 0.06 * n])
        series.append(sim.advance(150)[1])
        if not fold:
            # the folded step leaves the pose at the sim time reached (the next step's), the separate
            # one at the start of the last step: place it for now, as its next step would
            sim.driver._drive()
        out[fold] = _outputs(sim, series)
    sep, fol = out[False], out[True]
    assert sep["workpiece_contact_steps"] > 1000 and sep["element_contact_steps"] == 0
    assert len(sep["series"]) > 20 and np.abs(sep["series"]).max() > 0 and sep["area"] > 0 and sep["slip"] > 0
    for key, value in sep.items():
        assert np.array_equal(np.asarray(value), np.asarray(fol[key])), key


def _sector(fold):
    from brush_sim.dem.brush import Sector
    from brush_sim.dem.run import Simulation
    from brush_sim.scene import load_scene

    scene = load_scene("seed1_round_brush", overrides=["model.elements_per_filament=5", "process.infeed=0.003",
                                                       "outputs.contact_frequency=true", "effects.gravity=on"])
    # a 5 deg sector just before the contact zone (plate at its start pose: 1.5 mm clearance), RSA
    # roots overlapping (pinned pairs), kicked tip-wards so that pairs come and go
    sim = Simulation(scene, sector=Sector(start=math.radians(-100.0), angle=math.radians(5.0)), fold=fold,
                     keep_going=True)  # the host move below strains the clamp joints
    p = sim.program
    sim.driver.set_keyframes(p.times, p.positions)
    sim.sensors.set_window(True)
    st = sim.state.numpy()
    sim.state.set_numpy(v=st["v"] + np.array([0.0, 0.0, 3.0], np.float32))
    return sim


def test_folded_step_equals_the_separate_one_with_pairs_to_float32_rounding():
    sims = {fold: _sector(fold) for fold in (False, True)}
    sep, fol = sims[False], sims[True]
    assert sep.pinned["pinned_pairs"] == fol.pinned["pinned_pairs"] > 20
    for _ in range(6):
        for sim in sims.values():
            sim.advance(60)
        a, b = sep.state.numpy(), fol.state.numpy()
        # the same forces summed in another order: float32 rounding only (one ulp of x at 0.07 m is 7.5e-9 m)
        assert np.abs(a["x"] - b["x"]).max() < 4 * np.spacing(np.float32(0.08))
        assert np.abs(a["v"] - b["v"]).max() < 1e-3 * np.abs(a["v"]).max()
    ca, cb = sep.sensors.counters(), fol.sensors.counters()
    assert ca["element_contact_steps"] > 0 and ca["neighbor_rebuilds"] > 2
    assert ca["neighbor_rebuilds"] == cb["neighbor_rebuilds"]
    assert abs(ca["element_contact_steps"] - cb["element_contact_steps"]) <= 0.01 * ca["element_contact_steps"]
    # moved on the host between chunks: the folded check at the start of the next run rebuilds too
    for sim in sims.values():
        st = sim.state.numpy()
        sim.state.set_numpy(x=st["x"] + np.array([0.0, 0.0, 1e-4]))  # beyond the trigger, skin / 4
        sim.advance(2)
    assert sep.sensors.counters()["neighbor_rebuilds"] == ca["neighbor_rebuilds"] + 1
    assert fol.sensors.counters()["neighbor_rebuilds"] == cb["neighbor_rebuilds"] + 1


def test_post_step_readers_see_the_same_touching_pairs_in_both_sequences():
    from brush_sim.dem.contacts import FilamentContacts

    seen = {}
    for fold in (False, True):
        # pinned initial overlaps: the rods' end-to-end touching elements press on each other (the
        # scene's "exclude" rule leaves no element-element contact this early)
        sim = _cup("model.initial_overlaps=pin", fold=fold)[0]
        fc = next(ev for ev in sim.evaluators if isinstance(ev, FilamentContacts))
        rows = seen[fold] = []
        fc.post_step = lambda model, state_out, fc=fc, rows=rows: rows.append(sorted(fc.touching().tolist()))
        sim.solver.use_graphs = False  # every substep through Solver.step, as brush_sim.bench.fcp does
        sim.advance(30)
    assert len(seen[True]) == 30 and sum(map(len, seen[True])) > 100 and seen[True][:5] == seen[False][:5]


def _per_step(sim):
    """Launches per substep in the captured graph (kernel name -> count), counted from the outside."""
    from brush_sim.dem.solver import count_launches

    sim.advance(2)  # modules loaded, first graph captured
    solver = sim.solver
    with count_launches() as c:
        solver._graphs.clear()
        solver._graph(sim.state, sim.control)
    return {k: v / solver.graph_steps for k, v in c.items()}


def test_launches_per_substep_folded_and_separate():
    # the cup brush: gravity, air drag, plate, pair list, sensors
    sep = _per_step(_cup(fold=False)[0])
    fol = _per_step(_cup(fold=True)[0])
    kernels = {"drive_kernel", "gravity_kernel", "air_drag_kernel", "workpiece_contact_kernel",
               "pair_clock_check_kernel", "pair_narrow_kernel", "pair_force_kernel", "walk_filaments",
               "sensor_tick_kernel"}
    # on CPU the rebuild branch is a conditional node and the separate step clears the flag (a memset)
    assert sep == {**{k: 1.0 for k in kernels}, "capture_if": 1.0, "memset": 1.0}
    # (the rod kernel variant with the terms compiled in: kernels_rod.ROD_KERNELS["plane"])
    assert fol == {"pair_narrow_kernel": 1.0, "pair_force_kernel": 1.0, "walk_filaments_plane": 1.0,
                   "step_end_kernel": 1.0, "capture_if": 1.0}
    # plate only (inter-filament contact, gravity and air drag off): the rod kernel and the tick
    off = ["effects.inter_filament_contact=off", "effects.self_contact=off", "effects.gravity=off",
           "effects.air_drag=off"]
    assert _per_step(_cup(*off, fold=True)[0]) == {"walk_filaments_plane": 1.0, "step_end_kernel": 1.0}
    assert _per_step(_cup(*off, fold=False)[0]) == {"drive_kernel": 1.0, "workpiece_contact_kernel": 1.0,
                                                    "walk_filaments": 1.0, "sensor_tick_kernel": 1.0}


def test_folded_terms_that_are_off_are_not_evaluated_or_recorded():
    sim = _cup("effects.gravity=off", "effects.air_drag=on", fold=True)[0]
    assert sim.solver.folded == ["air_drag", "WorkpieceContacts", "FilamentContacts"]
    t = sim.solver.terms
    assert (t.on, t.gravity_on, t.drag_on, t.workpiece_on, t.check_on) == (1, 0, 1, 1, 1)
    sim.advance(40)
    rec = sim.launched()
    assert "gravity" not in rec and rec["air_drag"] == 40 and rec["workpiece_contact"] == 40
    assert rec["pair_clock_check"] == 40 and rec["sensor_tick"] == 40


def test_force_accumulators_are_left_alone_when_nothing_adds_into_them():
    from brush_sim.dem import FilamentBuilder, Solver
    from brush_sim.dem.effects import Gravity

    # plate only, folded: no evaluator adds into state.f/t, the rod kernels neither read nor clear them
    sim = _cup("effects.inter_filament_contact=off", "effects.self_contact=off", fold=True)[0]
    assert sim.solver.terms.accumulate == 0
    sim.state.f.fill_(1.0)  # would be applied (and cleared) if read
    sim.advance(20)
    assert np.abs(sim.state.f.numpy() - 1.0).max() == 0.0
    assert sim.sensors.counters()["workpiece_contact_steps"] > 0
    # the pair list adds its forces: read and cleared
    assert _cup(fold=True)[0].solver.terms.accumulate == 1
    assert _cup(fold=False)[0].solver.terms.accumulate == 1
    b = FilamentBuilder(damping_ratio=0.05)
    b.add_filament(root=(0.05, 0, 0), direction=(1, 0, 0), length=0.025, diameter=1.1e-3, element_count=4,
                   material="pa612_sic")
    solver = Solver(b.finalize("cpu"))
    assert solver.terms.accumulate == 0  # mechanics alone
    solver.add_force_evaluator(Gravity())
    assert solver.terms.accumulate == 1
    solver.fold_terms()
    assert solver.terms.accumulate == 0 and solver.terms.gravity_on == 1


def test_health_guard_reduces_once_per_chunk(monkeypatch):
    from brush_sim.dem import run
    from brush_sim.dem.solver import count_launches

    monkeypatch.setattr(run, "CHECK_STEPS", 50)
    sim = _cup("effects.inter_filament_contact=off", "effects.self_contact=off", fold=True)[0]
    with count_launches() as c:
        sim.advance(200)  # 4 chunks of 50 substeps
    assert c["health_kernel"] == 1 + 4  # E_0 at the start, then one reduction per chunk
    assert sim.launched()["health"] == 5 and sim.guard.checks == 4
