"""Warp kernels of the filament chain: joint wrenches fused with the symplectic integration.

Joint (PHYSICS.md section 2) between a parent ``a`` (the previous element, or the hub anchor)
and a child ``b`` at their common end point. With ``e`` the parent axis, lever arms
``r_a = +h_a e_a`` and ``r_b = -h_b e_b``, gap ``g = (x_b + r_b) - (x_a + r_a)``:
- axial + shear: ``F_b = -(k_sh g + (k_ax - k_sh)(g.e) e)`` (plus the same form in the relative
  velocity of the two end points with the dashpots), ``F_a = -F_b``. The potential
  ``U = k_sh |g|^2 / 2 + (k_ax - k_sh)(g.e)^2 / 2`` also turns ``e`` and so the parent gets
  ``-(k_ax - k_sh)(g.e)(e x g)``: this keeps forces exactly conservative and angular momentum exact;
- bending + torsion: ``q_r = conj(q_a) q_b = (s, u)`` (``s >= 0``), potential
  ``U = 2 (k_b u_x^2 + k_b u_y^2 + k_t u_z^2)`` (= ``k theta^2 / 2`` for small angles); its exact
  moment on ``b`` is ``-2 R_a (s K u + u x K u)``, on ``a`` the opposite; dashpots act on the
  relative angular velocity in the parent frame.

The step kernel runs one thread per element: it evaluates the element's two joints (each joint
is computed identically by both of its elements' threads, so action = reaction bit for bit),
adds the forces accumulated in ``f``/``t`` by the evaluators, zeroes them, and integrates
(semi-implicit Euler = leapfrog; rotation in the body frame with the gyroscopic term, first-order
quaternion update, renormalized). External tip loads (``tip_loads != 0``) are added at each
filament's tip end point in the same kernel. One launch per substep, no atomics.
"""

import warp as wp

__all__ = ["joint_wrench", "hub_quat", "wrap_angle", "step_filaments"]

PI64 = wp.constant(wp.float64(3.141592653589793))
TWO_PI64 = wp.constant(wp.float64(6.283185307179586))


@wp.func
def hub_quat(angle: wp.float64):
    """Hub rotation about z by ``angle`` [rad]."""
    half = wp.float32(angle) * 0.5
    return wp.quat(0.0, 0.0, wp.sin(half), wp.cos(half))


@wp.func
def wrap_angle(a: wp.float64):
    if a > PI64:
        return a - TWO_PI64
    if a <= -PI64:
        return a + TWO_PI64
    return a


@wp.func
def joint_wrench(xa: wp.vec3, qa: wp.quat, va: wp.vec3, wa: wp.vec3, ha: float,
                 xb: wp.vec3, qb: wp.quat, vb: wp.vec3, wb: wp.vec3, hb: float,
                 k: wp.vec4, c: wp.vec4):
    """Force on ``b`` [N], moment on ``b`` [N m] (``a`` gets the opposite) and the extra moment on
    ``a`` from the axial/shear split [N m]. ``k``/``c``: (axial, shear, bending, torsion)."""
    ea = wp.quat_rotate(qa, wp.vec3(0.0, 0.0, 1.0))
    eb = wp.quat_rotate(qb, wp.vec3(0.0, 0.0, 1.0))
    ra = ea * ha
    rb = eb * (-hb)
    g = (xb + rb) - (xa + ra)
    u = (vb + wp.cross(wb, rb)) - (va + wp.cross(wa, ra))
    gax = wp.dot(g, ea)
    uax = wp.dot(u, ea)
    dk = k[0] - k[1]
    f = -(k[1] * g + (dk * gax) * ea) - (c[1] * u + ((c[0] - c[1]) * uax) * ea)
    ta = wp.cross(ea, g) * (-dk * gax)
    qr = wp.quat_inverse(qa) * qb
    s = qr[3]
    uv = wp.vec3(qr[0], qr[1], qr[2])
    if s < 0.0:
        s = -s
        uv = -uv
    ku = wp.vec3(k[2] * uv[0], k[2] * uv[1], k[3] * uv[2])
    wr = wp.quat_rotate_inv(qa, wb - wa)
    cw = wp.vec3(c[2] * wr[0], c[2] * wr[1], c[3] * wr[2])
    m_loc = (ku * s + wp.cross(uv, ku)) * (-2.0) - cw
    return f, wp.quat_rotate(qa, m_loc), ta


@wp.kernel
def step_filaments(
    element_filament: wp.array(dtype=wp.int32),
    element_index: wp.array(dtype=wp.int32),
    element_mass: wp.array(dtype=float),
    element_inertia: wp.array(dtype=wp.vec3),
    element_half_length: wp.array(dtype=float),
    element_kinematic: wp.array(dtype=wp.int32),
    element_rest_x: wp.array(dtype=wp.vec3),
    element_rest_q: wp.array(dtype=wp.quat),
    filament_element_count: wp.array(dtype=wp.int32),
    filament_root: wp.array(dtype=wp.vec3),
    filament_root_q: wp.array(dtype=wp.quat),
    joint_stiffness: wp.array(dtype=wp.vec4),
    joint_damping: wp.array(dtype=wp.vec4),
    x: wp.array(dtype=wp.vec3),
    q: wp.array(dtype=wp.quat),
    v: wp.array(dtype=wp.vec3),
    w: wp.array(dtype=wp.vec3),
    f: wp.array(dtype=wp.vec3),
    t: wp.array(dtype=wp.vec3),
    hub_angle: wp.array(dtype=wp.float64),
    hub_speed: wp.array(dtype=float),
    viscous_damping: wp.array(dtype=float),
    tip_loads: int,
    tip_force: wp.array(dtype=wp.vec3),
    tip_torque: wp.array(dtype=wp.vec3),
    dt: float,
    x_out: wp.array(dtype=wp.vec3),
    q_out: wp.array(dtype=wp.quat),
    v_out: wp.array(dtype=wp.vec3),
    w_out: wp.array(dtype=wp.vec3),
    hub_angle_out: wp.array(dtype=wp.float64),
):
    i = wp.tid()
    omega = hub_speed[0]
    theta = hub_angle[0]
    theta_new = wrap_angle(theta + wp.float64(omega) * wp.float64(dt))
    if i == 0:
        hub_angle_out[0] = theta_new
    w_hub = wp.vec3(0.0, 0.0, omega)
    fi = f[i]
    ti = t[i]
    f[i] = wp.vec3()
    t[i] = wp.vec3()

    if element_kinematic[i] != 0:
        qh = hub_quat(theta_new)
        xk = wp.quat_rotate(qh, element_rest_x[i])
        x_out[i] = xk
        q_out[i] = qh * element_rest_q[i]
        v_out[i] = wp.cross(w_hub, xk)
        w_out[i] = w_hub
        return

    fil = element_filament[i]
    idx = element_index[i]
    xi = x[i]
    qi = q[i]
    vi = v[i]
    wi = w[i]
    hi = element_half_length[i]

    # joint to the parent: previous element or the hub anchor
    xa = wp.vec3()
    qa = wp.quat()
    va = wp.vec3()
    wa = wp.vec3()
    ha = float(0.0)
    if idx == 0:
        qh0 = hub_quat(theta)
        xa = wp.quat_rotate(qh0, filament_root[fil])
        qa = qh0 * filament_root_q[fil]
        va = wp.cross(w_hub, xa)
        wa = w_hub
    else:
        xa = x[i - 1]
        qa = q[i - 1]
        va = v[i - 1]
        wa = w[i - 1]
        ha = element_half_length[i - 1]
    fb, mb, ta_unused = joint_wrench(xa, qa, va, wa, ha, xi, qi, vi, wi, hi,
                                     joint_stiffness[i], joint_damping[i])
    ei = wp.quat_rotate(qi, wp.vec3(0.0, 0.0, 1.0))
    fi = fi + fb
    ti = ti + mb + wp.cross(ei * (-hi), fb)

    # joint to the child, or the external tip load
    if idx + 1 < filament_element_count[fil]:
        j = i + 1
        fc, mc, ta = joint_wrench(xi, qi, vi, wi, hi, x[j], q[j], v[j], w[j], element_half_length[j],
                                  joint_stiffness[j], joint_damping[j])
        fi = fi - fc
        ti = ti - mc + ta - wp.cross(ei * hi, fc)
    elif tip_loads != 0:
        ft = tip_force[fil]
        fi = fi + ft
        ti = ti + tip_torque[fil] + wp.cross(ei * hi, ft)

    # symplectic Euler: kick, settle damping relative to the rigid hub motion, drift
    decay = wp.exp(-viscous_damping[0] * dt)
    vn = vi + fi * (dt / element_mass[i])
    v_rigid = wp.cross(w_hub, xi)
    vn = v_rigid + (vn - v_rigid) * decay
    x_out[i] = xi + vn * dt
    v_out[i] = vn

    inertia = element_inertia[i]
    wb = wp.quat_rotate_inv(qi, wi)
    tb = wp.quat_rotate_inv(qi, ti)
    lb = wp.cw_mul(inertia, wb)
    wb = wb + wp.cw_div(tb - wp.cross(wb, lb), inertia) * dt
    wh = wp.quat_rotate_inv(qi, w_hub)
    wb = wh + (wb - wh) * decay
    half = wb * (0.5 * dt)
    qn = wp.normalize(qi * wp.quat(half[0], half[1], half[2], 1.0))
    q_out[i] = qn
    w_out[i] = wp.quat_rotate(qn, wb)
