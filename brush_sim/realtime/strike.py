"""Striking: when the tip of a filament is on the surface during its pass through the contact zone.

The quasi-static beam (brush_sim.realtime.elastica) keeps a filament's tip on the surface wherever its
straight tip would be below it. A fast tool does not: the tip strikes the surface at the entry with the
normal approach speed ``v_n = v_tip sin phi_c`` (phi_c the zone's half angle; 6.9 m/s at 30 m/s and
2 mm for seed 1), bounces, flies and lands again, and the trace it leaves on the workpiece is broken
(docs/fidelity.md, "Striking").

Per filament the tip's motion normal to the surface is its first mode: one degree of freedom, the
deflection ``w`` [m] of the tip from where the straight filament would be, measured the way the
straight tip's infeed ``e`` [m] is (positive: pushed back by the surface), with

- the modal mass ``m`` [kg] (``tip_mass`` x the filament's free mass; 0.2427 for the first mode of a
  clamped beam),
- the restoring force of the quasi-static beam, ``F_el(beta, w)`` [N] of the elastica table at the
  filament's lean angle ``beta`` and the spin speed (so the nonlinear, column-loaded and centrifugally
  stiffened beam is the mode's spring),
- the surface a unilateral constraint ``w >= e``: a tip landing with relative speed ``g'`` [m/s] leaves
  with ``-r g'`` (restitution ``r``); on the surface the tip stays while the surface can hold it,
  ``F_el(beta, e) + m e'' >= 0`` (else it lifts off), and ``m w'' = -F_el(beta, w)`` in flight.

:func:`contact_masks` integrates this along the phase of one filament (the same for every filament
of a round brush over a plate: the fast path of brush_sim.realtime.model), vectorized over many
oscillators (plate distances x packing classes), and returns where the tip touches.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["FIRST_MODE_MASS", "TableSlice", "contact_masks"]

FIRST_MODE_MASS = 0.2427  #: effective tip mass of a clamped beam's first mode over its mass (33/140)


class TableSlice:
    """Bilinear ``F(beta, e)`` [N] of an elastica table at one spin speed (no spin interpolation per call)."""

    def __init__(self, table, omega: float):
        e_probe = np.asarray(table.e, float)
        self.beta = np.asarray(table.beta, float)
        self.e = e_probe
        # rows of the table at this spin speed: PlateTable.lookup on the grid points
        bb, ee = np.meshgrid(self.beta, e_probe, indexing="ij")
        f, _ = table.lookup(bb.ravel(), ee.ravel(), omega)
        self.F = f.reshape(bb.shape)
        self.F[:, 0] = 0.0
        self._db = self.beta[1] - self.beta[0]
        self._de = self.e[1] - self.e[0]

    def __call__(self, beta: np.ndarray, e: np.ndarray) -> np.ndarray:
        nb, ne = self.F.shape
        bi = np.clip((beta - self.beta[0]) / self._db, 0.0, nb - 1.000001)
        ej = np.clip(e / self._de, 0.0, None)
        i0 = bi.astype(np.int64)
        j0 = np.minimum(ej.astype(np.int64), ne - 2)
        fb, fe = bi - i0, ej - j0
        F = self.F
        v0 = F[i0, j0] + fe * (F[i0, j0 + 1] - F[i0, j0])
        v1 = F[i0 + 1, j0] + fe * (F[i0 + 1, j0 + 1] - F[i0 + 1, j0])
        return np.where(e > 0, np.maximum(v0 + fb * (v1 - v0), 0.0), 0.0)


def contact_masks(force, phi: np.ndarray, e: np.ndarray, omega: float, reach: float, mass: float,
                  restitution: np.ndarray, entry: np.ndarray | float = 1.0) -> np.ndarray:
    """Where the tip touches, per oscillator and phase point: bool (n, P).

    ``phi`` (n, P) [rad]: each oscillator's phase grid (signed lean angle, entry side negative, evenly
    spaced), ``e`` (n, P) [m]: the straight tip's infeed there (``reach cos phi + r - h``), ``omega``
    [rad/s], ``reach`` [m] (spin axis to the tip's load point), ``mass`` [kg] the modal mass,
    ``restitution`` (n,) of each oscillator, ``force`` a :class:`TableSlice` (``F_el``), ``entry``
    (n,): the tip's speed towards the surface at the entry strike over the surface's approach speed
    (1: the tip comes to the zone at rest on the straight filament; the scatter of the tips' residual
    vibration, brush_sim.realtime.model, makes it differ per filament). The step is the phase step
    over |omega| (symplectic Euler). A point is a touch when the tip is on the surface there."""
    phi = np.atleast_2d(np.asarray(phi, float))
    e = np.atleast_2d(np.asarray(e, float))
    n, P = phi.shape
    rest = np.broadcast_to(np.asarray(restitution, float), (n,))
    entry = np.broadcast_to(np.asarray(entry, float), (n,))
    om = abs(float(omega))
    touch = np.zeros((n, P), bool)
    if mass <= 0 or om == 0:
        return e > 0
    dt = (phi[:, 1] - phi[:, 0]) / om  # (n,)
    w = np.zeros(n)
    wd = np.zeros(n)
    started = np.zeros(n, bool)
    on = np.zeros(n, bool)  # resting on the surface
    left = np.zeros(n)  # [s] left of a strike's contact
    v_out = np.zeros(n)  # [m/s] relative speed the tip leaves a strike with
    e1 = float(force.e[1])
    for k in range(P):
        p, ek = phi[:, k], e[:, k]
        ed = -reach * np.sin(p) * om  # de/dt: the surface approaching the straight tip (> 0 on entry)
        edd = -reach * np.cos(p) * om * om
        inside = ek > 0
        Fe = force(p, np.maximum(ek, 0.0))
        # entry: the straight tip reaches the surface; the tip (at rest on the straight filament)
        # strikes it with the approach speed
        new = inside & ~started
        if new.any():
            started |= new
            w = np.where(new, ek, w)
            wd = np.where(new, ed, wd)
            t_c = math.pi * np.sqrt(mass * e1 / np.maximum(force(p, np.full(n, e1)), 1e-12))
            left = np.where(new, t_c, left)
            v_out = np.where(new, rest * ed * entry, v_out)
        live = started & inside
        # a strike: the tip on the surface for half a period of its mass on the beam's initial
        # stiffness, then off with r times the speed it came with
        strike = live & (left > 0)
        touch[:, k] |= strike
        w = np.where(strike, ek, w)
        wd = np.where(strike, ed, wd)
        left = np.where(strike, left - dt, left)
        ends = strike & (left <= 0)
        if ends.any():
            a = np.maximum(Fe / mass + edd, 1e-9)
            rests = ends & (2.0 * v_out / a <= dt)  # its rebound would land within one step
            on = np.where(rests, True, on)
            wd = np.where(ends & ~rests, ed + v_out, wd)
        free = live & ~strike
        # on the surface: stays while the surface can hold it, else lifts off with the surface's speed
        hold = free & on & (Fe + mass * edd >= 0.0)
        on = np.where(free & on & ~hold, False, on)
        touch[:, k] |= hold
        w = np.where(hold, ek, w)
        wd = np.where(hold, ed, wd)
        # in flight: the first mode under the beam's restoring force
        fly = free & ~hold & ~ends
        if fly.any():
            Fw = force(p, np.maximum(w, 0.0))
            wd = np.where(fly, wd - Fw / mass * dt, wd)
            w = np.where(fly, w + wd * dt, w)
            land = fly & (w <= ek)
            if land.any():  # a new strike with the landing speed
                g_d = np.maximum(ed - wd, 0.0)
                t_c = math.pi * np.sqrt(mass * e1 / np.maximum(force(p, np.full(n, e1)), 1e-12))
                left = np.where(land, t_c, left)
                v_out = np.where(land, rest * g_d, v_out)
                w = np.where(land, ek, w)
                wd = np.where(land, ed, wd)
                touch[:, k] |= land
        # out of the zone: the straight tip is clear of the surface again
        gone = started & ~inside
        on = np.where(gone, False, on)
        left = np.where(gone, 0.0, left)
    return touch


def strike_number(v_tip: float, infeed: float, tip_radius: float, first_period: float) -> float:
    """Passage time through the contact zone over the first bending period [-] (docs/fidelity.md):
    the tips strike (the trace is broken) where this is well below 1."""
    phi_c = math.acos(max(-1.0, 1.0 - infeed / tip_radius))
    return (2.0 * phi_c * tip_radius / max(v_tip, 1e-12)) / first_period
