"""Striking (brush_sim.realtime.strike): the tips' first-mode flight against closed-form cases, and the
model with it on: same mean forces (each pass keeps its impulse), a broken trace where the tips strike."""

from __future__ import annotations

import math

import numpy as np
import pytest

from brush_sim.realtime import Calibration, RealtimeBrush
from brush_sim.realtime.strike import FIRST_MODE_MASS, contact_masks, strike_number
from brush_sim.scene import load_scene


class ConstantForce:
    """A beam whose restoring force is F0 for any deflection > 0 (the column-loaded plateau), with the
    first table infeed e[1] of the real tables."""

    def __init__(self, F0, e1=2.5e-4):
        self.F0, self.e = F0, np.array([0.0, e1])

    def __call__(self, beta, e):
        return np.where(np.asarray(e) > 0, self.F0, 0.0) * np.ones(np.shape(beta))


def _pass(reach=0.0745, omega=400.0, infeed=0.002, n=4001):
    h = reach - infeed
    pmax = math.acos(h / reach) + 2e-3
    phi = np.linspace(-pmax, pmax, n)
    return phi, reach * np.cos(phi) - h, reach, omega


def _runs(mask):
    """(start, length) of the runs of True."""
    d = np.diff(np.r_[0, mask.astype(int), 0])
    s, e = np.nonzero(d == 1)[0], np.nonzero(d == -1)[0]
    return list(zip(s, e - s))


def test_quasi_static_without_mass_and_tips_on_the_surface_when_slow():
    phi, e, reach, _ = _pass()
    F = ConstantForce(0.5)
    np.testing.assert_array_equal(contact_masks(F, phi, e, 400.0, reach, 0.0, np.array([1.0])), (e > 0)[None, :])
    # 0.1 m/s: the strike's rebound lands within a step; the tip stays on the surface
    slow = contact_masks(F, phi, e, 0.1 / reach, reach, 7e-6, np.array([0.5]))[0]
    assert slow[e > 0].mean() > 0.999


def test_strike_lasts_half_a_period_then_a_ballistic_flight():
    phi, e, reach, omega = _pass()
    m, F0, r = 7.2e-6, 0.8, 1.0
    F = ConstantForce(F0)
    mask = contact_masks(F, phi, e, omega, reach, m, np.array([r]))[0]
    dt = (phi[1] - phi[0]) / omega
    runs = _runs(mask)
    # first contact: half a period of the tip mass on the initial stiffness F(e1) / e1
    t_c = math.pi * math.sqrt(m * F.e[1] / F0)
    assert runs[0][1] * dt == pytest.approx(t_c, abs=2 * dt)
    # then a flight: launched at r times the entry approach speed relative to the surface, back after
    # 2 v / (F0 / m - reach omega^2 cos phi) (the surface's own curvature, phi near the launch point)
    k0 = runs[0][0]
    v_n = reach * omega * math.sin(-phi[k0])
    k1 = k0 + runs[0][1]
    a = F0 / m - reach * omega**2 * math.cos(phi[k1])
    flight = (runs[1][0] - k1) * dt
    assert flight == pytest.approx(2 * r * v_n / a, rel=0.05)
    # no restitution: no flight after the strike
    plastic = contact_masks(F, phi, e, omega, reach, m, np.array([0.0]))[0]
    assert plastic[e > 0].mean() > 0.99


def test_strike_number_of_the_seed1_grid():
    # passage through the zone over the first bending period (2.5 ms): 0.33 at 30 m/s and 1 mm
    assert strike_number(30.0, 0.001, 0.075, 2.5e-3) == pytest.approx(0.33, abs=0.01)
    assert strike_number(10.0, 0.001, 0.075, 2.5e-3) == pytest.approx(0.98, abs=0.02)


CAL = Calibration(source={"note": "test"})
STRIKE = CAL.with_values(tip_mass=FIRST_MODE_MASS, strike_restitution=1.0, strike_damping=0.5, strike_scatter=0.1)


def _sector(v, a, cal):
    from brush_sim.realtime import run_realtime

    sc = load_scene("seed1_round_brush", overrides=["tool.filament_count=1000", f"process.brushing_velocity={v}",
                                                     f"process.infeed={a}", "model.elements_per_filament=10"])
    return run_realtime(sc, sector_deg=60, calibration=cal, progress=False)


def test_striking_keeps_the_forces_and_breaks_the_trace_of_a_fast_tool():
    off, on = _sector(30, 0.002, CAL), _sector(30, 0.002, STRIKE)
    assert on.extra["brush"].striking and not off.extra["brush"].striking
    for key in ("mean_normal_force", "mean_tangential_force"):  # each pass keeps its impulse
        assert on.summary[key] == pytest.approx(off.summary[key], rel=0.01)
    assert on.summary["contact_area"] < 0.75 * off.summary["contact_area"]  # broken traces
    # the wrench carries the strikes: the same mean, a larger swing while the sector covers the zone
    w0, w1 = on.summary["window"]
    win = (on.times > w0) & (on.times <= w1)
    assert np.std(on.force[win, 1]) > 1.2 * np.std(off.force[win, 1])
    # a slow tool hardly strikes
    slow_off, slow_on = _sector(10, 0.002, CAL), _sector(10, 0.002, STRIKE)
    assert slow_on.summary["contact_area"] == pytest.approx(slow_off.summary["contact_area"], rel=0.05)


def test_striking_is_the_fast_path_only_and_bad_constants_are_refused():
    from brush_sim.errors import UserError

    cup = RealtimeBrush(load_scene("seed2_cup_brush"), calibration=STRIKE)
    assert cup.path == "general" and not cup.striking
    for bad in ({"tip_mass": -1.0}, {"strike_restitution": 1.5}, {"strike_scatter": 2.0}, {"strike_damping": -1}):
        with pytest.raises(UserError, match="strike"):
            CAL.with_values(**bad)


def test_full_tool_with_the_stored_calibration_strikes_and_is_faster_than_real_time():
    # the real-time budget with striking on (docs/fidelity.md: RTF 7.4-7.7 on the vm): the full
    # 4094-filament tool at 30 m/s, wrench at 10 kHz; measured in CPU time (a loaded machine's other
    # work does not count), with a wide margin
    import time

    sc = load_scene("seed1_round_brush", overrides=["process.brushing_velocity=30", "process.infeed=0.001"])
    b = RealtimeBrush(sc)
    assert b.count == 4094 and b.striking and b.path == "planar"
    y = -(0.5 * sc.tool.outer_diameter - 0.001)
    b.set_segment(0.0, 0.0, (0.0, y, 0.0), (0.0, y, 0.0))
    b.advance(0.002)
    c0 = time.process_time()
    n = 0
    for _ in range(50):
        t, f, _ = b.advance(0.001)
        n += len(t)
    cpu = time.process_time() - c0
    assert n == 500 and np.all(-f[:, 1] > 0)
    assert 0.05 / cpu > 2.0


def test_compiled_masks_equal_the_numpy_steps_on_the_model_tables():
    """contact_masks' Warp kernel (one thread per oscillator, float64) against the numpy loop, on
    the full tool's own elastica table and levels at 30 m/s, 1 mm: the same touch masks point for
    point; "auto" takes the kernel for a table slice."""
    from brush_sim.realtime.strike import TableSlice

    sc = load_scene("seed1_round_brush", overrides=["process.brushing_velocity=30", "process.infeed=0.001"])
    b = RealtimeBrush(sc)
    y = -(0.5 * sc.tool.outer_diameter - 0.001)
    b.set_segment(0.0, 0.0, (0.0, y, 0.0), (0.0, y, 0.0))
    b.advance(0.001)
    wq = b._mask_omega()
    fs = TableSlice(b.table, wq)
    levels = [j for (j, _), m in b._masks.items() if m is not None][:6]
    assert levels
    touched = 0
    for j in levels:
        ph, r = b._level_phase(j), b.strike_restitution(j)
        args = (fs, np.broadcast_to(ph[0], (len(r), b.N_PHI)), np.broadcast_to(ph[1], (len(r), b.N_PHI)), wq,
                b._Rc + b.s_load, b.tip_mass, r, b._cls_entry)
        ref = contact_masks(*args, engine="numpy")
        np.testing.assert_array_equal(contact_masks(*args, engine="warp"), ref)
        np.testing.assert_array_equal(contact_masks(*args), ref)
        touched += int(ref.sum())
        assert 0 < ref.sum() < (ph[1] > 0).sum() * len(r)  # the tips strike: touch only part of the zone
    with pytest.raises(ValueError, match="engine"):
        contact_masks(*args, engine="fortran")
