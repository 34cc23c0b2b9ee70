"""Element-element history: kept across neighbour-list rebuilds by partner id; slot overflow counted."""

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
    assert fc.partner.numpy()[0, 0] == 1  # element 0 owns the pair, keyed by partner id 1
    assert sens.counters()["onsets"] == 1


def test_full_slot_table_is_counted_not_hidden():
    # element 0 touched by three others with one slot each
    d = 2 * R - 2e-6
    b = Bodies(x=[(0, 0, 0), (d, 0, 0), (-d, 0, 0), (0, 0, d)], directions=[(0, 1, 0)] * 4)
    fc, sens = _pair_contacts(b, slots=1)
    f = b.forces([fc], 1e-7)
    c = sens.counters()
    assert c["slot_overflow"] == 2 and c["element_contact_steps"] == 3
    assert np.linalg.norm(f.sum(axis=0)) < 1e-6 * np.abs(f).sum()  # forces still applied, balanced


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
    b.set(x=[(0.0, 0.0, 0.0), (2 * R + 1e-3, 0.0, 0.0)])  # far apart: the pinned slot stays
    b.forces([fc], 1e-7)
    assert fc.partner.numpy()[0, 0] == 1 and fc.offset.numpy()[0, 0] == pytest.approx(d0, rel=1e-3)
    assert sens.counters()["onsets"] == 0  # a pinned pair pushing again is not a new contact
