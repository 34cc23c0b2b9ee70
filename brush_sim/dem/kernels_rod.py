"""Warp kernels of the filament chain: joint wrenches fused with the symplectic integration.

Joint (docs/physics.md section 2) between a parent ``a`` (the previous element, or the hub anchor)
and a child ``b`` at their common end point. With ``e`` the parent axis, lever arms
``r_a = +h_a e_a`` and ``r_b = -h_b e_b``, gap ``g = (x_b + r_b) - (x_a + r_a)``:
- axial + shear: ``F_b = -(k_sh g + (k_ax - k_sh)(g.e) e)`` (plus the same form in the relative
  velocity of the two end points with the dashpots), ``F_a = -F_b``. The potential
  ``U = k_sh |g|^2 / 2 + (k_ax - k_sh)(g.e)^2 / 2`` also turns ``e`` and so the parent gets
  ``-(k_ax - k_sh)(g.e)(e x g)``: this keeps forces exactly conservative and angular momentum exact;
- bending + torsion: ``q_r = conj(q_a) q_b = (s, u)`` (``s >= 0``, ``u`` in the parent frame),
  potential ``U = 2 (k_b u_x^2 + k_b u_y^2 + k_t u_z^2)`` (= ``k theta^2 / 2`` for small angles);
  its exact moment on ``b`` is ``-2 R_a (s K u + u x K u)``, on ``a`` the opposite; dashpots act
  on the relative angular velocity, bending and torsion components about the parent axis. The
  kernels evaluate this in the world frame (``q_b conj(q_a)`` has the vector part ``R_a u``).

Three launch plans, same functions, same results up to rounding:
- fused (``step_filaments``, the CUDA default): one thread per element evaluates the element's two
  joints (each joint is computed identically by both of its elements' threads, so action =
  reaction bit for bit) and integrates: one launch per substep, no atomics;
- split (``joint_wrenches`` + ``integrate_filaments``, the CPU default): each joint is evaluated
  once into joint arrays, then every element gathers its two joints and integrates;
- walk (``walk_filaments``, the CPU default): one thread per filament walks root to tip, each joint
  evaluated once and handed from element to element in registers: one launch, no duplicated
  work, no joint arrays (on CPU, where Warp runs a launch's threads one after another, this is
  the cheapest; on a GPU it would leave most of the card idle).
Integration: the folded per-element terms (kernels_terms: gravity, air drag, the workpiece
contact, the pair list's rebuild rule; each off unless an evaluator folded itself into
``ElementTerms``) are evaluated, the forces accumulated in ``f``/``t`` by the evaluators are read
and zeroed (only if an evaluator adds into them: ``ElementTerms.accumulate``), the external tip loads (``tip_loads != 0``) added at each filament's tip end point; semi-implicit
Euler (= leapfrog), rotation in the body frame with the gyroscopic term and a first-order
quaternion update, renormalized. The world angular velocity is written with the old orientation,
which is exact: the increment rotates about the body angular velocity itself.
"""

import warp as wp

from brush_sim.dem import flags
from brush_sim.dem.kernels_terms import ElementTerms, advance_clock, after_update, element_terms, element_terms_plane

# Functions taking the arrays structs (RodArrays, BodyArrays, ControlArrays, ElementTerms: ~3.7 KB
# together) are inlined by force: an out-of-line call passes them by value, a copy per element.
# no fast-math: the compensated position update below must not be re-associated away
wp.set_module_options({"enable_backward": False, "optimization_level": 3, "fast_math": False})

__all__ = ["RodArrays", "BodyArrays", "ControlArrays", "JointArrays", "joint_wrench", "hub_quat",
           "wrap_angle", "step_filaments", "joint_wrenches", "integrate_filaments", "walk_filaments", "RodKernels",
           "ROD_KERNELS"]

FLAG_KINEMATIC = wp.constant(flags.KINEMATIC)  #: element moves rigidly with the hub (fixed root element)
FLAG_ROOT = wp.constant(flags.ROOT)  #: element index 0: its parent is the hub anchor
FLAG_TIP = wp.constant(flags.TIP)  #: last element of its filament: no child joint, gets the tip load

PI64 = wp.constant(wp.float64(3.141592653589793))
TWO_PI64 = wp.constant(wp.float64(6.283185307179586))


@wp.struct
class RodArrays:
    """The `Model` arrays the rod kernels read (see brush_sim.dem.model for units)."""

    element_filament: wp.array(dtype=wp.int32)
    element_flags: wp.array(dtype=wp.int32)
    element_inv_mass: wp.array(dtype=float)
    element_inertia: wp.array(dtype=wp.vec3)
    element_inv_inertia: wp.array(dtype=wp.vec3)
    element_half_length: wp.array(dtype=float)
    element_rest_x: wp.array(dtype=wp.vec3)
    element_rest_q: wp.array(dtype=wp.quat)
    filament_start: wp.array(dtype=wp.int32)
    filament_element_count: wp.array(dtype=wp.int32)
    filament_root: wp.array(dtype=wp.vec3)
    filament_root_q: wp.array(dtype=wp.quat)
    joint_stiffness: wp.array(dtype=wp.vec4)
    joint_damping: wp.array(dtype=wp.vec4)


@wp.struct
class BodyArrays:
    """One `State` buffer (x, x_residual, q, v, w, f, t, hub_angle)."""

    x: wp.array(dtype=wp.vec3)
    x_residual: wp.array(dtype=wp.vec3)
    q: wp.array(dtype=wp.quat)
    v: wp.array(dtype=wp.vec3)
    w: wp.array(dtype=wp.vec3)
    f: wp.array(dtype=wp.vec3)
    t: wp.array(dtype=wp.vec3)
    hub_angle: wp.array(dtype=wp.float64)


@wp.struct
class ControlArrays:
    """`Control` arrays; ``tip_loads`` = 0 when the control has no tip-load arrays."""

    hub_speed: wp.array(dtype=float)
    viscous_damping: wp.array(dtype=float)
    tip_loads: int
    tip_force: wp.array(dtype=wp.vec3)
    tip_torque: wp.array(dtype=wp.vec3)


@wp.struct
class JointArrays:
    """Per-joint results of the split plan: force and moment on the child, extra moment on the
    parent (shape (element_count,), joint i at the root end of element i)."""

    force: wp.array(dtype=wp.vec3)
    moment: wp.array(dtype=wp.vec3)
    parent_moment: wp.array(dtype=wp.vec3)


@wp.func
def hub_quat(angle: wp.float64):
    """Hub rotation about z by ``angle`` [rad] (trigonometry in float64)."""
    half = angle * wp.float64(0.5)
    return wp.quat(0.0, 0.0, wp.float32(wp.sin(half)), wp.float32(wp.cos(half)))


@wp.func
def hub_point(angle: wp.float64, p: wp.vec3):
    """Hub-frame point ``p`` [m] turned by ``angle`` about z, in float64."""
    c = wp.cos(angle)
    s = wp.sin(angle)
    px = wp.float64(p[0])
    py = wp.float64(p[1])
    return wp.vec3d(c * px - s * py, s * px + c * py, wp.float64(p[2]))


@wp.func
def to_vec3(p: wp.vec3d):
    return wp.vec3(wp.float32(p[0]), wp.float32(p[1]), wp.float32(p[2]))


@wp.func
def to_vec3d(p: wp.vec3):
    return wp.vec3d(wp.float64(p[0]), wp.float64(p[1]), wp.float64(p[2]))


@wp.func
def wrap_angle(a: wp.float64):
    if a > PI64:
        return a - TWO_PI64
    if a <= -PI64:
        return a + TWO_PI64
    return a


@wp.func
def body_z(q: wp.quat):
    """Body z axis of ``q`` in world coordinates (exactly unit length for any |q|, see
    `rot_matrix`)."""
    s = 2.0 / wp.dot(q, q)
    return wp.vec3(s * (q[0] * q[2] + q[3] * q[1]), s * (q[1] * q[2] - q[3] * q[0]),
                   1.0 - s * (q[0] * q[0] + q[1] * q[1]))


@wp.func
def rot_matrix(q: wp.quat):
    """Rotation matrix of ``q``, orthogonal for any |q|: float32 renormalization leaves |q| a
    few 1e-8 above 1 on average, and the unit-quaternion formula would then scale vectors by
    that much at every body <-> world transform (a spinning element gained 1 % of w in 40000
    steps)."""
    s = 2.0 / wp.dot(q, q)
    x = q[0]
    y = q[1]
    z = q[2]
    w = q[3]
    return wp.mat33(1.0 - s * (y * y + z * z), s * (x * y - w * z), s * (x * z + w * y),
                    s * (x * y + w * z), 1.0 - s * (x * x + z * z), s * (y * z - w * x),
                    s * (x * z - w * y), s * (y * z + w * x), 1.0 - s * (x * x + y * y))


@wp.func
def joint_core(d: wp.vec3, ea: wp.vec3, qa: wp.quat, va: wp.vec3, wa: wp.vec3, ha: float,
               eb: wp.vec3, qb: wp.quat, vb: wp.vec3, wb: wp.vec3, hb: float, k: wp.vec4,
               c: wp.vec4):
    """Force on ``b`` [N], moment on ``b`` [N m] (``a`` gets the opposite) and the extra moment on
    ``a`` from the axial/shear split [N m]. ``d = x_b - x_a`` [m] (the centers' offset, computed
    with the position residuals), ``ea``/``eb`` the element axes, ``k``/``c``: (axial, shear,
    bending, torsion). Everything in the world frame: the relative rotation ``q_b conj(q_a)``
    has the vector part ``R_a u``, and ``K = k_b 1 + (k_t - k_b) e_a e_a^T``."""
    ra = ea * ha
    rb = eb * (-hb)
    g = d + rb - ra
    u = (vb + wp.cross(wb, rb)) - (va + wp.cross(wa, ra))
    gax = wp.dot(g, ea)
    uax = wp.dot(u, ea)
    dk = k[0] - k[1]
    f = -(k[1] * g + (dk * gax) * ea) - (c[1] * u + ((c[0] - c[1]) * uax) * ea)
    ta = wp.cross(ea, g) * (-dk * gax)
    qr = qb * wp.quat_inverse(qa)
    s = qr[3]
    uv = wp.vec3(qr[0], qr[1], qr[2])
    if s < 0.0:
        s = -s
        uv = -uv
    ku = k[2] * uv + ((k[3] - k[2]) * wp.dot(uv, ea)) * ea
    wr = wb - wa
    cw = c[2] * wr + ((c[3] - c[2]) * wp.dot(wr, ea)) * ea
    return f, (ku * s + wp.cross(uv, ku)) * (-2.0) - cw, ta


@wp.func
def joint_wrench(d: wp.vec3, qa: wp.quat, va: wp.vec3, wa: wp.vec3, ha: float,
                 qb: wp.quat, vb: wp.vec3, wb: wp.vec3, hb: float, k: wp.vec4, c: wp.vec4):
    """`joint_core` computing both axes from the orientations."""
    return joint_core(d, body_z(qa), qa, va, wa, ha, body_z(qb), qb, vb, wb, hb, k, c)


@wp.func(inline=True)
def anchor_joint(rod: RodArrays, fil: int, theta: wp.float64, w_hub: wp.vec3, xb: wp.vec3,
                 rb: wp.vec3, eb: wp.vec3, qb: wp.quat, vb: wp.vec3, wb: wp.vec3, hb: float,
                 j: int):
    """Joint ``j`` between the hub anchor of filament ``fil`` and its root element ``b``
    (position ``xb - rb``, anchor in float64)."""
    xa = hub_point(theta, rod.filament_root[fil])
    d = to_vec3((to_vec3d(xb) - to_vec3d(rb)) - xa)
    qa = hub_quat(theta) * rod.filament_root_q[fil]
    return joint_core(d, body_z(qa), qa, wp.cross(w_hub, to_vec3(xa)), w_hub, 0.0,
                      eb, qb, vb, wb, hb, rod.joint_stiffness[j], rod.joint_damping[j])


@wp.func(inline=True)
def parent_joint(rod: RodArrays, s: BodyArrays, i: int, theta: wp.float64, w_hub: wp.vec3):
    """Wrench of joint ``i`` (element ``i`` and its parent: element i-1 or the hub anchor).

    The centers' offset uses ``x - x_residual`` of both sides (the anchor in float64), so joint
    gaps keep ~1e-15 m resolution even 0.1 m from the origin, where float32 x alone has ~1e-8 m
    (comparable to the gaps themselves, and a source of numerical heating)."""
    qa = wp.quat()
    va = wp.vec3()
    wa = wp.vec3()
    d = wp.vec3()
    ha = float(0.0)
    if (rod.element_flags[i] & FLAG_ROOT) != 0:
        fil = rod.element_filament[i]
        xa = hub_point(theta, rod.filament_root[fil])
        d = to_vec3((to_vec3d(s.x[i]) - to_vec3d(s.x_residual[i])) - xa)
        qa = hub_quat(theta) * rod.filament_root_q[fil]
        va = wp.cross(w_hub, to_vec3(xa))
        wa = w_hub
    else:
        d = (s.x[i] - s.x[i - 1]) - (s.x_residual[i] - s.x_residual[i - 1])
        qa = s.q[i - 1]
        va = s.v[i - 1]
        wa = s.w[i - 1]
        ha = rod.element_half_length[i - 1]
    return joint_wrench(d, qa, va, wa, ha, s.q[i], s.v[i], s.w[i], rod.element_half_length[i],
                        rod.joint_stiffness[i], rod.joint_damping[i])


@wp.func(inline=True)
def advance_hub(s: BodyArrays, c: ControlArrays, terms: ElementTerms, i: int, dt: float, out: BodyArrays):
    """New hub angle [rad] (thread 0 also stores it, and advances the folded terms' clock)."""
    theta_new = wrap_angle(s.hub_angle[0] + wp.float64(c.hub_speed[0]) * wp.float64(dt))
    if i == 0:
        out.hub_angle[0] = theta_new
        if terms.on != 0:
            advance_clock(terms)
    return theta_new


@wp.func(inline=True)
def integrate_element(rod: RodArrays, s: BodyArrays, c: ControlArrays, terms: ElementTerms, i: int, flags: int,
                      fi: wp.vec3, ti: wp.vec3, ef: wp.vec3, et: wp.vec3, xi: wp.vec3, ri: wp.vec3, qi: wp.quat,
                      rm: wp.mat33, vi: wp.vec3, wi: wp.vec3, dt: float, w_hub: wp.vec3, theta_new: wp.float64,
                      out: BodyArrays):
    """Semi-implicit Euler update of element ``i`` (its loaded x, x_residual, q, rotation matrix,
    v, w) under joint force ``fi`` [N] and torque ``ti`` [N m] (world), plus the folded terms'
    ``ef``/``et`` (kernels_terms, if ``terms.on``), the evaluators' accumulators (read and zeroed
    if ``terms.accumulate``) and the tip load; returns the new x and q (as stored)."""
    if terms.accumulate != 0:
        fe = s.f[i]
        te = s.t[i]
        s.f[i] = wp.vec3()
        s.t[i] = wp.vec3()
        if terms.on != 0:
            fe = ef + fe
            te = et + te
        fi = fi + fe
        ti = ti + te
    elif terms.on != 0:
        fi = fi + ef
        ti = ti + et
    if c.tip_loads != 0:
        if (flags & FLAG_TIP) != 0:
            fil = rod.element_filament[i]
            ft = c.tip_force[fil]
            ei = wp.vec3(rm[0, 2], rm[1, 2], rm[2, 2])
            fi = fi + ft
            ti = ti + c.tip_torque[fil] + wp.cross(ei * rod.element_half_length[i], ft)
    vn = vi + fi * (dt * rod.element_inv_mass[i])
    rt = wp.transpose(rm)
    wb = rt * wi
    wb = wb + wp.cw_mul(rt * ti - wp.cross(wb, wp.cw_mul(rod.element_inertia[i], wb)),
                        rod.element_inv_inertia[i]) * dt
    cv = c.viscous_damping[0]
    if cv > 0.0:
        # settling aid: damp the motion relative to the rigid hub rotation (exact decay)
        decay = wp.exp(-cv * dt)
        v_rigid = wp.cross(w_hub, xi)
        vn = v_rigid + (vn - v_rigid) * decay
        wh = rt * w_hub
        wb = wh + (wb - wh) * decay
    # compensated (Kahan) position update: x_residual is the rounding excess of float32 x (the
    # position is x - x_residual), so rounding does not random-walk energy into the stiff modes
    dx = vn * dt - ri
    xn = xi + dx
    out.x_residual[i] = (xn - xi) - dx
    out.x[i] = xn
    out.v[i] = vn
    half = wb * (0.5 * dt)
    qn = qi * wp.quat(half[0], half[1], half[2], 1.0)
    qn = qn * (1.0 / wp.sqrt(wp.dot(qn, qn)))
    out.q[i] = qn
    out.w[i] = rm * wb
    return xn, qn


@wp.func(inline=True)
def integrate_loaded(rod: RodArrays, s: BodyArrays, c: ControlArrays, terms: ElementTerms, i: int, flags: int,
                     fi: wp.vec3, ti: wp.vec3, ef: wp.vec3, et: wp.vec3, dt: float, w_hub: wp.vec3,
                     theta_new: wp.float64, out: BodyArrays):
    """`integrate_element` loading element ``i`` itself."""
    qi = s.q[i]
    return integrate_element(rod, s, c, terms, i, flags, fi, ti, ef, et, s.x[i], s.x_residual[i], qi,
                             rot_matrix(qi), s.v[i], s.w[i], dt, w_hub, theta_new, out)


@wp.func(inline=True)
def kinematic_element(rod: RodArrays, s: BodyArrays, terms: ElementTerms, i: int, theta_new: wp.float64,
                      w_hub: wp.vec3, out: BodyArrays):
    """Fixed root element: rigid with the hub at the new angle (the folded terms' force is dropped
    like the accumulators'); returns the new x and q."""
    if terms.accumulate != 0:
        s.f[i] = wp.vec3()
        s.t[i] = wp.vec3()
    xk64 = hub_point(theta_new, rod.element_rest_x[i])
    xk = to_vec3(xk64)
    qk = hub_quat(theta_new) * rod.element_rest_q[i]
    out.x[i] = xk
    out.x_residual[i] = to_vec3(to_vec3d(xk) - xk64)
    out.q[i] = qk
    out.v[i] = wp.cross(w_hub, xk)
    out.w[i] = w_hub
    return xk, qk


@wp.kernel
def joint_wrenches(rod: RodArrays, s: BodyArrays, c: ControlArrays, joints: JointArrays):
    """Split plan, pass 1: joint ``i`` (element ``i`` and its parent) into ``joints``."""
    i = wp.tid()
    w_hub = wp.vec3(0.0, 0.0, c.hub_speed[0])
    fb, mb, ta = parent_joint(rod, s, i, s.hub_angle[0], w_hub)
    joints.force[i] = fb
    joints.moment[i] = mb
    joints.parent_moment[i] = ta


_KERNEL_OPTIONS = {"enable_backward": False, "optimization_level": 3, "fast_math": False}


@wp.func(inline=True)
def no_terms(terms: ElementTerms, i: int, is_tip: bool, fil: int, h: float, x: wp.vec3, q: wp.quat, v: wp.vec3,
             w: wp.vec3, dt: float):
    """The term function of the variant without folded terms (compiled away)."""
    return wp.vec3(0.0), wp.vec3(0.0)


@wp.func(inline=True)
def no_check(terms: ElementTerms, i: int, h: float, theta_new: wp.float64, x_new: wp.vec3, q_new: wp.quat):
    """The after-update hook of the variant without folded terms (compiled away)."""
    return


class RodKernels:
    """The three rod kernels taking ``ElementTerms``, built around one term function and one
    after-update hook (kernels_terms): ``step`` (fused plan), ``integrate`` (split plan, pass 2),
    ``walk``."""

    def __init__(self, terms_func, check_func, suffix: str):
        self.suffix = suffix

        @wp.kernel(name="step_filaments" + suffix, module="unique", module_options=_KERNEL_OPTIONS)
        def step_filaments(rod: RodArrays, s: BodyArrays, c: ControlArrays, terms: ElementTerms, dt: float,
                           out: BodyArrays):
            """Fused plan: both joints of element ``i`` + integration, one thread per element."""
            i = wp.tid()
            theta = s.hub_angle[0]
            theta_new = advance_hub(s, c, terms, i, dt, out)
            w_hub = wp.vec3(0.0, 0.0, c.hub_speed[0])
            flags = rod.element_flags[i]
            ef = wp.vec3(0.0)
            et = wp.vec3(0.0)
            if terms.on != 0:  # also for fixed elements: their workpiece contact feeds the sensors
                ef, et = wp.static(terms_func)(terms, i, (flags & FLAG_TIP) != 0, rod.element_filament[i],
                                               rod.element_half_length[i], s.x[i], s.q[i], s.v[i], s.w[i], dt)
            if (flags & FLAG_KINEMATIC) != 0:
                xk, qk = kinematic_element(rod, s, terms, i, theta_new, w_hub, out)
                if terms.on != 0:
                    wp.static(check_func)(terms, i, rod.element_half_length[i], theta_new, xk, qk)
                return
            fb, mb, ta_root = parent_joint(rod, s, i, theta, w_hub)
            hi = rod.element_half_length[i]
            ei = body_z(s.q[i])
            fi = fb
            ti = mb + wp.cross(ei * (-hi), fb)
            if (flags & FLAG_TIP) == 0:
                fc, mc, ta = parent_joint(rod, s, i + 1, theta, w_hub)
                fi = fi - fc
                ti = ti - mc + ta - wp.cross(ei * hi, fc)
            xn, qn = integrate_loaded(rod, s, c, terms, i, flags, fi, ti, ef, et, dt, w_hub, theta_new, out)
            if terms.on != 0:
                wp.static(check_func)(terms, i, rod.element_half_length[i], theta_new, xn, qn)

        @wp.kernel(name="integrate_filaments" + suffix, module="unique", module_options=_KERNEL_OPTIONS)
        def integrate_filaments(rod: RodArrays, s: BodyArrays, c: ControlArrays, terms: ElementTerms,
                                joints: JointArrays, dt: float, out: BodyArrays):
            """Split plan, pass 2: gather joints ``i`` and ``i + 1`` and integrate element ``i``."""
            i = wp.tid()
            theta_new = advance_hub(s, c, terms, i, dt, out)
            w_hub = wp.vec3(0.0, 0.0, c.hub_speed[0])
            flags = rod.element_flags[i]
            ef = wp.vec3(0.0)
            et = wp.vec3(0.0)
            if terms.on != 0:
                ef, et = wp.static(terms_func)(terms, i, (flags & FLAG_TIP) != 0, rod.element_filament[i],
                                               rod.element_half_length[i], s.x[i], s.q[i], s.v[i], s.w[i], dt)
            if (flags & FLAG_KINEMATIC) != 0:
                xk, qk = kinematic_element(rod, s, terms, i, theta_new, w_hub, out)
                if terms.on != 0:
                    wp.static(check_func)(terms, i, rod.element_half_length[i], theta_new, xk, qk)
                return
            hi = rod.element_half_length[i]
            ei = body_z(s.q[i])
            fb = joints.force[i]
            fi = fb
            ti = joints.moment[i] + wp.cross(ei * (-hi), fb)
            if (flags & FLAG_TIP) == 0:
                fc = joints.force[i + 1]
                fi = fi - fc
                ti = ti - joints.moment[i + 1] + joints.parent_moment[i + 1] - wp.cross(ei * hi, fc)
            xn, qn = integrate_loaded(rod, s, c, terms, i, flags, fi, ti, ef, et, dt, w_hub, theta_new, out)
            if terms.on != 0:
                wp.static(check_func)(terms, i, rod.element_half_length[i], theta_new, xn, qn)

        @wp.kernel(name="walk_filaments" + suffix, module="unique", module_options=_KERNEL_OPTIONS)
        def walk_filaments(rod: RodArrays, s: BodyArrays, c: ControlArrays, terms: ElementTerms, dt: float,
                           out: BodyArrays):
            """Walk plan: one thread per filament, root to tip; each element is loaded once, each joint
            evaluated once, both handed on in registers."""
            fil = wp.tid()
            theta = s.hub_angle[0]
            theta_new = advance_hub(s, c, terms, fil, dt, out)
            w_hub = wp.vec3(0.0, 0.0, c.hub_speed[0])
            start = rod.filament_start[fil]
            n = rod.filament_element_count[fil]
            # current element
            x = s.x[start]
            r = s.x_residual[start]
            q = s.q[start]
            v = s.v[start]
            w = s.w[start]
            rm = rot_matrix(q)
            e = wp.vec3(rm[0, 2], rm[1, 2], rm[2, 2])  # = body_z(q), same expressions
            h = rod.element_half_length[start]
            fb, mb, ta_root = anchor_joint(rod, fil, theta, w_hub, x, r, e, q, v, w, h, start)
            for k in range(n):
                i = start + k
                fc = wp.vec3()
                mc = wp.vec3()
                tc = wp.vec3()
                x2 = x
                r2 = r
                q2 = q
                v2 = v
                w2 = w
                rm2 = rm
                e2 = e
                h2 = h
                if k + 1 < n:
                    j = i + 1
                    x2 = s.x[j]
                    r2 = s.x_residual[j]
                    q2 = s.q[j]
                    v2 = s.v[j]
                    w2 = s.w[j]
                    rm2 = rot_matrix(q2)
                    e2 = wp.vec3(rm2[0, 2], rm2[1, 2], rm2[2, 2])
                    h2 = rod.element_half_length[j]
                    fc, mc, tc = joint_core((x2 - x) - (r2 - r), e, q, v, w, h, e2, q2, v2, w2, h2,
                                            rod.joint_stiffness[j], rod.joint_damping[j])
                flags = rod.element_flags[i]
                ef = wp.vec3(0.0)
                et = wp.vec3(0.0)
                if terms.on != 0:
                    ef, et = wp.static(terms_func)(terms, i, (flags & FLAG_TIP) != 0, fil, h, x, q, v, w, dt)
                xn = x
                qn = q
                if (flags & FLAG_KINEMATIC) != 0:
                    xn, qn = kinematic_element(rod, s, terms, i, theta_new, w_hub, out)
                else:
                    fi = fb - fc
                    ti = mb + wp.cross(e * (-h), fb) - mc + tc - wp.cross(e * h, fc)
                    xn, qn = integrate_element(rod, s, c, terms, i, flags, fi, ti, ef, et, x, r, q, rm, v, w, dt,
                                               w_hub, theta_new, out)
                if terms.on != 0:
                    wp.static(check_func)(terms, i, h, theta_new, xn, qn)
                fb = fc
                mb = mc
                x = x2
                r = r2
                q = q2
                v = v2
                w = w2
                rm = rm2
                e = e2
                h = h2

        self.step = step_filaments
        self.integrate = integrate_filaments
        self.walk = walk_filaments


#: the rod kernels by what is folded into them: "none" (no folded term: mechanics alone, the separate
#: sequence; the kernels as they were before the terms), "plane" (the terms with a plate or no
#: workpiece) and "mesh" (height field or STL: the mesh query's registers, in that variant only).
#: Each compiles on its first launch (a module of its own).
ROD_KERNELS = {"none": RodKernels(no_terms, no_check, ""),
               "plane": RodKernels(element_terms_plane, after_update, "_plane"),
               "mesh": RodKernels(element_terms, after_update, "_mesh")}
step_filaments = ROD_KERNELS["none"].step
integrate_filaments = ROD_KERNELS["none"].integrate
walk_filaments = ROD_KERNELS["none"].walk
