"""Stable time step of a `Model` (docs/physics.md section 4), wrapping `brush_sim.mechanics`.

``dt_crit`` is the minimum over the model's filament kinds of
``min(sqrt(m/k_ax), sqrt(m/k_sh), sqrt(I_perp/k_b), sqrt(I_ax/k_t), sqrt(m/K_U))``
(:func:`brush_sim.mechanics.critical_time_step`, clamp bending joint ``2 E I / L``), with the
contact unloading stiffness ``K_U`` [N/m] given by the contact code when contacts are on.

Joint damping lowers the explicit stability limit (docs/physics.md's formula is for the undamped
joints): for one damped oscillator, semi-implicit Euler is stable for
``omega dt < 2 (sqrt(1 + zeta^2) - zeta)``. Bisection on the chain (25 mm and 8.9 mm filaments,
zeta = 0.1 ... 2, random initial velocities, see docs/mechanics.md) found the limit
``dt_max = dt_crit (sqrt(1 + (c zeta)^2) - c zeta)`` with c ~ sqrt(2) for small zeta (the
highest axial chain mode sees zeta * sqrt(2)) up to c ~ 1.85; this module uses ``c = 1.9``
(below every limit measured; undamped, the chain is stable up to ~0.98-1.0 dt_crit). A step above
``dt_max`` is refused; safety factors stay relative to ``dt_crit`` as docs/physics.md defines them.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

from brush_sim import mechanics
from brush_sim.errors import UnstableTimeStepError

__all__ = ["StabilityWarning", "TimeStepLimit", "critical_time_step", "resolve_time_step",
           "check_time_step", "damping_factor", "MAX_QUIET_SAFETY_FACTOR", "DAMPING_MODE_FACTOR"]

MAX_QUIET_SAFETY_FACTOR = 0.5  #: above this fraction of dt_crit a step is allowed but warned about
DAMPING_MODE_FACTOR = mechanics.DAMPING_MODE_FACTOR  #: c of the damped limit (module doc), fitted conservatively
damping_factor = mechanics.damping_factor  #: ``dt_max / dt_crit`` for a joint damping ratio (one formula, in mechanics)


class StabilityWarning(UserWarning):
    """A time step close to the stability limit (safety factor above 0.5)."""


@dataclass(frozen=True, kw_only=True)
class TimeStepLimit:
    """The stability limit and where it comes from."""

    dt_crit: float  #: docs/physics.md section 4 limit of the binding filament kind [s]
    mode: str  #: binding mode: axial, shear, bending, torsion or contact (K_U)
    filament_kind: int  #: index into `Model.specs` of the filament kind that binds
    damping_ratio: float = 0.0  #: joint damping ratio zeta of that kind
    dt_max: float = 0.0  #: largest stable step with that damping, ``dt_crit * damping_factor`` [s]

    def describe(self) -> str:
        text = f"dt_crit = {self.dt_crit:.4g} s, set by the {self.mode} mode"
        if self.damping_ratio > 0:
            text += (f"; with joint damping zeta = {self.damping_ratio:g} the stable limit is "
                     f"{self.dt_max:.4g} s")
        return text


def critical_time_step(model, *, contact_unloading_stiffness: float | None = None) -> TimeStepLimit:
    """The `TimeStepLimit` of ``model`` (any object with ``specs`` of `FilamentSpec`)."""
    best = None
    for kind, spec in enumerate(model.specs):
        dt, mode = mechanics.critical_time_step(
            E=spec.material.E, nu=spec.material.nu, density=spec.material.rho, length=spec.length,
            diameter=spec.diameter, element_count=spec.element_count,
            contact_unloading_stiffness=contact_unloading_stiffness)
        dt_max = dt * damping_factor(spec.damping_ratio)
        if best is None or dt_max < best.dt_max:
            best = TimeStepLimit(dt_crit=dt, mode=mode, filament_kind=kind,
                                 damping_ratio=spec.damping_ratio, dt_max=dt_max)
    if best is None:
        raise ValueError("critical_time_step: the model has no filaments")
    return best


def resolve_time_step(model, *, time_step: float | None = None, safety_factor: float = 0.2,
                      contact_unloading_stiffness: float | None = None,
                      where: str = "time_step") -> tuple[float, TimeStepLimit]:
    """The step to use [s] and the limit: ``time_step`` if given (refused above ``dt_crit``),
    else ``safety_factor * dt_crit``. Warns (`StabilityWarning`) when ``dt / dt_crit > 0.5``.

    ``where`` names the setting in messages (e.g. the scene key ``model.time_step``).
    """
    lim = critical_time_step(model, contact_unloading_stiffness=contact_unloading_stiffness)
    if time_step is None:
        if not safety_factor > 0:
            raise UnstableTimeStepError(f"safety factor {safety_factor} must be > 0 "
                                        f"(fraction of {lim.describe()})")
        dt = safety_factor * lim.dt_crit
    else:
        dt = float(time_step)
        if not dt > 0:
            raise UnstableTimeStepError(f"{where} = {dt} s must be > 0")
    check_time_step(dt, lim, where=where)
    return dt, lim


def check_time_step(dt: float, lim: TimeStepLimit, *, where: str = "time_step") -> None:
    """Raise `UnstableTimeStepError` if ``dt > dt_max`` (= dt_crit without damping); warn if
    ``dt > 0.5 dt_crit``."""
    factor = dt / lim.dt_crit
    if dt > lim.dt_max:
        raise UnstableTimeStepError(
            f"{where} = {dt:.4g} s is above the stability limit: {lim.describe()} (safety factor "
            f"{factor:.3g}); use at most {lim.dt_max:.4g} s, typically 0.2 * dt_crit")
    if factor > MAX_QUIET_SAFETY_FACTOR:
        warnings.warn(f"{where} = {dt:.4g} s is {factor:.2f} x dt_crit ({lim.describe()}); "
                      f"safety factors above {MAX_QUIET_SAFETY_FACTOR} may lose accuracy or "
                      "stability with damping and contacts", StabilityWarning, stacklevel=3)
