"""Derived quantities of a scene (what `brush-sim scene show` prints), numpy-free and ROS-free.

Everything comes from brush_sim.mechanics (one source of truth for the
formulas the DEM builder uses too); the DEM takes its contact stiffnesses and the K_U that bounds
dt from here (`contact_stiffnesses`), so `scene show` and a run agree on dt.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from brush_sim import mechanics
from brush_sim.materials import get_material
from brush_sim.scene import RoundBrush, Scene

__all__ = ["Derived", "derive", "ContactStiffness", "contact_stiffnesses", "contact_loading_stiffness",
           "contact_unloading_stiffness"]


@dataclass(frozen=True, kw_only=True)
class Derived:
    hub_radius: float | None  #: R_h [m] (round brush)
    tip_radius: float  #: [m]
    spindle_speed: float  #: [rad/s]
    spindle_rpm: float  #: [1/min]
    tip_speed: float  #: [m/s]
    revolution_time: float  #: [s]
    element_length: float  #: L [m]
    element_mass: float  #: [kg]
    bending_stiffness: float  #: EI [N m^2]
    first_bending_frequency: float  #: continuum cantilever [Hz]
    contact_stiffness: float  #: K_L element-workpiece [N/m]
    contact_stiffness_filament: float  #: K_L element-element [N/m]
    contact_unloading_stiffness_workpiece: float  #: K_U element-workpiece [N/m]
    contact_unloading_stiffness_filament: float  #: K_U element-element [N/m]
    contact_unloading_stiffness: float  #: the stiffer K_U of the two pairs: what bounds dt [N/m]
    critical_time_step: float  #: dt_crit [s]
    binding_mode: str
    stable_time_step: float  #: dt_max: dt_crit lowered for the joint damping (brush_sim.dem.timestep) [s]
    time_step: float  #: chosen dt [s]
    time_step_source: str
    steps_per_second: float  #: steps per simulated second
    element_count: int
    filament_count: int

    def as_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True, kw_only=True)
class ContactStiffness:
    """Loading (K_L) and unloading (K_U = K_L / e^2 hysteretic, = k_n spring-dashpot) stiffness of
    both contact pairs [N/m]."""

    workpiece: float  #: K_L element-workpiece
    filament: float  #: K_L element-element
    unloading_workpiece: float
    unloading_filament: float

    @property
    def unloading_max(self) -> float:
        """The stiffest contact spring [N/m] (critical time step ``sqrt(m / K_U)``)."""
        return max(self.unloading_workpiece, self.unloading_filament)


def contact_stiffnesses(scene: Scene) -> ContactStiffness:
    """K_L and K_U of both pairs: ``model.contact_stiffness`` if given (both pairs), else
    ``f_K * E_eq * d_f`` with E_eq of filament-workpiece and filament-filament materials."""
    m = scene.model
    f = get_material(scene.tool.material)
    if m.contact_stiffness is not None:
        k_w = k_f = float(m.contact_stiffness)
    else:
        w = get_material(scene.workpiece.material)
        d, fk = scene.tool.filament_diameter, m.contact_stiffness_factor
        k_w = mechanics.contact_stiffness(E_eq=mechanics.equivalent_modulus(f.E, f.nu, w.E, w.nu), diameter=d,
                                          factor=fk)
        k_f = mechanics.contact_stiffness(E_eq=mechanics.equivalent_modulus(f.E, f.nu, f.E, f.nu), diameter=d,
                                          factor=fk)

    def unload(k):
        if m.contact_law == "hysteretic":
            return mechanics.unloading_stiffness(loading_stiffness=k, restitution=m.restitution)
        return k

    return ContactStiffness(workpiece=k_w, filament=k_f, unloading_workpiece=unload(k_w),
                            unloading_filament=unload(k_f))


def contact_loading_stiffness(scene: Scene) -> float:
    """K_L element-workpiece [N/m]: given, or f_K * E_eq * d_f from the filament and workpiece materials."""
    return contact_stiffnesses(scene).workpiece


def contact_unloading_stiffness(scene: Scene) -> float:
    """The stiffest contact spring of the scene [N/m]: the larger K_U of the two pairs."""
    return contact_stiffnesses(scene).unloading_max


def derive(scene: Scene) -> Derived:
    tool, model = scene.tool, scene.model
    mat = get_material(tool.material)
    n = model.elements_per_filament
    el = mechanics.element_properties(length=tool.filament_length, diameter=tool.filament_diameter,
                                      element_count=n, density=mat.rho)
    sec = mechanics.section(tool.filament_diameter)
    ks = contact_stiffnesses(scene)
    k_u = ks.unloading_max
    dt_crit, mode = mechanics.critical_time_step(
        E=mat.E, nu=mat.nu, density=mat.rho, length=tool.filament_length,
        diameter=tool.filament_diameter, element_count=n, contact_unloading_stiffness=k_u)
    if model.time_step is not None:
        dt, src = model.time_step, "model.time_step"
    else:
        dt, src = model.safety_factor * dt_crit, f"model.safety_factor {model.safety_factor:g} x dt_crit"
    omega = scene.process.omega(tool.tip_radius)
    return Derived(
        hub_radius=tool.hub_radius if isinstance(tool, RoundBrush) else None,
        tip_radius=tool.tip_radius,
        spindle_speed=omega,
        spindle_rpm=omega * 60.0 / (2.0 * math.pi),
        tip_speed=omega * tool.tip_radius,
        revolution_time=2.0 * math.pi / omega if omega > 0 else math.inf,
        element_length=el.length,
        element_mass=el.mass,
        bending_stiffness=mat.E * sec.second_moment,
        first_bending_frequency=mechanics.cantilever_first_frequency(
            E=mat.E, density=mat.rho, length=tool.filament_length, diameter=tool.filament_diameter),
        contact_stiffness=ks.workpiece,
        contact_stiffness_filament=ks.filament,
        contact_unloading_stiffness_workpiece=ks.unloading_workpiece,
        contact_unloading_stiffness_filament=ks.unloading_filament,
        contact_unloading_stiffness=k_u,
        critical_time_step=dt_crit,
        binding_mode=mode,
        stable_time_step=dt_crit * mechanics.damping_factor(model.damping_ratio),
        time_step=dt,
        time_step_source=src,
        steps_per_second=1.0 / dt,
        element_count=tool.filament_count * n,
        filament_count=tool.filament_count,
    )
