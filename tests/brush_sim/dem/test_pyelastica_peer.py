"""Peer check against PyElastica (Cosserat rod, PositionVerlet) on one free-vibration case.

Both codes start from the same bent shape (the static tip-load cubic, tip at 1 % of the
length, at rest) of a clamped PA 6.12 filament, l = 16.5 mm, d = 1.1 mm, n = 20, undamped, and
run two first periods. Tolerances (from the issue): amplitude within 3 %, and every crossing of
the rest position within 3 % of a period of PyElastica's.
Note: PyElastica's first run compiles its numba kernels (~30 s CPU, cached afterwards).
"""

from __future__ import annotations

import elastica  # pinned in the [test] extra: a missing peer must fail, not skip
import numpy as np
import pytest

from brush_sim.dem.clamped import clamped_filament, release

L, D, N = 0.0165, 1.1e-3, 20
AMP = 0.01 * L


def _shape_slopes():
    s = (np.arange(N) + 0.5) * L / N
    return np.arctan(AMP * 3.0 * s * (2.0 * L - s) / (2.0 * L**3))


def _pyelastica_trace(material, duration, samples):
    class Sim(elastica.BaseSystemCollection, elastica.Constraints):
        pass

    # PyElastica clamps node 0 and the director of element 0, so its bending starts at the
    # centre of element 0: its rod starts half an element behind our clamp (without this its
    # cantilever is l - dl/2 long and vibrates (1 - 1/(2n))^-2 ~ 5 % faster at n = 20)
    length = L / (1.0 - 0.5 / N)
    dl = length / N
    sim = Sim()
    rod = elastica.CosseratRod.straight_rod(
        N, np.array([-0.5 * dl, 0.0, 0.0]), np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]),
        length, D / 2, material.rho, youngs_modulus=material.E, shear_modulus=material.G)
    # nodes on the same cubic as ours: y = a s^2 (3 l - s) / (2 l^3) for s >= 0
    x = -0.5 * dl + np.arange(N + 1) * dl
    y = np.where(x > 0, AMP * x**2 * (3 * L - x) / (2 * L**3), 0.0)
    pos = np.stack([x, y, 0 * x])
    rod.position_collection[:] = pos
    seg = np.diff(pos, axis=1)
    theta = np.arctan2(seg[1], seg[0])
    for k in range(1, N):  # director 0 stays straight: PyElastica clamps it
        c, s = np.cos(theta[k]), np.sin(theta[k])
        rod.director_collection[0, :, k] = (-s, c, 0.0)
        rod.director_collection[1, :, k] = (0.0, 0.0, 1.0)
        rod.director_collection[2, :, k] = (c, s, 0.0)
    sim.append(rod)
    sim.constrain(rod).using(elastica.OneEndFixedBC, constrained_position_idx=(0,),
                             constrained_director_idx=(0,))
    sim.finalize()
    stepper = elastica.PositionVerlet()
    dt = 0.3 * (L / N) * np.sqrt(material.rho / material.E)
    t_out = np.linspace(0.0, duration, samples)
    y_out = np.empty(samples)
    t, y_prev, t_prev, j = 0.0, rod.position_collection[1, -1], 0.0, 0
    while j < samples:
        if t >= t_out[j]:  # linear interpolation between steps
            y = rod.position_collection[1, -1]
            w = 0.0 if t == t_prev else (t_out[j] - t_prev) / (t - t_prev)
            y_out[j] = y_prev + w * (y - y_prev)
            j += 1
            continue
        y_prev, t_prev = rod.position_collection[1, -1], t
        t = stepper.step(sim, t, dt)
    return t_out, y_out


def _crossings(t, y):
    s = np.sign(y)
    idx = np.nonzero(s[:-1] * s[1:] < 0)[0]
    return t[idx] - y[idx] * (t[idx + 1] - t[idx]) / (y[idx + 1] - y[idx])


def test_free_vibration_matches_pyelastica_in_amplitude_and_phase():
    fil = clamped_filament(length=L, diameter=D, elements=N, damping_ratio=0.0, safety_factor=0.5)
    T = 1.0 / fil.reference.first_frequency()
    t_w, y_w = release(fil, deflection=AMP, periods=2.0, samples_per_period=200)
    t_e, y_e = _pyelastica_trace(fil.reference.material, t_w[-1], len(t_w))
    assert y_w[0] == pytest.approx(y_e[0], rel=0.01)  # the same start
    second = t_w >= T
    amp_w, amp_e = np.max(np.abs(y_w[second])), np.max(np.abs(y_e[second]))
    assert amp_w == pytest.approx(amp_e, rel=0.03)
    cw, ce = _crossings(t_w, y_w), _crossings(t_e, y_e)
    assert len(cw) == len(ce) >= 3
    assert np.max(np.abs(cw - ce)) < 0.03 * T, (cw / T, ce / T)
