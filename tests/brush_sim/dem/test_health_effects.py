"""Effects and sensors that are off are neither launched nor computed nor reported (checked from the
outside: launched kernels, counters, summary keys); self-contact has its own switch; gravity is a
world vector, by default towards the workpiece."""

from __future__ import annotations

import math

import numpy as np
import pytest

SMALL = ["tool.filament_count=200", "model.elements_per_filament=8", "model.contact_stiffness_factor=0.1",
         "process.brushing_velocity=30", "outputs.wrench_sample_rate=20000", "model.node_pitch=0.0005"]


def _sim(*extra, scene="seed1_round_brush", **kw):
    from brush_sim.dem.run import Simulation
    from brush_sim.scene import load_scene

    return Simulation(load_scene(scene, overrides=(SMALL if scene == "seed1_round_brush" else []) + list(extra)), **kw)


def _hairpin(*extra):
    """One filament folded back onto itself (elements 4.. lie along 0..3, about one diameter away)."""
    from brush_sim.dem.run import Simulation
    from brush_sim.scene import load_scene

    scene = load_scene("seed1_round_brush", overrides=SMALL + list(extra))
    R = scene.tool.hub_radius
    # filament 0 folds; filament 1, on the far side of the hub, never meets it
    sim = Simulation(scene, clamps=(np.array([[0.0, R, 0.0], [0.0, -R, 0.0]]),
                                    np.array([[0.0, 1.0, 0.0], [0.0, -1.0, 0.0]])))
    # elements 0-3 straight out, 4 turned back by 160 deg, 5-7 back along 0-3 about one diameter away
    angles = np.array([0, 0, 0, 0, math.pi - 0.35, math.pi, math.pi, math.pi])
    state = sim.model.state()
    state.bend_filament(sim.model, 0, angles, axis=(0.0, 0.0, 1.0))
    return sim, state


@pytest.mark.parametrize("self_contact, expect", [("on", True), ("off", False)])
def test_self_contact_has_its_own_switch(self_contact, expect):
    from brush_sim.dem.contacts import FilamentContacts

    # inter-filament contact off, self-contact on: only same-filament pairs are searched (and the reverse)
    sim, state = _hairpin("effects.inter_filament_contact=off", f"effects.self_contact={self_contact}",
                          "outputs.contact_frequency=false")
    assert sim.analysis.effects["self_contact"].on is expect
    fcs = [ev for ev in sim.solver.force_evaluators if isinstance(ev, FilamentContacts)]
    assert bool(fcs) is expect
    if expect:
        fc = fcs[0]
        fc._rebuild(sim.model, state)
        pi, pj = fc.pairs()
        pairs = {(int(i), int(j)) for i, j in zip(pi, pj)}
        assert pairs and all(abs(i - j) > 1 for i, j in pairs)  # joint neighbours never
        assert any(i <= 2 and j >= 4 for i, j in pairs)  # the two legs of the hairpin
    sim.advance(4)
    assert ("pair_contact" in sim.launched()) is expect


def test_inter_filament_on_self_contact_off_keeps_no_same_filament_pair():
    from brush_sim.dem.contacts import FilamentContacts

    sim, state = _hairpin("effects.inter_filament_contact=on", "effects.self_contact=off")
    (fc,) = [ev for ev in sim.solver.force_evaluators if isinstance(ev, FilamentContacts)]
    fc._rebuild(sim.model, state)
    assert len(fc.pairs()[0]) == 0  # the other filament is far away: nothing left to pair


def test_gravity_is_a_world_vector_towards_the_workpiece_by_default():
    from brush_sim.dem.effects import STANDARD_GRAVITY, Gravity

    def g(sim):
        (ev,) = [e for e in sim.solver.force_evaluators if isinstance(e, Gravity)]
        return np.array(ev.acceleration)

    round_ = _sim("effects.gravity=on", "effects.inter_filament_contact=off")
    assert g(round_) == pytest.approx([0.0, -STANDARD_GRAVITY, 0.0])  # the plate is below the round brush (-y)
    cup = _sim("effects.inter_filament_contact=off", scene="seed2_cup_brush")
    assert g(cup) == pytest.approx([0.0, 0.0, -STANDARD_GRAVITY])  # the cup's plate is below it along -z
    given = _sim("effects.gravity=on", "effects.gravity_vector=[1.0, 2.0, 3.0]", "effects.inter_filament_contact=off")
    assert g(given) == pytest.approx([1.0, 2.0, 3.0])


def test_effects_and_sensors_that_are_off_are_not_launched_counted_or_reported():
    from brush_sim.dem.brush import Sector
    from brush_sim.dem.run import Simulation
    from brush_sim.process import hold
    from brush_sim.scene import load_scene

    def run(cf: str, grav: str):
        scene = load_scene("seed1_round_brush", overrides=SMALL + [
            "process.infeed=0.0005", "tool.filament_count=2000", "model.elements_per_filament=4",
            f"outputs.contact_frequency={cf}", f"effects.gravity={grav}", f"effects.air_drag={grav}"])
        prog = hold(position=(0, -(0.075 - 0.0005), 0), spindle_speed=400.0, surface_normal=(0, 1, 0),
                    orientation_xyzw=(0, 0, 0, 1), tip_envelope=0.075)
        sim = Simulation(scene, sector=Sector(start=-np.pi / 2 - 0.2, angle=0.4), program=prog)
        sim.sensors.set_window(True)
        sim.advance(300)
        return sim

    on, off = run("true", "on"), run("false", "off")
    assert on.sensors.counters()["element_contact_steps"] > 0 and off.sensors.counters()["element_contact_steps"] > 0
    assert on.sensors.counters()["onsets"] > 0 and on.sensors.arrays.cf_map.shape[0] > 1
    assert off.sensors.arrays.cf_map.shape == (1, 1)  # contact frequency off: no map allocated or fed
    for name in ("gravity", "air_drag"):
        assert name in on.launched() and name not in off.launched()
