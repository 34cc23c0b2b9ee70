"""Engine-independent references for the filament mechanics checks (docs/physics.md section 7).

Closed-form cantilever results and a scipy ``solve_bvp`` elastica; none of this touches the DEM
code, so tests and the mechanics benchmark can compare the engine against it. SI units.
scipy is imported inside the functions that need it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from brush_sim import mechanics
from brush_sim.materials import Material

__all__ = ["Cantilever", "ElasticaSolution", "PlateContactSolution", "elastica_tip_load", "elastica_on_plate",
           "zero_crossing_frequency"]


@dataclass(frozen=True, kw_only=True)
class Cantilever:
    """A clamped-free filament of ``length`` [m], ``diameter`` [m] and ``material``."""

    length: float
    diameter: float
    material: Material

    @property
    def EI(self) -> float:
        return self.material.E * mechanics.section(self.diameter).second_moment

    @property
    def EA(self) -> float:
        return self.material.E * mechanics.section(self.diameter).area

    @property
    def kGA(self) -> float:
        return mechanics.SHEAR_COEFFICIENT * self.material.G * mechanics.section(self.diameter).area

    @property
    def GJ(self) -> float:
        return self.material.G * mechanics.section(self.diameter).polar_moment

    def tip_deflection(self, force: float) -> float:
        """Small-load tip deflection [m]: ``P l^3 / (3 E I) + P l / (kappa G A)`` (Timoshenko)."""
        return force * self.length**3 / (3.0 * self.EI) + force * self.length / self.kGA

    def axial_extension(self, force: float) -> float:
        """``P l / (E A)`` [m]."""
        return force * self.length / self.EA

    def twist(self, torque: float) -> float:
        """``T l / (G J)`` [rad]."""
        return torque * self.length / self.GJ

    def first_frequency(self) -> float:
        """Euler-Bernoulli ``1.8751^2 / (2 pi) sqrt(E I / (rho A l^4))`` [Hz]."""
        return mechanics.cantilever_first_frequency(E=self.material.E, density=self.material.rho,
                                                    length=self.length, diameter=self.diameter)

    def self_weight_deflection(self, g: float) -> float:
        """Tip deflection under its own weight ``q l^4 / (8 E I)`` + shear ``q l^2 / (2 kappa G A)``."""
        q = self.material.rho * mechanics.section(self.diameter).area * g
        return q * self.length**4 / (8.0 * self.EI) + q * self.length**2 / (2.0 * self.kGA)

    def load_for_parameter(self, alpha: float) -> float:
        """Tip force [N] with ``P l^2 / (E I) = alpha``."""
        return alpha * self.EI / self.length**2


@dataclass(frozen=True, kw_only=True)
class ElasticaSolution:
    s: np.ndarray  #: arc length of the undeformed rod [m]
    x: np.ndarray  #: along the undeformed axis [m]
    y: np.ndarray  #: along the load [m]
    theta: np.ndarray  #: tangent angle [rad]

    @property
    def tip(self) -> np.ndarray:
        return np.array([self.x[-1], self.y[-1]])


def _reissner_rhs(z, fx, fy, *, EI, EA, kGA, extensible):
    """d/ds of ``(x, y, theta, M)`` for a planar Reissner rod carrying the constant section force
    ``(fx, fy)`` [N] (an end load, no distributed load): axial strain ``F.t / EA``, shear strain
    ``F.n / (kappa G A)`` (t = (cos, sin) theta, n = (-sin, cos) theta; zero if not
    ``extensible``), ``theta' = M / EI``, ``M' = -(fy x' - fx y')``."""
    x, y, th, M = z
    c, s = np.cos(th), np.sin(th)
    eps = (fx * c + fy * s) / EA if extensible else 0.0 * th
    gam = (fy * c - fx * s) / kGA if extensible else 0.0 * th
    dx = (1.0 + eps) * c - gam * s
    dy = (1.0 + eps) * s + gam * c
    return np.vstack([dx, dy, M / EI, -(fy * dx - fx * dy)])


def elastica_tip_load(rod: Cantilever, force: float, *, extensible: bool = True,
                      nodes: int = 101) -> ElasticaSolution:
    """Planar large deflection of a clamped rod under a dead tip load ``force`` [N] normal to the
    undeformed axis, by ``scipy.integrate.solve_bvp`` (continuation in the load).

    Reissner's rod: ``theta' = M / EI``, ``M = P (x_tip - x)``, axial strain ``P sin(theta)/EA``,
    shear strain ``P cos(theta)/(kappa G A)`` (``extensible=False``: Euler's inextensible
    elastica). State ``(x, y, theta, M)``; ``x = y = theta = 0`` at the clamp, ``M = 0`` at the tip.
    """
    from scipy.integrate import solve_bvp

    L = rod.length
    EI, EA, kGA = rod.EI, rod.EA, rod.kGA
    s = np.linspace(0.0, L, nodes)

    def solve(P, guess):
        def rhs(_, z):
            return _reissner_rhs(z, 0.0, P, EI=EI, EA=EA, kGA=kGA, extensible=extensible)

        def bc(za, zb):
            return np.array([za[0], za[1], za[2], zb[3]])

        sol = solve_bvp(rhs, bc, s, guess, tol=1e-8, max_nodes=100000)
        if not sol.success:
            raise RuntimeError(f"elastica solve_bvp failed at P = {P} N: {sol.message}")
        return sol.sol(s)

    # linear (small-load) shape as the first guess, then continuation in P
    guess = np.vstack([s, 0.0 * s, 0.0 * s, 0.0 * s])
    alpha = force * L**2 / EI
    steps = max(1, int(math.ceil(abs(alpha) / 2.0)))
    for P in np.linspace(force / steps, force, steps):
        guess = solve(P, guess)
    x, y, th, _ = guess
    return ElasticaSolution(s=s, x=x, y=y, theta=th)


@dataclass(frozen=True, kw_only=True)
class PlateContactSolution:
    """A clamped filament pressed on a frictionless flat plate (:func:`elastica_on_plate`).

    Clamp frame: origin at the clamp, x along the undeformed axis, y towards the side the
    filament bends to; the plate normal (out of the plate, into the tool) is ``normal``."""

    force: float  #: normal contact force on the filament [N] (the plate gets the opposite)
    overlap: float  #: contact overlap force / K_L [m]
    normal: np.ndarray  #: (2,) unit plate normal in the clamp frame
    shape: ElasticaSolution  #: centre line from the clamp to the load point (arc length L - r)
    tip: np.ndarray  #: (2,) filament end point [m] (load point + r along the end tangent)


def elastica_on_plate(rod: Cantilever, *, incidence: float, infeed: float,
                      contact_stiffness: float = math.inf, tip_radius: float | None = None,
                      extensible: bool = True, nodes: int = 101) -> PlateContactSolution:
    """Static Reissner elastica of a clamped filament whose rounded tip rests on a frictionless
    flat plate, by ``scipy.integrate.solve_bvp`` with the force magnitude as unknown parameter.

    Geometry: the undeformed axis meets the plate at ``incidence`` beta [rad] from the plate
    normal (0 < beta < pi/2; beta = 0 is column buckling, not covered). The tip is a hemisphere of
    radius ``tip_radius`` r [m] (default d / 2) ending at the filament end, so the frictionless
    contact force acts along the plate normal through the centre of that sphere, at arc length
    ``s* = L - r``; the rod beyond s* carries nothing and stays straight. ``infeed`` e [m] is the
    plate advance past first touch of the straight filament: the clamp is at height
    ``g = s* cos beta + r - e`` above the plate. Unknowns (x, y, theta, M)(s) on [0, s*] and F:
    ``x = y = theta = 0`` at the clamp, ``M(s*) = 0``, and the sphere centre at height
    ``r - F / K_L`` (``contact_stiffness`` K_L [N/m]; inf = rigid). The section force is
    ``F n`` everywhere, ``n = (-cos beta, sin beta)``. Continuation in the infeed.
    """
    from scipy.integrate import solve_bvp

    if not 0.0 < incidence < 0.5 * math.pi:
        raise ValueError(f"incidence = {incidence} rad: expected 0 < beta < pi/2")
    if not infeed > 0.0:
        raise ValueError(f"infeed = {infeed} m: expected > 0")
    r = 0.5 * rod.diameter if tip_radius is None else float(tip_radius)
    s_load = rod.length - r
    EI, EA, kGA = rod.EI, rod.EA, rod.kGA
    n = np.array([-math.cos(incidence), math.sin(incidence)])
    compliance = 0.0 if math.isinf(contact_stiffness) else 1.0 / contact_stiffness
    s = np.linspace(0.0, s_load, nodes)

    def solve(e, guess, F):
        g = s_load * math.cos(incidence) + r - e

        def rhs(_, z, p):
            return _reissner_rhs(z, p[0] * n[0], p[0] * n[1], EI=EI, EA=EA, kGA=kGA, extensible=extensible)

        def bc(za, zb, p):
            return np.array([za[0], za[1], za[2], zb[3], g + n[0] * zb[0] + n[1] * zb[1] - r + p[0] * compliance])

        sol = solve_bvp(rhs, bc, s, guess, p=[F], tol=1e-8, max_nodes=100000)
        if not sol.success:
            raise RuntimeError(f"plate elastica solve_bvp failed at infeed {e} m: {sol.message}")
        return sol.sol(s), float(sol.p[0])

    # small-infeed stiffness along n (bending + shear across, axial along) as the first guess
    c_lin = (n[1] ** 2 * (s_load**3 / (3.0 * EI) + s_load / kGA) + n[0] ** 2 * s_load / EA + compliance)
    steps = max(1, int(math.ceil(infeed / (0.05 * rod.length))))
    guess = np.vstack([s, 0.0 * s, 0.0 * s, 0.0 * s])
    F = infeed / steps / c_lin
    for e in np.linspace(infeed / steps, infeed, steps):
        guess, F = solve(e, guess, F)
    x, y, th, _ = guess
    tip = np.array([x[-1] + r * math.cos(th[-1]), y[-1] + r * math.sin(th[-1])])
    return PlateContactSolution(force=F, overlap=F * compliance, normal=n,
                                shape=ElasticaSolution(s=s, x=x, y=y, theta=th), tip=tip)


def zero_crossing_frequency(t: np.ndarray, y: np.ndarray, *, center: float | None = None) -> float:
    """Frequency [Hz] from the upward crossings of ``center`` (default: the mean) by the signal
    (linearly interpolated), averaged over all full periods in the trace; nan if fewer than 2."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float) - (np.mean(y) if center is None else center)
    up = np.nonzero((y[:-1] < 0.0) & (y[1:] >= 0.0))[0]
    if len(up) < 2:
        return float("nan")
    tc = t[up] - y[up] * (t[up + 1] - t[up]) / (y[up + 1] - y[up])
    return float((len(tc) - 1) / (tc[-1] - tc[0]))
