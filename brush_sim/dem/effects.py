"""Body-force effects as force evaluators: gravity and air drag (register only when on).

An effect that is off is simply never registered with the solver, so it builds and launches
nothing. Each evaluator has ``name`` and ``eval(model, state, control, dt)`` adding into
``state.f`` / ``state.t`` (the solver's force-evaluator protocol).

Air drag (seed 2 names gravity and air drag as the only body forces): still air, per element a
cylinder in cross flow, ``F = -1/2 rho_air C_d (2 r L) |v_n| v_n`` with ``v_n`` the velocity
normal to the element axis, plus an axial skin-friction term
``-1/2 rho_air C_f (2 pi r L) |v_a| v_a`` (``C_f`` default 0: an assumption to switch on).
Drag acts at the element center (no drag moment from spin).
"""

from __future__ import annotations

from dataclasses import dataclass

import warp as wp

wp.set_module_options({"enable_backward": False})

__all__ = ["Gravity", "AirDrag", "gravity_kernel", "air_drag_kernel", "air_drag_force", "gravity_towards",
           "STANDARD_GRAVITY"]

STANDARD_GRAVITY = 9.80665  #: [m/s^2]


@wp.kernel
def gravity_kernel(element_mass: wp.array(dtype=float), g: wp.vec3, f: wp.array(dtype=wp.vec3)):
    i = wp.tid()
    wp.atomic_add(f, i, g * element_mass[i])


@wp.func
def air_drag_force(r: float, half_length: float, q: wp.quat, v: wp.vec3, half_rho_cd: float, half_rho_cf: float):
    """Drag [N] on an element of radius ``r`` [m] and half length [m], orientation ``q``, velocity
    ``v`` [m/s] (module doc; ``half_rho_*`` = rho_air C / 2 [kg/m^3])."""
    e = wp.quat_rotate(q, wp.vec3(0.0, 0.0, 1.0))
    va = e * wp.dot(v, e)
    vn = v - va
    length = 2.0 * half_length
    drag = vn * (-half_rho_cd * 2.0 * r * length * wp.length(vn))
    return drag - va * (half_rho_cf * 2.0 * 3.14159265 * r * length * wp.length(va))


@wp.kernel
def air_drag_kernel(element_radius: wp.array(dtype=float), element_half_length: wp.array(dtype=float),
                    q: wp.array(dtype=wp.quat), v: wp.array(dtype=wp.vec3), half_rho_cd: float,
                    half_rho_cf: float, f: wp.array(dtype=wp.vec3)):
    i = wp.tid()
    wp.atomic_add(f, i, air_drag_force(element_radius[i], element_half_length[i], q[i], v[i], half_rho_cd,
                                       half_rho_cf))


@dataclass(frozen=True, kw_only=True)
class Gravity:
    """Uniform gravity ``acceleration`` [m/s^2] in the world (brush_tool) frame (a scene's default:
    :func:`gravity_towards`, standard gravity towards the workpiece)."""

    acceleration: tuple[float, float, float] = (0.0, 0.0, -STANDARD_GRAVITY)
    name: str = "gravity"

    def eval(self, model, state, control, dt) -> None:
        wp.launch(gravity_kernel, dim=model.element_count,
                  inputs=[model.element_mass, wp.vec3(*self.acceleration)], outputs=[state.f],
                  device=model.device)

    def fold_into(self, terms, model) -> bool:
        """Let the rod kernels add ``m g`` themselves (brush_sim.dem.kernels_terms); True: `eval`
        has nothing left to launch."""
        terms.gravity_on = 1
        terms.gravity = wp.vec3(*self.acceleration)
        terms.mass = model.element_mass
        return True


def gravity_towards(surface_normal, *, g: float = STANDARD_GRAVITY) -> tuple[float, float, float]:
    """Gravity [m/s^2] of magnitude ``g`` pointing against ``surface_normal`` (the workpiece surface
    normal, pointing towards the tool, in the tool frame): down onto the workpiece."""
    n = [float(v) for v in surface_normal]
    norm = sum(v * v for v in n) ** 0.5
    return tuple(-g * v / norm for v in n)


@dataclass(frozen=True, kw_only=True)
class AirDrag:
    """Quadratic air drag in still air (module doc)."""

    air_density: float = 1.204  #: [kg/m^3], dry air at 20 C
    drag_coefficient: float = 1.2  #: C_d of a cylinder in cross flow, Re ~ 1e2..1e5 [-]
    skin_friction_coefficient: float = 0.0  #: axial C_f [-]
    name: str = "air_drag"

    def eval(self, model, state, control, dt) -> None:
        wp.launch(air_drag_kernel, dim=model.element_count,
                  inputs=[model.element_radius, model.element_half_length, state.q, state.v,
                          0.5 * self.air_density * self.drag_coefficient,
                          0.5 * self.air_density * self.skin_friction_coefficient],
                  outputs=[state.f], device=model.device)

    def fold_into(self, terms, model) -> bool:
        """Let the rod kernels add the drag themselves (brush_sim.dem.kernels_terms); True: `eval`
        has nothing left to launch."""
        terms.drag_on = 1
        terms.half_rho_cd = 0.5 * self.air_density * self.drag_coefficient
        terms.half_rho_cf = 0.5 * self.air_density * self.skin_friction_coefficient
        terms.radius = model.element_radius
        return True
