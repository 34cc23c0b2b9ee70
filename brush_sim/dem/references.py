"""Engine-independent references for the filament mechanics checks (PHYSICS.md section 7).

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

__all__ = ["Cantilever", "ElasticaSolution", "elastica_tip_load", "zero_crossing_frequency"]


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
            x, y, th, M = z
            eps = P * np.sin(th) / EA if extensible else 0.0 * th
            gam = P * np.cos(th) / kGA if extensible else 0.0 * th
            dx = (1.0 + eps) * np.cos(th) - gam * np.sin(th)
            dy = (1.0 + eps) * np.sin(th) + gam * np.cos(th)
            return np.vstack([dx, dy, M / EI, -P * dx])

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
