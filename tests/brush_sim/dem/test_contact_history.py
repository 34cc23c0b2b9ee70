"""Element-element history: kept with its pair across pair-list rebuilds; list overflow counted;
collision onsets only after a real separation (gap and time apart)."""

from __future__ import annotations

import numpy as np
import pytest

from tests.brush_sim.dem._contact_harness import Bodies, sensors, settings

R, H = 0.55e-3, 1.25e-3


def _pair_contacts(bodies, **kw):
    from brush_sim.dem.contacts import FilamentContacts
    from brush_sim.dem.workpieces import Workpiece

    wpc = Workpiece(kind="plate", size=(0.01, 0.01), thickness=0.001, position=(0.0, -1.0, 0.0))  # far away
    sens = sensors(bodies.n)
    sens.pose = wpc.pose
    sens.set_window(True)
    return FilamentContacts(bodies.model, settings(**kw), sens, wpc), sens


def test_tangential_history_survives_a_neighbour_rebuild():
    # two parallel elements side by side (x), overlapping by 2 um; the second slides along its axis (y)
    delta, v = 2e-6, 1e-3
    b = Bodies(x=[(0.0, 0.0, 0.0), (2 * R - delta, 0.0, 0.0)], directions=[(0, 1, 0), (0, 1, 0)])
    fc, sens = _pair_contacts(b, mu_filament=1.0)
    k_t = 0.5 * 2.0e6  # r_t K_L (filament-filament)
    dt = 1e-7
    ft = []
    for step in range(60):
        b.set(x=[(0.0, 0.0, 0.0), (2 * R - delta, v * dt * step, 0.0)], v=[(0, 0, 0), (0, v, 0)])
        if step == 30:  # force a rebuild: pretend everything moved by more than the skin
            fc.ref_a.fill_(1.0e6)
        f = b.forces([fc], dt)
        ft.append(f[1, 1])
    assert sens.counters()["neighbor_rebuilds"] == 2
    # sticking (mu = 1): F_t = -K_t * v * dt * (steps in contact), straight through the rebuild
    expected = -k_t * v * dt * np.arange(1, 61)
    # (float32 geometry tilts the 4 N normal force by ~1e-7 rad: 1e-6 N of noise on the 1e-4..6e-3 N signal)
    assert np.array(ft) == pytest.approx(expected, abs=1e-6)
    assert [tuple(a) for a in zip(*fc.pairs())] == [(0, 1)]  # the pair, owned by the lower index
    assert sens.counters()["onsets"] == 1


def test_full_pair_list_is_counted_not_hidden():
    # element 0 touched by three others; the list holds two pairs
    d = 2 * R - 2e-6
    b = Bodies(x=[(0, 0, 0), (d, 0, 0), (-d, 0, 0), (0, 0, d)], directions=[(0, 1, 0)] * 4)
    fc, sens = _pair_contacts(b, pair_capacity=2)
    f = b.forces([fc], 1e-7)
    c = sens.counters()
    assert c["neighbor_overflow"] == 1 and c["element_contact_steps"] == 2
    assert np.linalg.norm(f.sum(axis=0)) < 1e-6 * np.abs(f).sum()  # the listed forces still balance


def test_initial_overlap_is_pinned_force_free_and_pushes_beyond_it():
    """Clamped neighbours that start 5 um into each other: no force at t = 0, K_L * (extra overlap) after."""
    d0, extra = 5e-6, 2e-6
    b = Bodies(x=[(0.0, 0.0, 0.0), (2 * R - d0, 0.0, 0.0)], directions=[(0, 1, 0), (0, 1, 0)])
    fc, sens = _pair_contacts(b, friction=False)
    rep = fc.pin_initial_overlaps(b.model, b.state)
    assert rep["pinned_pairs"] == 1 and rep["pinned_max_overlap"] == pytest.approx(d0, rel=1e-3)
    f = b.forces([fc], 1e-7)
    assert np.abs(f).max() == 0.0
    b.set(x=[(0.0, 0.0, 0.0), (2 * R - d0 - extra, 0.0, 0.0)])
    f = b.forces([fc], 1e-7)
    assert f[1, 0] == pytest.approx(2.0e6 * extra, rel=2e-3)  # K_L (filament) * extra overlap
    b.set(x=[(0.0, 0.0, 0.0), (2 * R + 1e-3, 0.0, 0.0)])  # far apart: the pinned pair stays listed
    b.forces([fc], 1e-7)
    hist = fc.pair_history(0, 1)
    assert hist["pinned"] and hist["offset"] == pytest.approx(d0, rel=1e-3)
    assert sens.counters()["onsets"] == 0  # a pinned pair pushing on from t = 0 is not a new collision


def test_a_collision_starts_only_after_a_real_separation():
    """Onsets under the separation rule (beyond 0.1 r since the last touch, which is longer than
    separation_time ago) against the two simpler rules counted beside it, for a scripted gap
    history (steps of 0.1 us)."""
    dt = 1e-7
    b = Bodies(x=[(0.0, 0.0, 0.0), (2 * R + 1e-3, 0.0, 0.0)], directions=[(0, 1, 0), (0, 1, 0)])
    fc, sens = _pair_contacts(b, friction=False, separation_time=5 * dt)  # 5 steps apart
    assert fc.steps_apart(dt) == 5
    touch, near, far = -1e-6, 0.5 * 0.1 * R, 2 * 0.1 * R  # overlap 1 um; gaps 0.05 r and 0.2 r
    script = ([touch] * 3 + [near] * 2 + [touch] * 2   # chatter within the gap: one collision
              + [far] * 2 + [touch]                     # apart for 2 steps only: still the same one
              + [far] * 8 + [touch] * 2                 # apart for 8 steps: a new collision
              + [far] * 8 + [near] * 3 + [touch])       # a slow approach through the gap band: new too
    for gap in script:
        b.set(x=[(0.0, 0.0, 0.0), (2 * R + gap, 0.0, 0.0)])
        b.forces([fc], dt)
    c = sens.counters()
    assert c["onsets"] == 3  # f_cp: the two filaments (one element each) under the time rule
    assert c["onsets_element_pairs"] == 3  # the element pair under the gap and time rule
    assert c["onsets_gap_only"] == 4  # every touch after the gap was exceeded since the last touch
    assert c["onsets_any_touch"] == 5  # every touch after a step without overlap
