"""The joint-stiffness rule and critical time step of brush_sim.mechanics, against the continuum.

The discrete chain is evaluated here with its own small-angle formula (tip deflection =
sum over joints of moment * lever / k), independently of the DEM engine.
"""

from __future__ import annotations

import math

import pytest

from brush_sim import mechanics
from brush_sim.materials import MATERIALS, get_material

E, NU, RHO, D, LEN = 3.3e9, 0.38, 1250.0, 0.0011, 0.025


def _chain_tip_deflection(n: int, P: float) -> float:
    L = LEN / n
    total = 0.0
    for j in range(n):  # joint j sits at s = j L; j = 0 is the clamp
        k = mechanics.joint_stiffness(E=E, nu=NU, diameter=D, element_length=L, clamp=(j == 0)).bending
        lever = LEN - j * L
        total += P * lever * lever / k
    return total


@pytest.mark.parametrize("n", [5, 10, 20, 40])
def test_bending_chain_error_is_half_over_n_squared(n):
    P = 1e-3
    EI = E * mechanics.section(D).second_moment
    exact = P * LEN**3 / (3 * EI)
    rel = _chain_tip_deflection(n, P) / exact - 1.0
    assert math.isclose(rel, 1.0 / (2 * n * n), rel_tol=1e-9)  # docs/physics.md section 2


@pytest.mark.parametrize("n", [5, 20])
def test_axial_and_torsion_chain_compliance_is_exact(n):
    L = LEN / n
    sec = mechanics.section(D)
    G = E / (2 * (1 + NU))
    ks = [mechanics.joint_stiffness(E=E, nu=NU, diameter=D, element_length=L, clamp=(j == 0))
          for j in range(n)]
    assert math.isclose(sum(1 / k.axial for k in ks), LEN / (E * sec.area), rel_tol=1e-12)
    assert math.isclose(sum(1 / k.torsion for k in ks), LEN / (G * sec.polar_moment), rel_tol=1e-12)
    assert math.isclose(sum(1 / k.shear for k in ks), LEN / (0.9 * G * sec.area), rel_tol=1e-12)


def test_critical_time_step_modes():
    # reference round brush: L sqrt(rho/E) = 0.77 us (docs/physics.md section 4) binds without contact
    dt, mode = mechanics.critical_time_step(E=E, nu=NU, density=RHO, length=LEN, diameter=D, element_count=20)
    assert mode == "axial" and math.isclose(dt, 0.00125 * math.sqrt(RHO / E), rel_tol=1e-12)
    assert 0.76e-6 < dt < 0.78e-6
    dt2, mode2 = mechanics.critical_time_step(E=E, nu=NU, density=RHO, length=LEN, diameter=D,
                                              element_count=20, contact_unloading_stiffness=1e8)
    m = RHO * math.pi * (D / 2) ** 2 * 0.00125
    assert mode2 == "contact (K_U)" and math.isclose(dt2, math.sqrt(m / 1e8), rel_tol=1e-12)


def test_cantilever_frequency_formula():
    # f1 = 1.8751^2/(2 pi) sqrt(EI/(rho A l^4)); r = 0.55 mm -> sqrt(E r^2 / (4 rho l^4))
    expected = 1.8751040687**2 / (2 * math.pi) * math.sqrt(E * (D / 2) ** 2 / (4 * RHO * LEN**4))
    assert math.isclose(mechanics.cantilever_first_frequency(E=E, density=RHO, length=LEN, diameter=D),
                        expected, rel_tol=1e-9)


def test_materials_library():
    assert set(MATERIALS) >= {"pa612_sic", "steel_16mncr5", "brass_c2600", "steel_seed2"}
    brass = get_material("brass_c2600")
    assert (brass.E, brass.nu, brass.rho) == (110e9, 0.331, 8530.0)
    assert math.isclose(brass.G, 110e9 / 2.662)
    assert get_material("pa612_sic").assumed  # seed 1 did not publish its filament values
    for m in MATERIALS.values():
        assert m.source
    with pytest.raises(KeyError, match="known"):
        get_material("unobtainium")


def test_unloading_stiffness_is_k_load_over_e_squared():
    # docs/physics.md section 3: K_U = K_L / e^2; e = 0.5 quadruples the spring, e = 1 keeps it
    assert mechanics.unloading_stiffness(loading_stiffness=2.0e5, restitution=0.5) == pytest.approx(8.0e5, rel=1e-15)
    assert mechanics.unloading_stiffness(loading_stiffness=2.0e5, restitution=1.0) == 2.0e5
    for bad in (0.0, -0.5, 1.5):
        with pytest.raises(ValueError, match="restitution"):
            mechanics.unloading_stiffness(loading_stiffness=2.0e5, restitution=bad)
