"""Dynamic filament checks: first frequency, energy conservation, steady rotation (docs/physics.md 7)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from brush_sim.dem.clamped import clamped_filament, release
from brush_sim.dem.references import zero_crossing_frequency
from brush_sim.dem.solver import mechanical_energy


def test_first_bending_frequency_within_2_percent_of_euler_bernoulli():
    fil = clamped_filament(length=0.025, diameter=1.1e-3, elements=20, damping_ratio=0.0,
                           safety_factor=0.5)
    t, y = release(fil, deflection=0.01 * 0.025, periods=4.0)
    f = zero_crossing_frequency(t, y, center=0.0)
    f_ref = fil.reference.first_frequency()  # 1.8751^2/(2 pi) sqrt(EI/(rho A l^4))
    assert f == pytest.approx(f_ref, rel=0.02)
    # amplitude kept without damping (within 3 % over 4 periods; higher modes ride on top)
    assert np.max(np.abs(y[-64:])) == pytest.approx(abs(y[0]), rel=0.03)


def test_zero_damping_energy_drift_below_half_percent_over_100_periods():
    # a stubby 10-element filament keeps the 100 periods cheap (1430 steps per period)
    fil = clamped_filament(length=0.011, diameter=1.1e-3, elements=10, damping_ratio=0.0,
                           safety_factor=0.5)
    L = 0.011
    n = fil.model.element_count
    s = (np.arange(n) + 0.5) * L / n
    fil.state.bend_filament(fil.model, 0, np.arctan(0.02 * 1.5 * s * (2 * L - s) / L**2), axis=(0, 0, 1))
    f1 = fil.reference.first_frequency()
    per = 1.0 / (f1 * fil.solver.dt)
    chunk = 128
    energies, times = [], []
    total = int(100 * per)
    done = 0
    while done < total:
        fil.solver.simulate(fil.state, fil.control, chunk)
        done += chunk
        energies.append(mechanical_energy(fil.model, fil.state)["total"])
        times.append(done)
    e = np.asarray(energies)
    times = np.asarray(times)
    first = e[times <= 5 * per].mean()
    last = e[times >= total - 5 * per].mean()
    assert abs(last / first - 1.0) < 0.005, (first, last)
    # and no step was ever far off (leapfrog velocities lag by dt/2: O(omega dt) oscillation)
    assert np.max(np.abs(e / first - 1.0)) < 0.05


def test_steady_rotation_stays_steady():
    # radial filament on a 50 mm hub at 266.7 rad/s (20 m/s tip speed), started in rigid rotation
    R, L, omega = 0.05, 0.025, 20.0 / 0.075
    fil = clamped_filament(length=L, diameter=1.1e-3, elements=20, damping_ratio=0.3,
                           safety_factor=0.5, hub_radius=R, hub_speed=omega)
    rev = 2 * math.pi / omega
    steps = int(0.25 * rev / fil.solver.dt) // 32 * 32
    fil.solver.simulate(fil.state, fil.control, steps)
    # the hub angle follows omega t (float64 on the device)
    angle = float(fil.state.hub_angle.numpy()[0])
    expected = math.remainder(omega * steps * fil.solver.dt, 2 * math.pi)
    assert angle == pytest.approx(expected, abs=1e-6)
    # every element spins with the hub and moves with the rigid-rotation velocity field, up to the
    # small vibration that the suddenly applied centrifugal load (and its Coriolis coupling)
    # excites: measured 7e-4 and 6e-5 (relative), bounded over 4 revolutions
    st = fil.state.numpy()
    assert np.max(np.abs(st["w"] - (0, 0, omega))) < 2e-3 * omega
    v_rigid = np.cross((0, 0, omega), st["x"])
    assert np.max(np.linalg.norm(st["v"] - v_rigid, axis=1)) < 2e-4 * omega * (R + L)
    # the tip only stretches by the centrifugal load: continuum rho w^2/E (R l^2/2 + l^3/3);
    # the chain lumps the axial force per joint (left sum, plain clamp joint): 4.7 % more at n=20
    tip = fil.tip()
    mat = fil.reference.material
    stretch = mat.rho * omega**2 / mat.E * (R * L**2 / 2 + L**3 / 3)
    assert tip[0] - L == pytest.approx(stretch, rel=0.08)
    assert abs(tip[1]) < 2e-5 * L and abs(tip[2]) < 1e-6 * L
