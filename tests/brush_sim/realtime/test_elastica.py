"""The realtime level's plate elastica against engine-independent references (docs/fidelity.md)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from brush_sim.dem.references import Cantilever, elastica_on_plate
from brush_sim.materials import get_material
from brush_sim.realtime.elastica import RodSpec, plate_contact, plate_table

MAT = get_material("pa612_sic")


def rod(**kw) -> RodSpec:
    base = dict(length=0.025, diameter=0.0011, E=MAT.E, nu=MAT.nu, rho=MAT.rho, contact_stiffness=4e5, mu=0.0,
                axis_offset=0.05)
    base.update(kw)
    return RodSpec(**base)


@pytest.mark.parametrize("beta,infeed", [(0.4, 0.004), (-0.25, 0.002)])
def test_frictionless_still_rod_matches_reference_elastica(beta, infeed):
    # without friction the sign of beta only mirrors the problem
    f, _ = plate_contact(rod(), beta=beta, infeeds=np.linspace(infeed / 8, infeed, 8))
    ref = elastica_on_plate(Cantilever(length=0.025, diameter=0.0011, material=MAT), incidence=abs(beta),
                            infeed=infeed, contact_stiffness=4e5)
    assert f[-1] == pytest.approx(ref.force, rel=1e-3)


def test_small_infeed_stiffness_with_friction_is_the_linear_beam():
    # tip force F (n - mu t): linear compliance along n = t_F . C . n with the cantilever's bending,
    # shear and axial compliances (small deflection), in series with the contact spring
    r = rod(mu=0.3, axis_offset=0.0)
    beta = 0.5
    s = r.length - r.diameter / 2
    n = np.array([-math.cos(beta), math.sin(beta)])
    t = np.array([math.sin(beta), math.cos(beta)])
    fd = n - 0.3 * t
    c = fd[1] * n[1] * (s**3 / (3 * r.EI) + s / r.kGA) + fd[0] * n[0] * s / r.EA + 1 / r.contact_stiffness
    f, _ = plate_contact(r, beta=beta, infeeds=[2e-6])
    assert f[0] == pytest.approx(2e-6 / c, rel=0.01)


def test_friction_and_spin_change_the_force_the_expected_way():
    e = [0.0005, 0.001]
    still, _ = plate_contact(rod(mu=0.3), beta=-0.3, infeeds=e)
    spun, _ = plate_contact(rod(mu=0.3), beta=-0.3, infeeds=e, omega=400.0)
    free, _ = plate_contact(rod(mu=0.0), beta=-0.3, infeeds=e)
    assert spun[-1] > still[-1] * 1.01  # centrifugal stiffening
    # on the entry side (beta < 0) friction adds to the transverse load that bends the filament, so the
    # same infeed needs less normal force than without friction
    assert still[-1] < free[-1]


def test_table_lookup_interpolates_its_own_points():
    tab = plate_table(rod(mu=0.3), beta_max=0.3, e_max=0.002, n_beta=7, n_e=5, omegas=(0.0,))
    assert tab.failed == 0
    i, j = 2, 3
    f, _ = tab.lookup(np.array([tab.beta[i]]), np.array([tab.e[j]]), 0.0)
    assert f[0] == pytest.approx(tab.force[0, i, j], rel=1e-9)
    f0, _ = tab.lookup(np.array([0.1]), np.array([0.0]), 0.0)
    assert f0[0] == 0.0
