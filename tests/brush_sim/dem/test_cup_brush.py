"""The seed-2 cup brush: tip reach, the initial-overlap rules (pin / exclude) and first contact.

Short CPU runs (a few hundred steps of the 360-element scene). Figures checked against beam
formulas: axial stiffness E A / l_free in series with the contact spring, tilt tan(10 deg) of a
column's force, docs/stability.md ("The cup brush (seed 2), measured").
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from brush_sim.errors import UserError
from brush_sim.scene import SceneError, load_scene


def _sim(*overrides, keep_going=False):
    from brush_sim.dem.run import Simulation

    sim = Simulation(load_scene("seed2_cup_brush", overrides=list(overrides)), keep_going=keep_going)
    sim.driver.set_keyframes(sim.program.times, sim.program.positions)
    return sim




def _tuft_pairs(scene) -> set[tuple[int, int]]:
    """Inner-outer rod pairs closer than d_f at their roots, from the circles alone (rods ordered
    circle by circle, then by angle, as brush_sim.tool.layout.cup_brush_clamps orders them)."""
    pos = []
    for c in scene.tool.circles:
        phi = c.phase + 2 * math.pi * np.arange(c.count) / c.count
        pos += [(0.5 * c.diameter * math.cos(p), 0.5 * c.diameter * math.sin(p)) for p in phi]
    n_in = scene.tool.circles[0].count
    xy = np.array(pos)
    out = set()
    for a in range(n_in):
        for b in range(n_in, len(xy)):
            if np.linalg.norm(xy[a] - xy[b]) < scene.tool.filament_diameter:
                out.add((a, b))
    return out


def test_initial_overlaps_rule_is_validated():
    with pytest.raises(SceneError, match=r"model.initial_overlaps = 'merge': allowed: 'pin' or 'exclude'"):
        load_scene("seed2_cup_brush", overrides=["model.initial_overlaps=merge"])
    from brush_sim.dem.contacts import ContactSettings

    with pytest.raises(UserError, match="initial_overlaps = 'glue': allowed: pin, exclude"):
        ContactSettings(k_workpiece=1.0, k_filament=1.0, initial_overlaps="glue")


def test_start_gap_zero_touches_without_overlap():
    """The plate at the lowest point of the tilted tip caps: no force at t = 0, contact at once (the
    reach l_f cos(theta) put every tip r (1 - cos theta) = 6.8 um into the plate: ~480 N each)."""
    from brush_sim.motion import cup_tip_reach

    sc = load_scene("seed2_cup_brush")
    tool = sc.tool
    r = 0.5 * tool.filament_diameter
    assert cup_tip_reach(tool) - tool.filament_length * math.cos(tool.mount_angle) == pytest.approx(
        r * (1 - math.cos(tool.mount_angle)), rel=1e-9)
    sim = _sim("process.start_gap=0", "model.initial_overlaps=exclude")
    sim.advance(20)
    tips = sim.sensors.tip_forces()
    # 20 steps at 0.01 m/s: 22 nm of feed, at most k_w x 22 nm = 1.6 N on a tip
    assert tips[:, 0].max() < 2.0 * sim.contact.k_workpiece * 20 * sim.dt * 0.01
    assert (tips[:, 0] > 0).sum() >= 30  # and (nearly) every tip touches


def test_exclude_keeps_tuft_members_apart_pin_holds_their_overlap():
    """The published circles (diameters 5.34 / 6.23 mm) overlap each inner rod with its two outer
    neighbours along the free length: "exclude" lists exactly those 24 filament pairs, keeps every
    element pair of them out of the searched list through rebuilds and never lets them touch;
    "pin" holds them as offsets (> 0.15 mm)."""
    sc = load_scene("seed2_cup_brush")
    expected = _tuft_pairs(sc)
    assert len(expected) == 24

    pin = _sim("model.initial_overlaps=pin")
    fp = pin.filament_contacts
    fil = pin.model.host["element_filament"]
    i, j = fp.pairs()
    offs = fp.pin_offset.numpy()[:fp.pinned]
    cross = fil[i[:fp.pinned]] != fil[j[:fp.pinned]]
    assert {(int(a), int(b)) for a, b in zip(fil[i[:fp.pinned]][cross], fil[j[:fp.pinned]][cross])} == expected
    assert offs[cross].max() > 1.5e-4  # 0.29 mm at the root

    sim = _sim("process.start_gap=0", "model.initial_overlaps=exclude", keep_going=True)
    fc = sim.filament_contacts
    assert {tuple(map(int, p)) for p in fc.excluded_filament_pairs} == expected
    assert sim.pinned["excluded_filament_pairs"] == 24
    # every element pair of the 24 (but the 2 x 2 kinematic ones), and the 8 pairs k, k + 2 of each rod
    # (capsules as long as thick touch end to end at rest)
    assert sim.pinned["excluded_element_pairs"] == 24 * (10 * 10 - 2 * 2) + 36 * 8 == fc.pinned
    assert sim.pinned["pinned_pairs"] == 0
    fil = sim.model.host["element_filament"]
    key = {a * 1000 + b for a, b in expected}
    rebuilds0 = sim.sensors.counters()["neighbor_rebuilds"]
    touched = set()
    for _ in range(6):
        sim.advance(50)
        touched |= {int(p) for p in fc.touching()}
        fc._rebuild(sim.model, sim.state)  # a device rebuild of the searched list, as a flagged one runs
        i, j = fc.pairs()
        s_i, s_j = fil[i[fc.pinned:]], fil[j[fc.pinned:]]
        assert not (set((np.minimum(s_i, s_j) * 1000 + np.maximum(s_i, s_j)).tolist()) & key)
    assert sim.sensors.counters()["neighbor_rebuilds"] >= rebuilds0 + 6
    # the excluded tuft pairs still overlap by up to 0.3 mm (the geometry), yet none of them touches
    from brush_sim.dem.pairlist import host_pairs

    h = {k: sim.model.host[k] for k in ("element_radius", "element_half_length", "element_index",
                                        "element_kinematic")}
    hp = host_pairs(x=sim.state.x.numpy(), q=sim.state.q.numpy(), radius=h["element_radius"],
                    half_length=h["element_half_length"], filament=fil, index=h["element_index"],
                    kinematic=h["element_kinematic"], is_tip=fc.is_tip.numpy(), skin=0.0)
    in_tuft = np.isin(np.minimum(fil[hp.i], fil[hp.j]) * 1000 + np.maximum(fil[hp.i], fil[hp.j]), list(key))
    assert in_tuft.sum() > 200 and hp.overlap[in_tuft].max() > 2.5e-4
    assert not (touched & set(range(fc.pinned)))
    assert np.all(fc.pin_offset.numpy()[:fc.pinned] >= 1.0)


def test_first_contact_loads_the_rods_as_columns():
    """Tips stuck at first contact: the tip force lies along the rod (F_t / F_n = tan 10 deg < mu
    0.44) and the plate force follows the axial stiffness E A / l_free in series with the contact
    spring (the excluded self pairs k, k + 2 no longer stiffen them: pinned, the tips carried 2.5 x
    as much); a plate friction below tan 10 deg: the tips slide at mu."""
    from brush_sim.materials import get_material

    sim = _sim("process.start_gap=0", "model.initial_overlaps=exclude", "model.friction_workpiece=0.44")  # seed 2's mu
    steps = 400
    sim.advance(steps)
    tips = sim.sensors.tip_forces()
    on = tips[:, 0] > 0.5
    assert on.sum() >= 30
    ratio = np.median(tips[on, 1] / tips[on, 0])
    assert ratio == pytest.approx(math.tan(sim.scene.tool.mount_angle), rel=0.15)
    tool = sim.scene.tool
    mat = get_material(tool.material)
    area = math.pi * tool.filament_diameter**2 / 4
    l_free = tool.filament_length * (1 - tool.fixed_root_elements / sim.scene.model.elements_per_filament)
    k_axial = mat.E * area / l_free
    k = 1.0 / (1.0 / k_axial + 1.0 / sim.contact.k_workpiece)
    feed = sim.scene.process.feed_rate * sim.sim_time
    column = k * feed * math.cos(tool.mount_angle) ** 2
    assert tips[on, 0].mean() == pytest.approx(column, rel=0.1)
    h = sim.health
    assert h["status"] == "ok"  # 0.45 um of feed: in bounds
    assert h["maxima"]["stress"] < 0.2 * h["bounds"]["stress"] and h["maxima"]["speed"] < 0.5

    slide = _sim("process.start_gap=0", "model.initial_overlaps=exclude", "model.friction_workpiece=0.1")
    slide.advance(steps)
    tips = slide.sensors.tip_forces()
    on = tips[:, 0] > 0.02  # sliding, the rods splay: F_n ~ 3 E I / (l^3 sin^2 10 deg) x feed, ~0.4 N
    assert on.sum() >= 30 and tips[on, 0].max() < 0.2 * column
    assert np.median(tips[on, 1] / tips[on, 0]) == pytest.approx(0.1, rel=0.02)


def test_the_scene_keeps_the_seed_passes_and_slides_its_tips():
    """The scene's departures from seed 2 stay what docs/stability.md says: passes of the seed's
    0.283 s at 0.15 m/s, tufts excluded, plate friction below tan(tilt) (no jamming)."""
    from brush_sim.process import program_from_scene

    sc = load_scene("seed2_cup_brush")
    assert sc.model.initial_overlaps == "exclude"
    assert sc.model.friction_workpiece < math.tan(sc.tool.mount_angle)
    for name in ("pass_1", "pass_2"):
        t0, t1 = program_from_scene(sc).window(name)
        assert t1 - t0 == pytest.approx(0.404 - 0.121, rel=1e-6)
    # at the ends of the path the tip circle reaches at most 0.2 mm past the plate's edge (0.14 mm; a
    # path of the plate's 51.5 mm put the axis on the edge, half the tips off the plate)
    half = 0.5 * sc.workpiece.size[0]
    assert 0.5 * sc.process.path_length + sc.tool.tip_radius < half + 0.2e-3
