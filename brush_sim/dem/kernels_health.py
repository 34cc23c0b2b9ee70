"""Warp reductions of the runtime health guard (brush_sim.dem.health), one launch per chunk.

``health_kernel`` runs one thread per element over the current `State` and reduces into
``acc`` (float32, ``ACC_COUNT`` slots, zeroed by the host before the launch):

- ``ACC_NONFINITE``: elements with a NaN/inf in x, q, v or w (count);
- ``ACC_SPEED``: max |v - omega z x x| [m/s], the element speed relative to the rigid hub rotation;
- ``ACC_STRESS``: max |sigma_axial| + sigma_bending [Pa] at the element's root joint (outer fibre);
- ``ACC_KINETIC``: sum of the kinetic energy relative to the rigid rotation [J] (free elements);
- ``ACC_ELASTIC``: sum of the joint potentials [J], exactly those of kernels_rod
  (``k_sh |g|^2 / 2 + (k_ax - k_sh)(g.e_a)^2 / 2 + 2 (k_b u_x^2 + k_b u_y^2 + k_t u_z^2)``, as
  brush_sim.dem.solver.mechanical_energy computes them on the host);
- ``ACC_AXIAL`` and ``ACC_BENDING``: max |sigma_axial| and max sigma_bending [Pa] on their own;
- ``ACC_CENTRIFUGAL``: sum of ``m omega^2 (r_perp^2 - r_rest^2) / 2`` [J] (free elements; r_rest
  from the rest pose, so that no large sums cancel), so that kinetic + elastic - centrifugal is
  the energy in the rotating hub frame (the Jacobi integral, conserved in free rotation at a
  constant spindle speed) relative to the rest pose.

Per element it also writes ``speed`` and ``stress`` so that the host can name the element (and
filament) behind a maximum, read only when a bound is crossed. Stresses come from the joint
forces: axial ``N = k_ax (g . e_a)`` over ``A = pi r^2``, bending ``M = k_b theta`` (``theta =
2 asin |u_xy|``, the relative rotation about the bending axes) over ``W = pi r^3 / 4``.
"""

import warp as wp

wp.set_module_options({"enable_backward": False})

__all__ = ["health_kernel", "ACC_COUNT", "ACC_NONFINITE", "ACC_SPEED", "ACC_STRESS", "ACC_KINETIC",
           "ACC_ELASTIC", "ACC_AXIAL", "ACC_BENDING", "ACC_CENTRIFUGAL"]

ACC_NONFINITE = wp.constant(0)
ACC_SPEED = wp.constant(1)
ACC_STRESS = wp.constant(2)
ACC_KINETIC = wp.constant(3)
ACC_ELASTIC = wp.constant(4)
ACC_AXIAL = wp.constant(5)
ACC_BENDING = wp.constant(6)
ACC_CENTRIFUGAL = wp.constant(7)
ACC_COUNT = 8


@wp.func
def _finite3(a: wp.vec3) -> bool:
    return wp.isfinite(a[0]) and wp.isfinite(a[1]) and wp.isfinite(a[2])


@wp.kernel
def health_kernel(x: wp.array(dtype=wp.vec3), q: wp.array(dtype=wp.quat), v: wp.array(dtype=wp.vec3),
                  w: wp.array(dtype=wp.vec3), hub_angle: wp.array(dtype=wp.float64),
                  hub_speed: wp.array(dtype=wp.float32), element_mass: wp.array(dtype=float),
                  element_inertia: wp.array(dtype=wp.vec3), element_radius: wp.array(dtype=float),
                  element_half_length: wp.array(dtype=float), element_kinematic: wp.array(dtype=wp.int32),
                  element_index: wp.array(dtype=wp.int32), element_filament: wp.array(dtype=wp.int32),
                  filament_root: wp.array(dtype=wp.vec3), filament_root_q: wp.array(dtype=wp.quat),
                  joint_stiffness: wp.array(dtype=wp.vec4), element_rest_x: wp.array(dtype=wp.vec3),
                  acc: wp.array(dtype=float), speed: wp.array(dtype=float), stress: wp.array(dtype=float)):
    i = wp.tid()
    xi = x[i]
    qi = q[i]
    vi = v[i]
    wi = w[i]
    ok = _finite3(xi) and _finite3(vi) and _finite3(wi)
    ok = ok and wp.isfinite(qi[0]) and wp.isfinite(qi[1]) and wp.isfinite(qi[2]) and wp.isfinite(qi[3])
    if not ok:
        wp.atomic_add(acc, ACC_NONFINITE, 1.0)
        speed[i] = 0.0
        stress[i] = 0.0
        return
    if element_kinematic[i] != 0:  # moves with the hub, carries no joint load of its own
        speed[i] = 0.0
        stress[i] = 0.0
        return
    om = wp.vec3(0.0, 0.0, float(hub_speed[0]))
    v_rel = vi - wp.cross(om, xi)
    s = wp.length(v_rel)
    speed[i] = s
    wp.atomic_max(acc, ACC_SPEED, s)
    m = element_mass[i]
    wb = wp.quat_rotate_inv(qi, wi - om)
    inertia = element_inertia[i]
    ke = 0.5 * m * wp.dot(v_rel, v_rel) + 0.5 * (inertia[0] * wb[0] * wb[0] + inertia[1] * wb[1] * wb[1]
                                                 + inertia[2] * wb[2] * wb[2])
    wp.atomic_add(acc, ACC_KINETIC, ke)
    x0 = element_rest_x[i]
    dr2 = (xi[0] * xi[0] + xi[1] * xi[1]) - (x0[0] * x0[0] + x0[1] * x0[1])
    wp.atomic_add(acc, ACC_CENTRIFUGAL, 0.5 * m * om[2] * om[2] * dr2)
    # the joint at this element's root end: parent element (or the clamp anchor turned by the hub)
    z = wp.vec3(0.0, 0.0, 1.0)
    xa = wp.vec3(0.0)
    qa = wp.quat_identity()
    ha = float(0.0)
    if element_index[i] == 0:
        qh = wp.quat_from_axis_angle(z, float(hub_angle[0]))
        f = element_filament[i]
        xa = wp.quat_rotate(qh, filament_root[f])
        qa = qh * filament_root_q[f]
    else:
        xa = x[i - 1]
        qa = q[i - 1]
        ha = element_half_length[i - 1]
    ea = wp.quat_rotate(qa, z)
    eb = wp.quat_rotate(qi, z)
    g = (xi - eb * element_half_length[i]) - (xa + ea * ha)
    k = joint_stiffness[i]
    gax = wp.dot(g, ea)
    qr = wp.quat_inverse(qa) * qi
    if qr[3] < 0.0:
        qr = wp.quat(-qr[0], -qr[1], -qr[2], -qr[3])
    e_el = 0.5 * k[1] * wp.dot(g, g) + 0.5 * (k[0] - k[1]) * gax * gax
    e_el = e_el + 2.0 * (k[2] * (qr[0] * qr[0] + qr[1] * qr[1]) + k[3] * qr[2] * qr[2])
    wp.atomic_add(acc, ACC_ELASTIC, e_el)
    r = element_radius[i]
    sig_a = wp.abs(k[0] * gax) / (wp.pi * r * r)
    ub = wp.min(wp.sqrt(qr[0] * qr[0] + qr[1] * qr[1]), 1.0)
    sig_b = k[2] * 2.0 * wp.asin(ub) / (0.25 * wp.pi * r * r * r)
    sig = sig_a + sig_b
    stress[i] = sig
    wp.atomic_max(acc, ACC_STRESS, sig)
    wp.atomic_max(acc, ACC_AXIAL, sig_a)
    wp.atomic_max(acc, ACC_BENDING, sig_b)
