"""One clamped filament: build it, settle it under tip loads, release it from a bent shape.

The clamp frame: x along the undeformed filament, y along the tip force (or the release
deflection), z completing the right-handed frame; the filament is built along world x with the
hub axis (spindle, world z) at distance ``hub_radius`` behind the clamp, so with rotation the clamp
frame turns with the hub. Used by `brush-sim filament`, the mechanics benchmark and the mechanics
tests (docs/mechanics.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from brush_sim.errors import UserError

__all__ = ["ClampedFilament", "clamped_filament", "settle", "release"]


@dataclass(frozen=True, kw_only=True)
class ClampedFilament:
    """A one-filament model with its solver, state and control (tip loads allocated)."""

    model: object
    solver: object
    state: object
    control: object
    reference: object  #: brush_sim.dem.references.Cantilever of the same filament
    hub_radius: float  #: [m]

    def tip(self) -> np.ndarray:
        """Tip end point [m] in the clamp frame (rotating with the hub)."""
        p = self.state.tip_points(self.model)[0]
        a = -float(self.state.hub_angle.numpy()[0])
        c, s = math.cos(a), math.sin(a)
        p = np.array([c * p[0] - s * p[1], s * p[0] + c * p[1], p[2]])
        return p - np.array([self.hub_radius, 0.0, 0.0])

    def tip_rotation(self) -> np.ndarray:
        """Tip element rotation vector [rad] in the clamp frame."""
        r = self.state.tip_rotations(self.model)[0]
        a = -float(self.state.hub_angle.numpy()[0])
        c, s = math.cos(a), math.sin(a)
        return np.array([c * r[0] - s * r[1], s * r[0] + c * r[1], r[2]])


def clamped_filament(*, length: float, diameter: float, elements: int, material="pa612_sic",
                     damping_ratio: float = 0.0, safety_factor: float = 0.2, time_step=None,
                     hub_radius: float = 0.0, hub_speed: float = 0.0, device: str = "cpu",
                     gravity=None, air_drag=None, plan=None) -> ClampedFilament:
    """Build one filament clamped at (hub_radius, 0, 0) along +x (SI units)."""
    from brush_sim.dem import FilamentBuilder, Solver
    from brush_sim.dem.references import Cantilever
    from brush_sim.materials import get_material

    try:
        mat = get_material(material) if isinstance(material, str) else material
    except KeyError as exc:
        raise UserError(str(exc.args[0])) from None
    b = FilamentBuilder(damping_ratio=damping_ratio)
    try:
        b.add_filament(root=(hub_radius, 0.0, 0.0), direction=(1.0, 0.0, 0.0), length=length,
                       diameter=diameter, element_count=elements, material=mat)
    except ValueError as exc:
        raise UserError(str(exc)) from None
    model = b.finalize(device)
    solver = Solver(model, dt=time_step, safety_factor=safety_factor, gravity=gravity,
                    air_drag=air_drag, plan=plan)
    return ClampedFilament(model=model, solver=solver, state=model.state(hub_speed=hub_speed),
                           control=model.control(hub_speed=hub_speed, tip_loads=True),
                           reference=Cantilever(length=length, diameter=diameter, material=mat),
                           hub_radius=hub_radius)


def settle(fil: ClampedFilament, *, tolerance: float = 1e-4, max_periods: float = 40.0,
           damping_rate: float | None = None) -> int:
    """Run with settling damping until the tip stops moving; returns the steps taken.

    Damping rate default ``2 omega_1`` (critical for the first bending mode). Stops when the tip
    pose (point and l x rotation vector) moved less than ``tolerance`` x (its displacement +
    1e-6 l) over an eighth of a period, twice in a row, or after ``max_periods`` first periods.
    """
    f1 = fil.reference.first_frequency()
    fil.control.set_viscous_damping(2.0 * 2.0 * math.pi * f1 if damping_rate is None else damping_rate)
    chunk = max(2, int(1.0 / (8.0 * f1 * fil.solver.dt)) // 2 * 2)
    steps, calm = 0, 0
    L = fil.reference.length

    def pose():  # tip point and rotation (scaled by l) [m]
        return np.concatenate([fil.tip(), L * fil.tip_rotation()])

    rest = pose()
    last = rest
    limit = int(max_periods / (f1 * fil.solver.dt))
    while steps < limit and calm < 2:
        fil.solver.simulate(fil.state, fil.control, chunk)
        steps += chunk
        now = pose()
        moved = np.linalg.norm(now - last)
        scale = np.linalg.norm(now - rest) + 1e-6 * L
        calm = calm + 1 if moved < tolerance * scale else 0
        last = now
    fil.control.set_viscous_damping(0.0)
    return steps


def release(fil: ClampedFilament, *, deflection: float, periods: float = 4.0,
            samples_per_period: int = 64) -> tuple[np.ndarray, np.ndarray]:
    """Bend the filament into the static tip-load shape with tip deflection ``deflection`` [m]
    along y (joints closed), release it at rest, and record the tip y [m] against time [s]."""
    L = fil.reference.length
    n = fil.model.element_count
    s = (np.arange(n) + 0.5) * L / n
    slope = deflection * 3.0 * s * (2.0 * L - s) / (2.0 * L**3)  # y' of y = d s^2 (3L - s)/(2 L^3)
    fil.state.bend_filament(fil.model, 0, np.arctan(slope), axis=(0.0, 0.0, 1.0))
    fil.control.set_tip_loads(force=(0.0, 0.0, 0.0), torque=(0.0, 0.0, 0.0))
    fil.control.set_viscous_damping(0.0)
    f1 = fil.reference.first_frequency()
    chunk = max(1, int(1.0 / (samples_per_period * f1 * fil.solver.dt)))
    count = int(periods * samples_per_period)
    t = np.zeros(count + 1)
    y = np.zeros(count + 1)
    y[0] = fil.tip()[1]
    for k in range(1, count + 1):
        fil.solver.simulate(fil.state, fil.control, chunk)
        t[k] = k * chunk * fil.solver.dt
        y[k] = fil.tip()[1]
    return t, y
