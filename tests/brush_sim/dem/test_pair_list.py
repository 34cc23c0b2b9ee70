"""The CSR pair list (FilamentContacts) against a brute-force reference and against the slot table.

1. Random capsules at rest, fresh history: every element's force and torque equal the sum over
   *all* pairs of ``K_L delta n`` at the contact point, with the closest points found by
   a grid search refined by scipy.optimize (independent of the kernels' closed-form segment
   solution); the device list
   equals the host k-d-tree list (brush_sim.dem.pairlist).
2. A dense sector of the seed-1 tool (pinned initial overlaps) against the plate: the element
   forces and the dynamometer series of the pair list equal those of the slot table it replaced.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import minimize

from tests.brush_sim.dem._contact_harness import Bodies, sensors, settings

R, H = 0.55e-3, 1.25e-3
K_L = 2.0e6


def _closest(a1, b1, a2, b2):
    """Closest points of two segments: the best of a 41 x 41 grid of (s, t), refined by bounded
    minimisation from there (reference, independent of the kernels' closed-form solution)."""
    g = np.linspace(0.0, 1.0, 41)
    s, t = np.meshgrid(g, g, indexing="ij")
    p = a1 + (b1 - a1) * s[..., None]
    q = a2 + (b2 - a2) * t[..., None]
    k = np.unravel_index(np.argmin(np.sum((p - q) ** 2, axis=-1)), s.shape)

    def d2(st):
        return float(np.sum((a1 + (b1 - a1) * st[0] - a2 - (b2 - a2) * st[1]) ** 2))

    r = minimize(d2, [s[k], t[k]], bounds=[(0, 1), (0, 1)], method="L-BFGS-B",
                 options={"ftol": 1e-20, "gtol": 1e-14})
    s0, t0 = r.x
    return a1 + (b1 - a1) * s0, a2 + (b2 - a2) * t0


def _reference(x, axes):
    n = len(x)
    f = np.zeros((n, 3))
    tq = np.zeros((n, 3))
    for i in range(n):
        for j in range(i + 1, n):
            if np.linalg.norm(x[i] - x[j]) > 2 * H + 2 * R:
                continue
            p, q = _closest(x[i] - H * axes[i], x[i] + H * axes[i], x[j] - H * axes[j], x[j] + H * axes[j])
            d = np.linalg.norm(p - q)
            delta = 2 * R - d
            if delta <= 0:
                continue
            nrm = (p - q) / d
            c = p - nrm * (R - 0.5 * delta)
            force = K_L * delta * nrm
            f[i] += force
            f[j] -= force
            tq[i] += np.cross(c - x[i], force)
            tq[j] -= np.cross(c - x[j], force)
    return f, tq


def test_pair_list_forces_equal_a_brute_force_reference():
    from brush_sim.dem.contacts import FilamentContacts
    from brush_sim.dem.pairlist import host_pairs
    from brush_sim.dem.workpieces import Workpiece

    rng = np.random.default_rng(7)
    n = 24
    x = rng.uniform(-2.2e-3, 2.2e-3, (n, 3))
    d = rng.normal(size=(n, 3))
    axes = d / np.linalg.norm(d, axis=1)[:, None]
    b = Bodies(x=x, directions=axes, half_length=H)
    wpc = Workpiece(kind="plate", size=(0.01, 0.01), thickness=0.001, position=(0.0, -1.0, 0.0))
    sens = sensors(n)
    sens.pose = wpc.pose
    fc = FilamentContacts(b.model, settings(restitution=1.0, mu_filament=0.5), sens, wpc)
    f = b.forces([fc], 1e-7)
    tq = b.state.t.numpy().astype(np.float64)
    f_ref, t_ref = _reference(x.astype(np.float32).astype(np.float64), axes)
    assert sens.counters()["element_contact_steps"] > 10  # a crowded scene: many pairs touch
    scale = np.abs(f_ref).max()
    # float32 geometry: overlaps of um against 1e-3 m coordinates carry ~1e-10 m of rounding
    assert np.abs(f - f_ref).max() < 1e-3 * scale
    assert np.abs(tq - t_ref).max() < 1e-3 * scale * (H + R)
    # the device list (built in that step) is the host k-d tree list
    hp = host_pairs(x=b.state.x.numpy(), q=b.state.q.numpy(), radius=np.full(n, R), half_length=np.full(n, H),
                    filament=np.arange(n), index=np.zeros(n, int), kinematic=np.zeros(n, int),
                    is_tip=np.zeros(n, int), skin=fc.skin)
    dev = set(zip(*(a.tolist() for a in fc.pairs())))
    host = set(zip(hp.i.tolist(), hp.j.tolist()))
    near_edge = np.abs(hp.distance - (2 * R + fc.skin)) < 1e-9
    assert dev == host or dev.symmetric_difference(host) <= set(zip(hp.i[near_edge], hp.j[near_edge]))


def _sector_sim(cls_name):
    from brush_sim.dem import contacts
    from brush_sim.dem.brush import Sector
    from brush_sim.dem.run import Simulation
    from brush_sim.scene import load_scene

    scene = load_scene("seed1_round_brush", overrides=["model.elements_per_filament=5", "model.contact_slots=31",
                                                       "process.infeed=0.003", "outputs.contact_frequency=false"])
    cls = getattr(contacts, cls_name)

    class Sim(Simulation):
        def _filament_contacts(self, _cls):
            return super()._filament_contacts(cls)

    # a 5 deg sector just before the contact zone (plate at its start pose: 1.5 mm clearance)
    return Sim(scene, sector=Sector(start=math.radians(-100.0), angle=math.radians(5.0)))


def test_pair_list_reproduces_the_slot_table_on_a_dense_sector():
    sims = {k: _sector_sim(k) for k in ("FilamentContacts", "SlotFilamentContacts")}
    new, old = sims["FilamentContacts"], sims["SlotFilamentContacts"]
    assert new.pinned["pinned_pairs"] == old.pinned["pinned_pairs"] > 20  # RSA roots overlap at t = 0
    for sim in sims.values():
        p = sim.program
        sim.driver.set_keyframes(p.times, p.positions)
        # bend the filaments: a fixed tip-ward kick, so that element pairs come and go
        st = sim.state.numpy()
        sim.state.set_numpy(v=st["v"] + np.array([0.0, 0.0, 3.0], np.float32))
    for _ in range(6):
        for sim in sims.values():
            sim.advance_steps(60)
        fa, fb = new.state.numpy(), old.state.numpy()
        # the same forces summed in another order: float32 rounding only (one ulp of x at 0.07 m is 7.5e-9 m)
        assert np.abs(fa["x"] - fb["x"]).max() < 4 * np.spacing(np.float32(0.08))
        assert np.abs(fa["v"] - fb["v"]).max() < 1e-3 * np.abs(fb["v"]).max()
    ca, cb = new.sensors.counters(), old.sensors.counters()
    assert cb["slot_overflow"] == 0
    # pinned pairs sit at zero effective overlap, where float32 rounding decides touch or not: the
    # contact-step counts agree to 1 % (forces of such touches are ~K_L * 1e-10 m, invisible above)
    assert cb["element_contact_steps"] > 0
    assert abs(ca["element_contact_steps"] - cb["element_contact_steps"]) <= 0.01 * cb["element_contact_steps"]


def _sector_pair_sims(*names, kick=(0.0, 0.0, 3.0), every=1):
    """The dense sector of `_sector_sim` per contacts class, every ``every``-th filament kicked."""
    sims = {k: _sector_sim(k) for k in names}
    for sim in sims.values():
        p = sim.program
        sim.driver.set_keyframes(p.times, p.positions)
        st = sim.state.numpy()
        hit = (sim.model.element_filament.numpy() % every == 0)[:, None]
        sim.state.set_numpy(v=st["v"] + np.where(hit, np.array(kick, np.float32), np.float32(0.0)))
        sim.sensors.set_window(True)  # onsets are counted in the window only
    return sims




def _history(fc):
    """(i, j) -> (delta0, xi, touch, far) of every listed pair (host read)."""
    i, j = fc.pairs()
    lv = fc.live
    d0, xi, touch, far = (lv[k].numpy() for k in ("delta0", "xi", "touch", "far"))
    return {(int(a), int(b)): (float(d0[p]), tuple(xi[p]), int(touch[p]), int(far[p]))
            for p, (a, b) in enumerate(zip(i, j))}


def test_one_pass_rebuild_lists_the_pairs_of_the_two_pass_one_and_of_the_host_tree():
    """The one-pass rebuild over half shells (GatherFilamentContacts, route "gather") against the
    two-pass one (ScanFilamentContacts) on a dense sector in motion: the same pairs with the same
    history after every chunk (rebuilds included), the same counters; and a rebuild from the state
    now lists what the host k-d tree lists from it."""
    from brush_sim.dem.pairlist import host_pairs

    sims = _sector_pair_sims("GatherFilamentContacts", "ScanFilamentContacts")
    new, old = sims["GatherFilamentContacts"], sims["ScanFilamentContacts"]
    fn, fo = new.filament_contacts, old.filament_contacts
    assert (fn.rebuild_route, fo.rebuild_route) == ("gather", "scan")
    for _ in range(4):
        for sim in sims.values():
            sim.advance_steps(60)
        hn, ho = _history(fn), _history(fo)
        assert hn.keys() == ho.keys()
        for key, value in ho.items():
            a = hn[key]
            assert a[2:] == value[2:], key  # touch stamp, separated flag
            assert abs(a[0] - value[0]) <= 1e-3 * abs(value[0]) + 1e-12  # the same forces summed in another order
    cn, co = new.sensors.counters(), old.sensors.counters()
    assert cn["neighbor_rebuilds"] == co["neighbor_rebuilds"] >= 2
    assert cn["neighbor_overflow"] == co["neighbor_overflow"] == 0
    assert cn["onsets"] == co["onsets"] and cn["onsets_element_pairs"] == co["onsets_element_pairs"]
    # every pair as (lower, higher), once; rows grouped by owner, sorted by partner
    i, j = (a[fn.pinned:] for a in fn.pairs())
    assert np.all(i < j) and len(set(zip(i.tolist(), j.tolist()))) == len(i)
    ends = fn.row_end.numpy()
    owner = np.repeat(np.arange(fn.n), np.diff(np.concatenate([[0], ends])))
    assert np.all((i == owner) | (j == owner))
    partner = i + j - owner
    assert np.all((np.diff(partner) > 0) | (np.diff(owner) > 0))
    # a rebuild from the state now: the host tree's list from that state, the pinned prefix aside
    m = new.model
    fn._rebuild(m, new.state)
    hp = host_pairs(x=new.state.x.numpy(), q=new.state.q.numpy(), radius=m.element_radius.numpy(),
                    half_length=m.element_half_length.numpy(), filament=m.element_filament.numpy(),
                    index=m.element_index.numpy(), kinematic=m.element_kinematic.numpy(),
                    is_tip=fn.is_tip.numpy(), skin=fn.skin)
    pi, pj = fn.pairs()
    pinned = set(zip(pi[:fn.pinned].tolist(), pj[:fn.pinned].tolist()))
    searched = set(zip(pi[fn.pinned:].tolist(), pj[fn.pinned:].tolist()))
    host = set(zip(hp.i.tolist(), hp.j.tolist())) - pinned
    near_edge = set(zip(hp.i[np.abs(hp.distance - (2 * R + fn.skin)) < 1e-8].tolist(),
                        hp.j[np.abs(hp.distance - (2 * R + fn.skin)) < 1e-8].tolist()))
    assert len(host) > 100 and searched.isdisjoint(pinned)
    assert searched.symmetric_difference(host) <= near_edge


def _reference_pairs(fc, model):
    """The pairs (i < j) whose *reference* shapes (each element's hub-frame ends at its last
    re-referencing, ``ref_a``/``ref_b``) are closer than contact distance + skin, of the kinds
    searched, the pinned prefix aside; and those within 1e-8 m of that limit (float32 vs float64)."""
    from scipy.spatial import cKDTree

    from brush_sim.dem.pairlist import segment_distance

    a, b = fc.ref_a.numpy().astype(np.float64), fc.ref_b.numpy().astype(np.float64)
    r = model.element_radius.numpy().astype(np.float64) * fc.params.radius_scale
    fil, idx, kin = (getattr(model, k).numpy() for k in ("element_filament", "element_index", "element_kinematic"))
    cand = cKDTree(0.5 * (a + b)).query_pairs(fc.query_radius, output_type="ndarray")
    i, j = np.sort(cand, axis=1).T
    keep = ~((fil[i] == fil[j]) & (np.abs(idx[i] - idx[j]) <= 1)) & ~((kin[i] != 0) & (kin[j] != 0))
    i, j = i[keep], j[keep]
    d = segment_distance(a[i], b[i], a[j], b[j])[0] - (r[i] + r[j] + fc.skin)
    pi, pj = fc.pairs()
    pinned = set(zip(pi[:fc.pinned].tolist(), pj[:fc.pinned].tolist()))
    inside = set(zip(i[d < 0].tolist(), j[d < 0].tolist())) - pinned
    edge = set(zip(i[np.abs(d) < 1e-8].tolist(), j[np.abs(d) < 1e-8].tolist()))
    return inside, edge


def test_refresh_rebuild_keeps_every_contact_and_the_forces_of_the_full_rebuild():
    """The refresh rebuild (FilamentContacts: only the elements that moved get new references and a
    search) against full rebuilds (ScanFilamentContacts) on a dense sector in motion: the same
    states up to float32 rounding, the same contact steps and collision onsets; its list is exactly
    the pairs closer than contact distance + skin by the references it holds (the invariant that
    keeps every contact listed), it holds every pair touching now, and it re-referenced only part
    of the elements."""
    from brush_sim.dem.pairlist import host_pairs

    sims = _sector_pair_sims("FilamentContacts", "ScanFilamentContacts", every=3)
    new, old = sims["FilamentContacts"], sims["ScanFilamentContacts"]
    fn = new.filament_contacts
    assert fn.rebuild_route == "refresh"
    moved = []
    for _ in range(4):
        for sim in sims.values():
            sim.advance_steps(60)
        moved.append(int(fn.moved.numpy().sum()))
        fa, fb = new.state.numpy(), old.state.numpy()
        assert np.abs(fa["x"] - fb["x"]).max() < 4 * np.spacing(np.float32(0.08))
        assert np.abs(fa["v"] - fb["v"]).max() < 1e-3 * np.abs(fb["v"]).max()
        inside, edge = _reference_pairs(fn, new.model)
        pi, pj = fn.pairs()
        searched = set(zip(pi[fn.pinned:].tolist(), pj[fn.pinned:].tolist()))
        assert len(inside) > 100 and searched.symmetric_difference(inside) <= edge
    cn, co = new.sensors.counters(), old.sensors.counters()
    assert cn["neighbor_rebuilds"] >= co["neighbor_rebuilds"] >= 2 and cn["neighbor_overflow"] == 0
    assert cn["element_contact_steps"] == co["element_contact_steps"] > 0
    assert cn["onsets"] == co["onsets"]  # f_cp (filament-pair collisions)
    assert 0 < max(moved) < fn.n  # a refresh, not a full rebuild
    m = new.model
    touching = host_pairs(x=new.state.x.numpy(), q=new.state.q.numpy(), radius=m.element_radius.numpy(),
                          half_length=m.element_half_length.numpy(), filament=m.element_filament.numpy(),
                          index=m.element_index.numpy(), kinematic=m.element_kinematic.numpy(),
                          is_tip=fn.is_tip.numpy(), skin=0.0)
    listed = set(zip(*(a.tolist() for a in fn.pairs())))
    assert len(touching) > 20 and set(zip(touching.i.tolist(), touching.j.tolist())) <= listed


def test_a_rebuild_counts_elements_past_half_the_skin():
    """The pair list's no-miss rule (every element within skin / 2 of its reference at a rebuild) is
    watched: elements found beyond it are counted (``pair_list_late``), those within it are not."""
    from brush_sim.dem.contacts import FilamentContacts
    from brush_sim.dem.workpieces import Workpiece

    rng = np.random.default_rng(3)
    n = 12
    x = rng.uniform(-3e-3, 3e-3, (n, 3))
    b = Bodies(x=x, directions=np.tile([0.0, 0.0, 1.0], (n, 1)), half_length=H)
    wpc = Workpiece(kind="plate", size=(0.01, 0.01), thickness=0.001, position=(0.0, -1.0, 0.0))
    sens = sensors(n)
    sens.pose = wpc.pose
    fc = FilamentContacts(b.model, settings(restitution=1.0, mu_filament=0.5), sens, wpc)
    fc.pin_initial_overlaps(b.model, b.state)  # the first list: references at x
    shift = np.zeros((n, 3))
    shift[:3, 0] = 0.6 * fc.skin   # three elements past skin / 2
    shift[3:6, 0] = 0.4 * fc.skin  # three moved, but within it
    b.set(x=x + shift)
    fc._rebuild(b.model, b.state)
    assert sens.counters()["pair_list_late"] == 3


def test_graph_steps_bound_the_rebuild_lag():
    """Substeps per graph: an element at 1.25x the kinematic hub-frame speed plus the release
    vibration moves at most the trigger in one graph and one substep more; at the seed-1 tool's
    30 m/s and dt 59.65 ns that is 20 without the release (32 until ~23 m/s) and 12 with the 18.6 m/s
    of 1 mm (the health guard's release speed); a full-tool run gets the guard's figures."""
    from brush_sim.dem.contacts import LAG_SPEED_FACTOR, lag_graph_steps

    dt, trig = 59.65e-9, 5.0e-5
    for v in (1.0, 10.0, 24.0, 30.0, 60.0, 1e4):
        for rel in (0.0, 18.6):
            n = lag_graph_steps(trig, v, dt, release=rel)
            u = LAG_SPEED_FACTOR * v + rel
            assert n % 2 == 0 and 2 <= n <= 32
            assert n == 2 or (n + 1) * dt * u <= trig
            assert n == 32 or (n + 3) * dt * u > trig
    assert lag_graph_steps(trig, 30.0, dt) == 20
    assert lag_graph_steps(trig, 30.5, dt, release=18.64) == 12
    assert lag_graph_steps(trig, 0.0, dt) == 32


def test_a_simulation_bounds_the_lag_with_the_guards_speeds():
    from brush_sim.dem.contacts import lag_graph_steps
    from brush_sim.dem.run import Simulation
    from brush_sim.scene import load_scene

    sim = Simulation(load_scene("seed1_round_brush", overrides=["tool.filament_count=300", "model.elements_per_filament=4",
                                                                "effects.inter_filament_contact=on"]))
    b = sim.guard.bounds
    assert b.release_speed > 0 and sim.filament_contacts is not None
    assert sim.solver.graph_steps == lag_graph_steps(sim.filament_contacts.trigger, b.tip_speed + b.workpiece_speed,
                                                     sim.dt, release=b.release_speed)
    assert sim.solver.graph_steps < lag_graph_steps(sim.filament_contacts.trigger, b.tip_speed + b.workpiece_speed,
                                                    sim.dt)


def test_pairs_dropped_for_room_are_found_again_once_there_is_room():
    """The refresh rebuild keeps the listed pairs of elements that did not move: a pair dropped for
    lack of row room must not stay dropped for that reason, so a rebuild after an overflow searches
    every element again."""
    import warp as wp

    from brush_sim.dem.contacts import FilamentContacts
    from brush_sim.dem.workpieces import Workpiece

    a = np.radians([0.0, 120.0, 240.0])
    # element 0 with three neighbours 1.2 mm away (contact 1.1 mm + skin 0.2 mm: listed, none
    # overlapping), the neighbours 2.1 mm from each other (not listed)
    x = np.vstack([[0.0, 0.0, 0.0], np.c_[1.2e-3 * np.cos(a), 1.2e-3 * np.sin(a), np.zeros(3)]])
    b = Bodies(x=x, directions=np.tile([0.0, 0.0, 1.0], (4, 1)), half_length=H)
    wpc = Workpiece(kind="plate", size=(0.01, 0.01), thickness=0.001, position=(0.0, -1.0, 0.0))
    sens = sensors(4)
    sens.pose = wpc.pose
    fc = FilamentContacts(b.model, settings(restitution=1.0, mu_filament=0.5), sens, wpc)
    assert fc.rebuild_route == "refresh"
    fc.pin_initial_overlaps(b.model, b.state)
    assert set(zip(*(p.tolist() for p in fc.pairs()))) == {(0, 1), (0, 2), (0, 3)}
    fc.row_capacity = 2  # room for two of element 0's three pairs
    fc.row_j = wp.zeros((4, 2), dtype=wp.int32, device=fc.device)
    fc._rebuild(b.model, b.state)
    assert sens.counters()["neighbor_overflow"] == 1 and len(fc.pairs()[0]) == 2
    far = x.copy()
    far[1] += [0.0, 0.0, 0.05]  # element 1 leaves: room for both others
    b.set(x=far)
    fc._rebuild(b.model, b.state)
    assert set(zip(*(p.tolist() for p in fc.pairs()))) == {(0, 2), (0, 3)}


def test_the_deferred_rebuild_of_cuda_graphs_run_on_cpu_graphs():
    """The path CUDA runs take (the flag gathered over a captured graph, the rebuild between
    replays in `after_graph`, the lag rule), forced on Warp's CPU graphs: rebuilds happen, none
    finds an element past skin / 2, and the motion is the in-graph rebuild's within float32 rounding."""
    sims = _sector_pair_sims("FilamentContacts", "ScanFilamentContacts")
    now, ref = sims["FilamentContacts"], sims["ScanFilamentContacts"]
    fd = now.filament_contacts
    fd.defer_rebuild = True
    assert now.solver.use_graphs and now.solver.graph_steps == ref.solver.graph_steps
    flags = []
    for _ in range(4):
        for sim in sims.values():
            sim.advance_steps(sim.solver.graph_steps * max(4, -(-80 // sim.solver.graph_steps)))  # >= 80 substeps in whole graphs
        flags.append(int(fd.flag.numpy()[0]))
        a, b = now.state.numpy(), ref.state.numpy()
        assert np.abs(a["x"] - b["x"]).max() < 16 * np.spacing(np.float32(0.08))
    c = now.sensors.counters()
    assert c["neighbor_rebuilds"] >= 2 and c["pair_list_late"] == 0 and c["neighbor_overflow"] == 0
    assert not any(flags)  # every flagged rebuild was done between replays
    assert abs(c["element_contact_steps"] - ref.sensors.counters()["element_contact_steps"]) <= \
        0.01 * ref.sensors.counters()["element_contact_steps"]
    # a rebuild between replays re-orders the list: touching() refuses to index the old one until a step ran
    fd.flag.fill_(1)
    fd.after_graph(now.model, now.state)
    with pytest.raises(RuntimeError, match="rebuilt between graph replays"):
        fd.touching()
    now.advance_steps(1)
    pi, pj = fd.pairs()
    assert all(pi[k] < pj[k] for k in fd.touching())
