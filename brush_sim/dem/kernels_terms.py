"""Per-element terms the rod kernels evaluate themselves (the *folded* substep, docs/gpu.md).

Every term here needs nothing but the element's own state, which the rod kernels (kernels_rod)
load anyway to integrate it; evaluated there, a term costs no launch of its own, no second read
of x, q, v, w and no atomic add into ``f``/``t``:

- gravity ``m g`` (brush_sim.dem.effects.Gravity) and air drag (`AirDrag`, `air_drag_force`);
- the element-workpiece contact (brush_sim.dem.kernels_workpiece.workpiece_term, with its
  history and sensor sums), on the state at the start of the step like the separate kernel;
- the pair list's rebuild rule (brush_sim.dem.kernels_contact.ends_moved) on the *new* state the
  kernel writes, i.e. on the state the next step starts from, plus (thread 0) the contact clock
  advance and the emptied touch list for the next step: what `pair_clock_check_kernel` did at the
  start of every step.

Two variants of the term function, chosen when the rod kernels are built (kernels_rod.ROD_KERNELS):
`element_terms` for any workpiece, `element_terms_plane` without the mesh path (plate or no
workpiece; the mesh query's registers would otherwise slow every rod kernel).

`ElementTerms` carries one switch per term (0: skipped, its arrays may be None); the solver owns
one instance (``Solver.terms``) that evaluators fill with their ``fold_into(terms, model)``.
With every switch off (``on = 0``) the rod kernels compute exactly what they computed before.
``accumulate`` says whether any evaluator still adds into the state's ``f``/``t``: when none does
(everything folded, e.g. plate contact alone, or mechanics alone) the rod kernels neither read nor
clear them (48 B per element and substep less).
The forces of the terms enter the element's sum before the evaluators' accumulators:
``F = F_joints + ((m g + drag + F_workpiece) + f[i])``, where the separate sequence had
``F_joints + f[i]`` with ``f[i]`` summed in launch order (gravity, drag, workpiece, pairs):
the same bits without element-element pairs, float32 rounding of the pair sums with them.
"""

import warp as wp

from brush_sim.dem.effects import air_drag_force
from brush_sim.dem.kernels_contact import ContactParams, ends_moved, hub_rotation
from brush_sim.dem.kernels_sensor import SensorArrays
from brush_sim.dem.kernels_workpiece import WorkpieceGeometry, workpiece_term, workpiece_term_plane

__all__ = ["ElementTerms", "element_terms", "element_terms_plane", "after_update", "advance_clock"]


@wp.struct
class ElementTerms:
    """The folded terms and what they need (module doc); SI units."""

    on: int  # any term below (0: the rod kernels skip this struct entirely)
    accumulate: int  # 1: evaluators add into state f/t, the rod kernels read and clear them (0: untouched)
    gravity_on: int
    gravity: wp.vec3  # [m/s^2]
    mass: wp.array(dtype=float)  # element mass [kg] (gravity, workpiece damping)
    drag_on: int
    half_rho_cd: float  # rho_air C_d / 2 [kg/m^3]
    half_rho_cf: float  # rho_air C_f / 2 [kg/m^3]
    radius: wp.array(dtype=float)  # element radius [m] (drag, workpiece)
    workpiece_on: int
    geometry: WorkpieceGeometry
    params: ContactParams  # the element-workpiece law
    pose: wp.array(dtype=wp.transform)  # (1,) workpiece pose in the tool frame
    pose_velocity: wp.array(dtype=wp.vec3)  # (1,) [m/s]
    active: wp.array(dtype=wp.int32)  # element-workpiece history (brush_sim.dem.contacts.WorkpieceContacts)
    delta0: wp.array(dtype=float)
    xi: wp.array(dtype=wp.vec3)
    sensors: SensorArrays
    check_on: int  # the pair list's rebuild rule (brush_sim.dem.contacts.FilamentContacts)
    trigger: float  # [m] an end moving this far in the hub frame flags a rebuild
    ref_a: wp.array(dtype=wp.vec3)  # element ends at the last rebuild, hub frame [m]
    ref_b: wp.array(dtype=wp.vec3)
    flag: wp.array(dtype=wp.int32)  # (1,) rebuild wanted
    clock: wp.array(dtype=wp.int32)  # (1,) contact clock [steps]
    touch_count: wp.array(dtype=wp.int32)  # (1,) touch list length
    touch_last: wp.array(dtype=wp.int32)  # (1,) the touch list length of the step just done (host readers)


# Inlined by force: these take the ~1.7 KB ElementTerms by value, which an out-of-line call copies
# per element (the CPU compiler kept element_terms out of line: ~10 % of a plate-contact step).
@wp.func(inline=True)
def body_forces(terms: ElementTerms, i: int, h: float, q: wp.quat, v: wp.vec3):
    """Gravity and air drag [N] on element ``i`` (those switched on)."""
    f = wp.vec3(0.0)
    if terms.gravity_on != 0:
        f = f + terms.gravity * terms.mass[i]
    if terms.drag_on != 0:
        f = f + air_drag_force(terms.radius[i], h, q, v, terms.half_rho_cd, terms.half_rho_cf)
    return f


@wp.func(inline=True)
def element_terms(terms: ElementTerms, i: int, is_tip: bool, fil: int, h: float, x: wp.vec3, q: wp.quat,
                  v: wp.vec3, w: wp.vec3, dt: float):
    """Force [N] and torque [N m] of the switched-on terms on element ``i`` (filament ``fil``,
    half length ``h``) at its state ``x``, ``q``, ``v``, ``w`` (start of the step); any workpiece."""
    f = body_forces(terms, i, h, q, v)
    t = wp.vec3(0.0)
    if terms.workpiece_on != 0:
        hit, fw, tw = workpiece_term(i, x, q, v, w, terms.radius[i], h, terms.mass, fil, is_tip, terms.pose,
                                     terms.pose_velocity, terms.geometry, terms.params, dt, terms.active,
                                     terms.delta0, terms.xi, terms.sensors)
        if hit:
            f = f + fw
            t = t + tw
    return f, t


@wp.func(inline=True)
def element_terms_plane(terms: ElementTerms, i: int, is_tip: bool, fil: int, h: float, x: wp.vec3, q: wp.quat,
                        v: wp.vec3, w: wp.vec3, dt: float):
    """`element_terms` with a plate workpiece (or none): no mesh code, a lean rod kernel."""
    f = body_forces(terms, i, h, q, v)
    t = wp.vec3(0.0)
    if terms.workpiece_on != 0:
        hit, fw, tw = workpiece_term_plane(i, x, q, v, w, terms.radius[i], h, terms.mass, fil, is_tip, terms.pose,
                                           terms.pose_velocity, terms.geometry, terms.params, dt, terms.active,
                                           terms.delta0, terms.xi, terms.sensors)
        if hit:
            f = f + fw
            t = t + tw
    return f, t


@wp.func(inline=True)
def after_update(terms: ElementTerms, i: int, h: float, theta_new: wp.float64, x_new: wp.vec3, q_new: wp.quat):
    """After element ``i`` got its new state (``x_new``, ``q_new`` at hub angle ``theta_new``):
    flag a pair-list rebuild for the next step if an end moved beyond the trigger."""
    if terms.check_on != 0:
        if ends_moved(x_new, q_new, h, hub_rotation(theta_new), terms.ref_a, terms.ref_b, i, terms.trigger):
            terms.flag[0] = 1


@wp.func(inline=True)
def advance_clock(terms: ElementTerms):
    """Thread 0, once per step: the contact clock and the empty touch list of the next step (the
    length of this step's list kept in ``touch_last``)."""
    if terms.check_on != 0:
        terms.clock[0] = terms.clock[0] + 1
        terms.touch_last[0] = terms.touch_count[0]
        terms.touch_count[0] = 0
