"""Stable time step of a `Model` (PHYSICS.md section 4), wrapping `brush_sim.mechanics`.

``dt_crit`` is the minimum over the model's filament kinds of
``min(sqrt(m/k_ax), sqrt(m/k_sh), sqrt(I_perp/k_b), sqrt(I_ax/k_t), sqrt(m/K_U))``
(:func:`brush_sim.mechanics.critical_time_step`, clamp bending joint ``2 E I / L``), with the
contact unloading stiffness ``K_U`` [N/m] given by the contact code when contacts are on.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

from brush_sim import mechanics
from brush_sim.errors import UnstableTimeStepError

__all__ = ["StabilityWarning", "TimeStepLimit", "critical_time_step", "resolve_time_step",
           "MAX_QUIET_SAFETY_FACTOR"]

MAX_QUIET_SAFETY_FACTOR = 0.5  #: above this fraction of dt_crit a step is allowed but warned about


class StabilityWarning(UserWarning):
    """A time step close to the stability limit (safety factor above 0.5)."""


@dataclass(frozen=True, kw_only=True)
class TimeStepLimit:
    """The stability limit and where it comes from."""

    dt_crit: float  #: [s]
    mode: str  #: binding mode: axial, shear, bending, torsion or contact (K_U)
    filament_kind: int  #: index into `Model.specs` of the filament kind that binds

    def describe(self) -> str:
        return f"dt_crit = {self.dt_crit:.4g} s, set by the {self.mode} mode"


def critical_time_step(model, *, contact_unloading_stiffness: float | None = None) -> TimeStepLimit:
    """The `TimeStepLimit` of ``model`` (any object with ``specs`` of `FilamentSpec`)."""
    best = None
    for kind, spec in enumerate(model.specs):
        dt, mode = mechanics.critical_time_step(
            E=spec.material.E, nu=spec.material.nu, density=spec.material.rho, length=spec.length,
            diameter=spec.diameter, element_count=spec.element_count,
            contact_unloading_stiffness=contact_unloading_stiffness)
        if best is None or dt < best.dt_crit:
            best = TimeStepLimit(dt_crit=dt, mode=mode, filament_kind=kind)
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
    """Raise `UnstableTimeStepError` if ``dt > dt_crit``; warn if ``dt > 0.5 dt_crit``."""
    factor = dt / lim.dt_crit
    if factor > 1.0:
        raise UnstableTimeStepError(
            f"{where} = {dt:.4g} s is above the stability limit {lim.describe()} (safety factor "
            f"{factor:.3g} > 1); use at most {lim.dt_crit:.4g} s, typically 0.2 * dt_crit")
    if factor > MAX_QUIET_SAFETY_FACTOR:
        warnings.warn(f"{where} = {dt:.4g} s is {factor:.2f} x dt_crit ({lim.describe()}); "
                      f"safety factors above {MAX_QUIET_SAFETY_FACTOR} may lose accuracy or "
                      "stability with damping and contacts", StabilityWarning, stacklevel=3)
