"""Static filament checks against engine-independent references (docs/physics.md section 7).

One clamped PA 6.12 filament (l = 25 mm, d = 1.1 mm, the reference round brush filament),
n = 20 elements, settled with critical damping of the first mode. References: closed-form
cantilever formulas and a scipy solve_bvp elastica (brush_sim.dem.references, no engine code).
"""

from __future__ import annotations

import numpy as np
import pytest

from brush_sim.dem.clamped import clamped_filament, settle
from brush_sim.dem.references import elastica_tip_load

LENGTH, DIAMETER, N = 0.025, 1.1e-3, 20


def _filament(**kw):
    return clamped_filament(length=LENGTH, diameter=DIAMETER, elements=N, damping_ratio=0.1,
                            safety_factor=0.5, **kw)


def test_small_tip_load_matches_timoshenko_within_1_percent():
    fil = _filament()
    P = fil.reference.load_for_parameter(0.03)  # P l^2/EI = 0.03: tip deflection ~1 % of l
    fil.control.set_tip_loads(force=(0.0, P, 0.0))
    settle(fil)
    tip = fil.tip()
    ref = fil.reference.tip_deflection(P)  # P l^3/(3EI) + P l/(kappa G A)
    assert tip[1] == pytest.approx(ref, rel=0.01)
    # the clamp rule 2EI/L gives a chain error of 1/(2 n^2) = 0.125 %: much better than 1 %
    assert abs(tip[1] / ref - 1.0) < 0.004
    assert abs(tip[2]) < 1e-6 * LENGTH


@pytest.mark.parametrize("alpha", [1.0, 3.0, 10.0])
def test_elastica_tip_position_within_2_percent_of_solve_bvp(alpha):
    fil = _filament()
    P = fil.reference.load_for_parameter(alpha)
    fil.control.set_tip_loads(force=(0.0, P, 0.0))
    settle(fil, max_periods=60.0)
    tip = fil.tip()
    ref = elastica_tip_load(fil.reference, P).tip
    u_sim = tip[:2] - (LENGTH, 0.0)
    u_ref = ref - (LENGTH, 0.0)
    # tip displacement vector within 2 % of its size
    assert np.linalg.norm(u_sim - u_ref) < 0.02 * np.linalg.norm(u_ref), (tip, ref)


def test_axial_stiffness_within_half_percent():
    fil = _filament()
    P = 0.005 * fil.reference.EA  # 0.5 % strain
    fil.control.set_tip_loads(force=(P, 0.0, 0.0))
    settle(fil)
    ext = fil.tip()[0] - LENGTH
    assert ext == pytest.approx(fil.reference.axial_extension(P), rel=0.005)


def test_torsional_stiffness_within_half_percent():
    fil = _filament()
    twist = 0.05  # rad over the filament
    T = twist * fil.reference.GJ / LENGTH
    fil.control.set_tip_loads(torque=(T, 0.0, 0.0))
    settle(fil)
    rot = fil.tip_rotation()
    assert rot[0] == pytest.approx(fil.reference.twist(T), rel=0.005)
    assert np.linalg.norm(rot[1:]) < 1e-4 * twist


def test_gravity_sag_matches_uniform_load_formula():
    # gravity along -y: uniform load q = rho A g, tip deflection q l^4/(8EI) (+ shear), 1 %
    from brush_sim.dem import Gravity

    g = 9.80665
    fil = _filament(gravity=Gravity(acceleration=(0.0, -g, 0.0)))
    settle(fil)
    sag = -fil.tip()[1]
    # the chain lumps each element's weight at its center: O(1/n^2) like the tip load
    assert sag == pytest.approx(fil.reference.self_weight_deflection(g), rel=0.01)
    assert fil.solver.kernels_launched["gravity"] > 0
