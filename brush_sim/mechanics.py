"""Filament mechanics formulas shared by the scene analyzer and the DEM builder (numpy only).

One source of truth for section properties, discrete joint stiffnesses and the
critical time step (docs/physics.md sections 2 and 4). SI units throughout.

Joint stiffness rule (docs/physics.md section 2): each joint's stiffness is chosen
so that the rigid-element chain reproduces the continuum tip response to a tip
load. Under a tip force the bending moment varies linearly along the filament;
the sum over joints of ``moment * lever / k_b`` is a trapezoid rule of the
continuum integral when interior joints have ``k_b = E I / L`` and the clamp
joint, which carries only half an element, ``2 E I / L`` (error ``1/(2 n^2)``).
Axial force, shear force and torque are uniform along a tip-loaded filament,
so for those modes every joint, the clamp included, has the plain
``k = (modulus * section) / L``: the chain's total compliance is then exactly
``l / (E A)``, ``l / (kappa G A)``, ``l / (G J)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = [
    "SHEAR_COEFFICIENT",
    "Section",
    "JointStiffness",
    "section",
    "element_properties",
    "joint_stiffness",
    "critical_time_step",
    "cantilever_first_frequency",
    "contact_stiffness",
    "unloading_stiffness",
    "equivalent_modulus",
]

SHEAR_COEFFICIENT = 0.9  #: Timoshenko shear coefficient kappa of a solid circular section (docs/physics.md)
EULER_BERNOULLI_ROOT = 1.8751040687119611  #: first root of cos(x) cosh(x) = -1


@dataclass(frozen=True, kw_only=True)
class Section:
    """Circular cross-section of diameter ``d``."""

    radius: float  #: [m]
    area: float  #: A = pi r^2 [m^2]
    second_moment: float  #: I = pi r^4 / 4 [m^4]
    polar_moment: float  #: J = pi r^4 / 2 [m^4]


@dataclass(frozen=True, kw_only=True)
class ElementProperties:
    """One rigid element (a solid cylinder) of a filament discretized into ``n`` elements."""

    length: float  #: L = l_f / n [m]
    mass: float  #: m = rho A L [kg]
    inertia_perp: float  #: about a diameter through the center, m (3 r^2 + L^2) / 12 [kg m^2]
    inertia_axial: float  #: about the element axis, m r^2 / 2 [kg m^2]


@dataclass(frozen=True, kw_only=True)
class JointStiffness:
    """Stiffness of each joint mode [N/m for axial and shear, N m/rad for bending and torsion]."""

    axial: float
    shear: float
    bending: float
    torsion: float


def section(diameter: float) -> Section:
    r = 0.5 * diameter
    return Section(radius=r, area=math.pi * r**2, second_moment=math.pi * r**4 / 4.0,
                   polar_moment=math.pi * r**4 / 2.0)


def element_properties(*, length: float, diameter: float, element_count: int, density: float) -> ElementProperties:
    """Mass and inertia of one element of a filament of ``length`` split into ``element_count``."""
    sec = section(diameter)
    L = length / element_count
    m = density * sec.area * L
    return ElementProperties(length=L, mass=m, inertia_perp=m * (3.0 * sec.radius**2 + L**2) / 12.0,
                             inertia_axial=0.5 * m * sec.radius**2)


def joint_stiffness(*, E: float, nu: float, diameter: float, element_length: float,
                    clamp: bool) -> JointStiffness:
    """Stiffness of an interior joint, or of the clamp joint (hub to first element) if ``clamp``."""
    sec = section(diameter)
    G = E / (2.0 * (1.0 + nu))
    L = element_length
    bend = E * sec.second_moment / L
    return JointStiffness(
        axial=E * sec.area / L,
        shear=SHEAR_COEFFICIENT * G * sec.area / L,
        bending=2.0 * bend if clamp else bend,
        torsion=G * sec.polar_moment / L,
    )


def critical_time_step(*, E: float, nu: float, density: float, length: float, diameter: float,
                       element_count: int, contact_unloading_stiffness: float | None = None
                       ) -> tuple[float, str]:
    """``dt_crit`` of docs/physics.md section 4 and the name of the mode that binds.

    ``min(sqrt(m/k_ax), sqrt(m/k_sh), sqrt(I_perp/k_b), sqrt(I_ax/k_t), sqrt(m/K_U))`` over the
    stiffest joint (the clamp's bending joint is twice as stiff as an interior one).
    """
    el = element_properties(length=length, diameter=diameter, element_count=element_count, density=density)
    k = joint_stiffness(E=E, nu=nu, diameter=diameter, element_length=el.length, clamp=True)
    modes = {
        "axial": math.sqrt(el.mass / k.axial),
        "shear": math.sqrt(el.mass / k.shear),
        "bending": math.sqrt(el.inertia_perp / k.bending),
        "torsion": math.sqrt(el.inertia_axial / k.torsion),
    }
    if contact_unloading_stiffness:
        modes["contact (K_U)"] = math.sqrt(el.mass / contact_unloading_stiffness)
    name = min(modes, key=modes.get)
    return modes[name], name


def cantilever_first_frequency(*, E: float, density: float, length: float, diameter: float) -> float:
    """Continuum first bending frequency of a clamped-free filament [Hz]."""
    sec = section(diameter)
    return EULER_BERNOULLI_ROOT**2 / (2.0 * math.pi) * math.sqrt(
        E * sec.second_moment / (density * sec.area * length**4))


def equivalent_modulus(E1: float, nu1: float, E2: float, nu2: float) -> float:
    """``E_eq`` with ``1/E_eq = (1 - nu1^2)/E1 + (1 - nu2^2)/E2`` [Pa]."""
    return 1.0 / ((1.0 - nu1**2) / E1 + (1.0 - nu2**2) / E2)


def contact_stiffness(*, E_eq: float, diameter: float, factor: float) -> float:
    """Loading stiffness ``K_L = f_K E_eq d_f`` [N/m] (docs/physics.md section 3)."""
    return factor * E_eq * diameter


def unloading_stiffness(*, loading_stiffness: float, restitution: float) -> float:
    """Walton-Braun unloading/reloading stiffness ``K_U = K_L / e^2`` [N/m] (docs/physics.md section 3).

    ``loading_stiffness`` K_L [N/m]; ``restitution`` e in (0, 1].
    """
    if not 0.0 < restitution <= 1.0:
        raise ValueError(f"restitution e = {restitution}: expected 0 < e <= 1")
    return loading_stiffness / restitution**2


#: c of the damped explicit stability limit ``dt_max = dt_crit (sqrt(1 + (c zeta)^2) - c zeta)``
#: (brush_sim.dem.timestep module doc: fitted conservatively on the chain)
DAMPING_MODE_FACTOR = 1.9


def damping_factor(zeta: float) -> float:
    """``dt_max / dt_crit`` for joint damping ratio ``zeta``: ``sqrt(1 + (c zeta)^2) - c zeta``."""
    z = DAMPING_MODE_FACTOR * max(0.0, float(zeta))
    return (1.0 + z * z) ** 0.5 - z
