"""Derived quantities of a scene (what `brush-sim scene show` prints), numpy-free and ROS-free.

Everything comes from brush_sim.mechanics (one source of truth for the
formulas the DEM builder uses too).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from brush_sim import mechanics
from brush_sim.dem.timestep import damping_factor
from brush_sim.materials import get_material
from brush_sim.scene import RoundBrush, Scene

__all__ = ["Derived", "derive", "contact_loading_stiffness", "contact_unloading_stiffness"]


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
    contact_stiffness: float  #: K_L [N/m]
    contact_unloading_stiffness: float  #: K_U [N/m]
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


def contact_loading_stiffness(scene: Scene) -> float:
    """K_L [N/m]: given, or f_K * E_eq * d_f from the filament and workpiece materials."""
    if scene.model.contact_stiffness is not None:
        return scene.model.contact_stiffness
    f = get_material(scene.tool.material)
    w = get_material(scene.workpiece.material)
    e_eq = mechanics.equivalent_modulus(f.E, f.nu, w.E, w.nu)
    return mechanics.contact_stiffness(E_eq=e_eq, diameter=scene.tool.filament_diameter,
                                       factor=scene.model.contact_stiffness_factor)


def contact_unloading_stiffness(scene: Scene) -> float:
    """Stiffest contact spring: K_U = K_L / e^2 (hysteretic) or k_n (spring-dashpot) [N/m]."""
    k_l = contact_loading_stiffness(scene)
    if scene.model.contact_law == "hysteretic":
        return mechanics.unloading_stiffness(loading_stiffness=k_l, restitution=scene.model.restitution)
    return k_l


def derive(scene: Scene) -> Derived:
    tool, model = scene.tool, scene.model
    mat = get_material(tool.material)
    n = model.elements_per_filament
    el = mechanics.element_properties(length=tool.filament_length, diameter=tool.filament_diameter,
                                      element_count=n, density=mat.rho)
    sec = mechanics.section(tool.filament_diameter)
    k_u = contact_unloading_stiffness(scene)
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
        contact_stiffness=contact_loading_stiffness(scene),
        contact_unloading_stiffness=k_u,
        critical_time_step=dt_crit,
        binding_mode=mode,
        stable_time_step=dt_crit * damping_factor(model.damping_ratio),
        time_step=dt,
        time_step_source=src,
        steps_per_second=1.0 / dt,
        element_count=tool.filament_count * n,
        filament_count=tool.filament_count,
    )
