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

__all__ = ["FIRST_MODE_MASS", "TableSlice", "contact_masks", "strike_number"]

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
                  restitution: np.ndarray, entry: np.ndarray | float = 1.0, *, engine: str = "auto") -> np.ndarray:
    """Where the tip touches, per oscillator and phase point: bool (n, P).

    ``engine``: "numpy" steps all oscillators together in numpy (the reference); "warp" runs one
    CPU thread per oscillator through the same steps in a compiled Warp kernel (float64; about a
    hundred times faster, which a spindle-speed ramp needs: every 0.5 % of speed integrates the
    masks again); "auto" takes "warp" for a :class:`TableSlice` force and "numpy" otherwise.

    ``phi`` (n, P) [rad]: each oscillator's phase grid (signed lean angle, entry side negative, evenly
    spaced), ``e`` (n, P) [m]: the straight tip's infeed there (``reach cos phi + r - h``), ``omega``
    [rad/s], ``reach`` [m] (spin axis to the tip's load point), ``mass`` [kg] the modal mass,
    ``restitution`` (n,) of each oscillator, ``force`` a :class:`TableSlice` (``F_el``), ``entry``
    (n,): the tip's speed towards the surface at the entry strike over the surface's approach speed
    (1: the tip comes to the zone at rest on the straight filament; the scatter of the tips' residual
    vibration, brush_sim.realtime.model, makes it differ per filament). The step is the phase step
    over |omega| (symplectic Euler). A point is a touch when the tip is on the surface there."""
    if engine == "auto":
        engine = "warp" if isinstance(force, TableSlice) else "numpy"
    if engine not in ("numpy", "warp"):
        raise ValueError(f"contact_masks engine {engine!r}: expected auto, numpy or warp")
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
    # along the whole pass at once: the surface's speed and acceleration relative to the straight tip
    # (de/dt > 0 on entry), the beam's force on the surface, a strike's duration (half a period of the
    # tip mass on the beam's initial stiffness F_el(beta, e_1) / e_1)
    ED = -reach * np.sin(phi) * om
    EDD = -reach * np.cos(phi) * om * om
    FE = force(phi, np.maximum(e, 0.0))
    TC = math.pi * np.sqrt(mass * e1 / np.maximum(force(phi, np.full_like(phi, e1)), 1e-12))
    if engine == "warp":
        return _contact_masks_warp(force, phi, e, ED, EDD, FE, TC, mass, rest, entry, dt)
    A = np.maximum(FE / mass + EDD, 1e-9)  # the tip's acceleration back towards the surface
    INSIDE = e > 0
    HOLDS = FE + mass * EDD >= 0.0
    k = 0
    while k < P:
        if started.all() and on.all() and not (left > 0).any():
            # every tip rests on the surface: it stays there up to its first lift-off (or the exit);
            # jump to the first lift-off of any of them (the same steps as one by one)
            lift = INSIDE[:, k:] & ~HOLDS[:, k:]
            first = np.where(lift.any(axis=1), lift.argmax(axis=1), P - k)
            k2 = k + int(first.min())
            touch[:, k:k2] = INSIDE[:, k:k2]
            if k2 >= P:
                break
            if k2 > k:
                w, wd = e[:, k2 - 1].copy(), ED[:, k2 - 1].copy()
                gone = ~INSIDE[:, k:k2].all(axis=1)  # left the zone on the way (no re-entry: e falls)
                on &= ~gone
            k = k2
        ek, ed, edd, Fe = e[:, k], ED[:, k], EDD[:, k], FE[:, k]
        inside = INSIDE[:, k]
        # entry: the straight tip reaches the surface; the tip (at rest on the straight filament)
        # strikes it with the approach speed
        new = inside & ~started
        if new.any():
            started |= new
            left[new] = TC[new, k]
            v_out[new] = (rest * ed * entry)[new]
        live = started & inside
        # a strike: the tip on the surface for its duration, then off with r times the speed it came with
        strike = live & (left > 0)
        touch[:, k] = strike
        w[strike] = ek[strike]
        wd[strike] = ed[strike]
        left[strike] -= dt[strike]
        ends = strike & (left <= 0)
        if ends.any():
            rests = ends & (2.0 * v_out / A[:, k] <= dt)  # its rebound would land within one step
            on |= rests
            go = ends & ~rests
            wd[go] = ed[go] + v_out[go]
        free = live & ~strike
        # on the surface: stays while the surface can hold it, else lifts off with the surface's speed
        hold = free & on & (Fe + mass * edd >= 0.0)
        on &= ~(free & ~hold)
        touch[:, k] |= hold
        w[hold] = ek[hold]
        wd[hold] = ed[hold]
        # in flight: the first mode under the beam's restoring force
        fly = free & ~hold & ~ends
        if fly.any():
            Fw = force(phi[fly, k], np.maximum(w[fly], 0.0))
            wd[fly] -= Fw / mass * dt[fly]
            w[fly] += wd[fly] * dt[fly]
            land = np.zeros(n, bool)
            land[fly] = w[fly] <= ek[fly]
            if land.any():  # a new strike with the landing speed
                left[land] = TC[land, k]
                v_out[land] = rest[land] * np.maximum(ed[land] - wd[land], 0.0)
                w[land] = ek[land]
                wd[land] = ed[land]
                touch[:, k] |= land
        # out of the zone: the straight tip is clear of the surface again
        gone = started & ~inside
        on &= ~gone
        left[gone] = 0.0
        k += 1
    return touch


_KERNEL = None


def _masks_kernel():
    """The Warp kernel of `contact_masks` (built on first use): one thread per oscillator walks its
    phase points through the steps of the numpy loop, in float64."""
    global _KERNEL
    if _KERNEL is not None:
        return _KERNEL
    import warp as wp

    f64 = wp.float64

    @wp.func
    def table_force(F: wp.array2d(dtype=f64), beta0: f64, db: f64, de: f64, bi_max: f64, beta: f64, ee: f64) -> f64:
        # TableSlice.__call__: bilinear in (beta, e), clipped to the table, 0 at e <= 0
        if ee <= f64(0.0):
            return f64(0.0)
        ne = F.shape[1]
        bi = wp.clamp((beta - beta0) / db, f64(0.0), bi_max)
        ej = wp.max(ee / de, f64(0.0))
        i0 = int(bi)
        j0 = wp.min(int(ej), ne - 2)
        fb = bi - f64(float(i0))
        fe = ej - f64(float(j0))
        v0 = F[i0, j0] + fe * (F[i0, j0 + 1] - F[i0, j0])
        v1 = F[i0 + 1, j0] + fe * (F[i0 + 1, j0 + 1] - F[i0 + 1, j0])
        return wp.max(v0 + fb * (v1 - v0), f64(0.0))

    @wp.kernel
    def contact_masks_kernel(phi: wp.array2d(dtype=f64), e: wp.array2d(dtype=f64), ED: wp.array2d(dtype=f64),
                             EDD: wp.array2d(dtype=f64), FE: wp.array2d(dtype=f64), TC: wp.array2d(dtype=f64),
                             F: wp.array2d(dtype=f64), beta0: f64, db: f64, de: f64, bi_max: f64,
                             a_min: f64, mass: f64,
                             rest: wp.array(dtype=f64), entry: wp.array(dtype=f64), dt: wp.array(dtype=f64),
                             touch: wp.array2d(dtype=wp.int8)):
        i = wp.tid()
        P = phi.shape[1]
        w = f64(0.0)
        wd = f64(0.0)
        left = f64(0.0)
        v_out = f64(0.0)
        started = int(0)
        on = int(0)
        h = dt[i]
        for k in range(P):
            ek = e[i, k]
            ed = ED[i, k]
            edd = EDD[i, k]
            inside = int(0)
            if ek > f64(0.0):
                inside = 1
            if inside == 1 and started == 0:  # entry: the tip strikes with the approach speed
                started = 1
                left = TC[i, k]
                v_out = rest[i] * ed * entry[i]
            live = int(0)
            if started == 1 and inside == 1:
                live = 1
            hit = int(0)
            ends = int(0)
            if live == 1 and left > f64(0.0):  # a strike: on the surface for its duration
                hit = 1
                w = ek
                wd = ed
                left = left - h
                if left <= f64(0.0):
                    ends = 1
                    a = wp.max(FE[i, k] / mass + edd, a_min)
                    if f64(2.0) * v_out / a <= h:  # its rebound lands within one step
                        on = 1
                    else:
                        wd = ed + v_out
            if live == 1 and hit == 0:
                if on == 1 and FE[i, k] + mass * edd >= f64(0.0):  # resting, held by the surface
                    hit = 1
                    w = ek
                    wd = ed
                else:  # in flight under the beam's restoring force
                    on = 0
                    fw = table_force(F, beta0, db, de, bi_max, phi[i, k], wp.max(w, f64(0.0)))
                    wd = wd - fw / mass * h
                    w = w + wd * h
                    if w <= ek:  # lands: a new strike with the landing speed
                        left = TC[i, k]
                        v_out = rest[i] * wp.max(ed - wd, f64(0.0))
                        w = ek
                        wd = ed
                        hit = 1
            if started == 1 and inside == 0:  # out of the zone
                on = 0
                left = f64(0.0)
            touch[i, k] = wp.int8(hit)

    _KERNEL = contact_masks_kernel
    return _KERNEL


def _contact_masks_warp(force, phi, e, ED, EDD, FE, TC, mass, rest, entry, dt) -> np.ndarray:
    """`contact_masks`' steps in the compiled kernel, on the arrays `contact_masks` prepared."""
    import warp as wp

    from brush_sim.dem.model import warp_device

    warp_device("cpu")  # Warp initialized without its banner
    n, P = phi.shape
    kern = _masks_kernel()

    def arr(a, dtype=wp.float64):
        return wp.array(np.ascontiguousarray(a), dtype=dtype, device="cpu")

    touch = wp.zeros((n, P), dtype=wp.int8, device="cpu")
    wp.launch(kern, dim=n, inputs=[arr(phi), arr(e), arr(ED), arr(EDD), arr(FE), arr(TC), arr(force.F),
                                   wp.float64(force.beta[0]), wp.float64(force._db), wp.float64(force._de),
                                   wp.float64(force.F.shape[0] - 1.000001), wp.float64(1e-9), wp.float64(mass),
                                   arr(rest), arr(entry), arr(dt)],
              outputs=[touch], device="cpu")
    return touch.numpy().astype(bool)


def strike_number(v_tip: float, infeed: float, tip_radius: float, first_period: float) -> float:
    """Passage time through the contact zone over the first bending period [-] (docs/fidelity.md):
    the tips strike (the trace is broken) where this is well below 1."""
    phi_c = math.acos(max(-1.0, 1.0 - infeed / tip_radius))
    return (2.0 * phi_c * tip_radius / max(v_tip, 1e-12)) / first_period
