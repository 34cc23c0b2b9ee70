"""Warp functions and kernels for contacts (docs/physics.md section 3).

Conventions (all SI):
- An element is a capsule: segment ``x +- h * (q * z)`` of half length ``h`` [m], radius ``r`` [m].
- ``n`` is the unit contact normal pointing from the partner (workpiece or element ``j``) towards
  element ``i``; the force on ``i`` is ``F_n * n + F_t`` and the partner gets the opposite.
- Overlap ``delta`` [m] > 0 in contact; relative velocity ``v_rel = v_i(c) - v_j(c)`` [m/s] at the
  contact point ``c``; approach rate ``d(delta)/dt = -dot(v_rel, n)``.
- Laws: ``LAW_HYSTERETIC`` (Walton-Braun normal, linear spring Coulomb limit tangential: seed 1) and
  ``LAW_SPRING_DASHPOT`` (seed 2 eq. 5-6). History per contact: ``delta0`` [m] (hysteretic) and the
  tangential spring ``xi`` [m] (only allocated when friction is on).

Here: laws, segment geometry, the neighbour list and the element-element kernel; the workpiece
kernels are in :mod:`brush_sim.dem.kernels_workpiece`, the sensor bookkeeping in
:mod:`brush_sim.dem.kernels_sensor`.
"""

import warp as wp

from brush_sim.dem.kernels_fpairs import filament_pair_onset
from brush_sim.dem.kernels_sensor import (
    C_EE_CONTACTS, C_FPAIR_FULL, C_LIST_LATE, C_NBR_OVERFLOW, C_ONSETS, C_ONSETS_ELEMENT, C_ONSETS_GAP, C_ONSETS_TOUCH, C_REBUILDS,
    C_SLOT_OVERFLOW, SensorArrays,
    deposit_nearest,
)

__all__ = [
    "LAW_HYSTERETIC",
    "LAW_SPRING_DASHPOT",
    "GEOM_CAPSULE",
    "GEOM_SPHERE",
    "normal_force",
    "tangential_force",
    "tangential_stiffness",
    "contact_law",
    "element_pair_force",
    "workpiece_force",
    "closest_segment_segment",
    "closest_point_segment",
    "element_axis",
]

LAW_HYSTERETIC = wp.constant(0)
LAW_SPRING_DASHPOT = wp.constant(1)
GEOM_CAPSULE = wp.constant(0)
GEOM_SPHERE = wp.constant(1)


@wp.func
def element_axis(q: wp.quat):
    """Unit element axis (body z) in world coordinates."""
    return wp.quat_rotate(q, wp.vec3(0.0, 0.0, 1.0))


@wp.func
def normal_force(law: int, delta: float, delta_rate: float, delta0: float,
                 k_load: float, k_unload: float, c_n: float):
    """Normal force magnitude [N] (>= 0) and the updated hysteresis offset ``delta0`` [m].

    Hysteretic (Walton-Braun): ``F = min(K_L delta, K_U (delta - delta0))``, ``delta0`` follows the
    loading line so unloading/reloading runs along ``K_U`` through the largest load reached.
    Spring-dashpot: ``F = k_n delta + c_n d(delta)/dt``; ``delta0`` unused.
    """
    if law == LAW_SPRING_DASHPOT:
        return wp.max(k_load * delta + c_n * delta_rate, 0.0), delta0
    f_load = k_load * delta
    f_unl = k_unload * (delta - delta0)
    if f_unl >= f_load:
        return f_load, delta * (1.0 - k_load / k_unload)
    return wp.max(f_unl, 0.0), delta0


@wp.func
def tangential_stiffness(law: int, delta: float, f_n: float, k_load: float, k_unload: float, t_ratio: float) -> float:
    """Tangential spring stiffness K_t [N/m] = r_t x the normal stiffness of the branch the contact is on.

    Hysteretic law: ``r_t K_L`` while loading, ``r_t K_U`` on the unloading/reloading line (the
    flattened contact is stiffer, and at low restitution its normal force comes in short stiff
    pulses that a ``r_t K_L`` spring cannot follow: F_t/F_n fell to 0.078 at e = 0.05 in sliding,
    docs/contacts.md). Spring-dashpot: ``r_t k_n``.
    """
    if law == LAW_HYSTERETIC:
        if f_n < k_load * delta:
            return t_ratio * k_unload
    return t_ratio * k_load




@wp.func
def tangential_force(xi: wp.vec3, n: wp.vec3, v_rel: wp.vec3, dt: float, k_t: float, c_t: float,
                     mu: float, f_n: float):
    """Tangential force [N], new spring ``xi`` [m] and the slipped length of this step [m].

    ``xi`` is turned into the current tangent plane (magnitude kept), advanced by ``v_t dt``;
    ``F_t = -k_t xi - c_t v_t``; above ``mu F_n`` the contact slides, ``F_t`` is cut to the limit and
    ``xi`` is reset to ``-F_t / k_t``; the change of ``xi`` is the slipped length.
    """
    v_t = v_rel - wp.dot(v_rel, n) * n
    mag = wp.length(xi)
    xi_p = xi - wp.dot(xi, n) * n
    mp = wp.length(xi_p)
    if mp > 0.0:
        xi_p = xi_p * (mag / mp)
    xi_p = xi_p + v_t * dt
    f_t = -k_t * xi_p - c_t * v_t
    f_lim = mu * f_n
    ft_mag = wp.length(f_t)
    if ft_mag > f_lim:
        if ft_mag > 0.0:
            f_t = f_t * (f_lim / ft_mag)
        else:
            f_t = wp.vec3(0.0)
        xi_new = -f_t / k_t
        return f_t, xi_new, wp.length(xi_p - xi_new)
    return f_t, xi_p, 0.0


@wp.func
def closest_point_segment(a: wp.vec3, b: wp.vec3, p: wp.vec3):
    """Parameter ``t`` in [0, 1] of the point of segment ``a``-``b`` closest to ``p``."""
    ab = b - a
    den = wp.dot(ab, ab)
    if den <= 0.0:
        return 0.0
    return wp.clamp(wp.dot(p - a, ab) / den, 0.0, 1.0)


@wp.func
def closest_segment_segment(p1: wp.vec3, q1: wp.vec3, p2: wp.vec3, q2: wp.vec3):
    """Parameters ``(s, t)`` of the closest points ``p1 + s (q1 - p1)``, ``p2 + t (q2 - p2)``.

    Standard clamped solution; for (nearly) parallel segments the middle of the overlap of their
    projections is used, so a side-by-side line contact acts at its centre, not at an end.
    """
    d1 = q1 - p1
    d2 = q2 - p2
    r = p1 - p2
    a = wp.dot(d1, d1)
    e = wp.dot(d2, d2)
    f = wp.dot(d2, r)
    s = float(0.0)
    t = float(0.0)
    if a <= 1.0e-20 and e <= 1.0e-20:
        return s, t
    if a <= 1.0e-20:
        return 0.0, wp.clamp(f / e, 0.0, 1.0)
    c = wp.dot(d1, r)
    if e <= 1.0e-20:
        return wp.clamp(-c / a, 0.0, 1.0), 0.0
    b = wp.dot(d1, d2)
    denom = a * e - b * b
    if denom > 1.0e-6 * a * e:
        s = wp.clamp((b * f - c * e) / denom, 0.0, 1.0)
    else:
        # parallel: overlap of segment 2 projected on segment 1 -> its middle
        t0 = wp.clamp(wp.dot(p2 - p1, d1) / a, 0.0, 1.0)
        t1 = wp.clamp(wp.dot(q2 - p1, d1) / a, 0.0, 1.0)
        s = 0.5 * (t0 + t1)
    t = (b * s + f) / e
    if t < 0.0:
        t = 0.0
        s = wp.clamp(-c / a, 0.0, 1.0)
    elif t > 1.0:
        t = 1.0
        s = wp.clamp((b - c) / a, 0.0, 1.0)
    return s, t


# --------------------------------------------------------------------------------------------
# parameters


@wp.struct
class ContactParams:
    """One contact law with its coefficients (host computes them from the scene)."""

    law: int  # LAW_*
    k_load: float  # K_L (hysteretic) or k_n (spring-dashpot) [N/m]
    k_unload: float  # K_U = K_L / e^2 [N/m] (hysteretic)
    zeta: float  # damping ratio of the spring-dashpot law, from the restitution [-]
    t_ratio: float  # r_t: K_t = r_t * K_L [-]
    mu: float  # Coulomb friction coefficient [-]
    friction: int  # 0: no tangential force, no tangential history
    geometry: int  # GEOM_CAPSULE or GEOM_SPHERE
    radius_scale: float  # element-element contact radius = radius_scale * element radius [-]


RELEASE_GAP = wp.constant(0.1)  # element-element slot kept while the gap is below 0.1 r (onset counting)


@wp.func
def damping_coefficient(zeta: float, m_eff: float, k: float) -> float:
    return 2.0 * zeta * wp.sqrt(m_eff * k)


@wp.func
def contact_law(par: ContactParams, delta: float, n: wp.vec3, v_rel: wp.vec3, m_eff: float, delta0: float,
                xi: wp.vec3, dt: float):
    """The contact laws of docs/physics.md section 3 for one touching contact: overlap ``delta``
    [m], normal ``n`` (towards the element), relative velocity ``v_rel`` [m/s] at the contact
    point, effective mass ``m_eff`` [kg] and history (``delta0``, ``xi``). Returns the normal
    force magnitude [N], the tangential force [N] (zero without friction), the slipped length of
    this step [m] and the new history; the one sequence behind `element_pair_force` and
    `workpiece_force`."""
    rate = -wp.dot(v_rel, n)
    c_n = damping_coefficient(par.zeta, m_eff, par.k_load)
    fn, d0 = normal_force(par.law, delta, rate, delta0, par.k_load, par.k_unload, c_n)
    ft = wp.vec3(0.0)
    slip = float(0.0)
    xi_new = xi
    if par.friction != 0:
        k_t = tangential_stiffness(par.law, delta, fn, par.k_load, par.k_unload, par.t_ratio)
        c_t = float(0.0)
        if par.law == LAW_SPRING_DASHPOT:
            c_t = damping_coefficient(par.zeta, m_eff, k_t)
        ft, xi_new, slip = tangential_force(xi, n, v_rel, dt, k_t, c_t, par.mu, fn)
    return fn, ft, slip, d0, xi_new


@wp.func
def element_pair_force(par: ContactParams, delta: float, n: wp.vec3, c: wp.vec3, x_i: wp.vec3, x_j: wp.vec3,
                       v_i: wp.vec3, w_i: wp.vec3, v_j: wp.vec3, w_j: wp.vec3, m_i: float, m_j: float,
                       delta0: float, xi: wp.vec3, dt: float):
    """Force on element i of a touching element-element pair (j gets the opposite) at contact point
    ``c`` with normal ``n`` (from j to i) and overlap ``delta`` [m], and the pair's new history
    (``delta0``, ``xi``): `contact_law` with the pair's effective mass, for every element-element
    path (slot table and pair list) alike."""
    m_eff = m_i * m_j / (m_i + m_j)
    v_rel = v_i + wp.cross(w_i, c - x_i) - v_j - wp.cross(w_j, c - x_j)
    fn, ft, slip, d0, xi_new = contact_law(par, delta, n, v_rel, m_eff, delta0, xi, dt)
    force = fn * n
    if par.friction != 0:
        force = force + ft
    return force, d0, xi_new


@wp.func
def workpiece_force(par: ContactParams, delta: float, n: wp.vec3, c: wp.vec3, x: wp.vec3, v: wp.vec3,
                    w: wp.vec3, v_wp: wp.vec3, m: float, delta0: float, xi: wp.vec3, dt: float):
    """The workpiece twin of `element_pair_force`: force on an element touching the workpiece
    (moving at ``v_wp`` [m/s], infinitely heavy: the effective mass is the element's ``m`` [kg]).
    Returns the force [N], its normal magnitude [N], the tangential magnitude [N], the slipped
    length [m] and the new history (``delta0``, ``xi``)."""
    v_rel = v + wp.cross(w, c - x) - v_wp
    fn, ft, slip, d0, xi_new = contact_law(par, delta, n, v_rel, m, delta0, xi, dt)
    force = fn * n
    ft_mag = float(0.0)
    if par.friction != 0:
        force = force + ft
        ft_mag = wp.length(ft)
    return force, fn, ft_mag, slip, d0, xi_new


# --------------------------------------------------------------------------------------------
# element - element (neighbour list in the hub frame, Verlet skin)


@wp.func
def hub_rotation(angle: wp.float64):
    """Rotation taking tool-frame vectors into the hub (rotating) frame: about z by -angle."""
    return wp.quat_from_axis_angle(wp.vec3(0.0, 0.0, 1.0), -float(angle))


@wp.kernel
def hub_frame_check_kernel(
    x: wp.array(dtype=wp.vec3),
    q: wp.array(dtype=wp.quat),
    half_length: wp.array(dtype=float),
    hub_angle: wp.array(dtype=wp.float64),
    ref_a: wp.array(dtype=wp.vec3),
    ref_b: wp.array(dtype=wp.vec3),
    half_skin: float,
    centers_hub: wp.array(dtype=wp.vec3),
    flag: wp.array(dtype=wp.int32),
):
    """Element centres in the hub frame; flag a rebuild if an end moved more than skin/2 there."""
    i = wp.tid()
    rq = hub_rotation(hub_angle[0])
    ax = element_axis(q[i]) * half_length[i]
    xa = wp.quat_rotate(rq, x[i] - ax)
    xb = wp.quat_rotate(rq, x[i] + ax)
    centers_hub[i] = wp.quat_rotate(rq, x[i])
    if wp.length(xa - ref_a[i]) > half_skin or wp.length(xb - ref_b[i]) > half_skin:
        flag[0] = 1


@wp.kernel
def build_neighbors_kernel(
    grid: wp.uint64,
    x: wp.array(dtype=wp.vec3),
    q: wp.array(dtype=wp.quat),
    radius: wp.array(dtype=float),
    half_length: wp.array(dtype=float),
    element_filament: wp.array(dtype=wp.int32),
    element_index: wp.array(dtype=wp.int32),
    element_kinematic: wp.array(dtype=wp.int32),
    hub_angle: wp.array(dtype=wp.float64),
    centers_hub: wp.array(dtype=wp.vec3),
    query_radius: float,
    skin: float,
    geometry: int,
    radius_scale: float,
    pair_mask: int,
    nbr: wp.array(dtype=wp.int32, ndim=2),
    nbr_count: wp.array(dtype=wp.int32),
    ref_a: wp.array(dtype=wp.vec3),
    ref_b: wp.array(dtype=wp.vec3),
    counters: wp.array(dtype=wp.int32),
):
    """Pairs (i, j > i) whose shapes are closer than the skin, excluding joint neighbours and pairs of
    fixed (kinematic) root elements; ``pair_mask`` bit 1 keeps pairs of different filaments, bit 2
    pairs within one filament (self-contact, the scene's effects.self_contact)."""
    i = wp.tid()
    rq = hub_rotation(hub_angle[0])
    ax_i = element_axis(q[i]) * half_length[i]
    a_i = wp.quat_rotate(rq, x[i] - ax_i)
    b_i = wp.quat_rotate(rq, x[i] + ax_i)
    ref_a[i] = a_i
    ref_b[i] = b_i
    if i == 0:
        wp.atomic_add(counters, C_REBUILDS, 1)
    fil = element_filament[i]
    idx = element_index[i]
    cap = nbr.shape[1]
    count = int(0)
    query = wp.hash_grid_query(grid, centers_hub[i], query_radius)
    j = int(0)
    while wp.hash_grid_query_next(query, j):
        if j <= i:
            continue
        if element_filament[j] == fil:
            if (pair_mask & 2) == 0 or wp.abs(element_index[j] - idx) <= 1:
                continue
        elif (pair_mask & 1) == 0:
            continue
        if element_kinematic[i] != 0 and element_kinematic[j] != 0:
            continue  # both move rigidly with the hub: they never meet
        ax_j = element_axis(q[j]) * half_length[j]
        a_j = wp.quat_rotate(rq, x[j] - ax_j)
        b_j = wp.quat_rotate(rq, x[j] + ax_j)
        dist = float(0.0)
        if geometry == GEOM_SPHERE:
            dist = wp.length(b_i - b_j)
        else:
            s, u = closest_segment_segment(a_i, b_i, a_j, b_j)
            dist = wp.length(a_i + (b_i - a_i) * s - a_j - (b_j - a_j) * u)
        if dist < (radius[i] + radius[j]) * radius_scale + skin:
            if count < cap:
                nbr[i, count] = j
                count += 1
            else:
                wp.atomic_add(counters, C_NBR_OVERFLOW, 1)
    nbr_count[i] = count


@wp.func
def project_radially(c: wp.vec3, X: wp.transform):
    """Local (x, z) where the ray from the tool axis through ``c`` meets the workpiece plane."""
    p0 = wp.vec3(0.0, 0.0, c[2])
    d = wp.vec3(c[0], c[1], 0.0)
    ld = wp.length(d)
    if ld <= 0.0:
        return False, wp.vec2(0.0)
    d = d / ld
    nw = wp.transform_vector(X, wp.vec3(0.0, 1.0, 0.0))
    den = wp.dot(d, nw)
    if den >= 0.0:
        return False, wp.vec2(0.0)
    s = wp.dot(wp.transform_get_translation(X) - p0, nw) / den
    if s <= 0.0:
        return False, wp.vec2(0.0)
    pl = wp.transform_point(wp.transform_inverse(X), p0 + d * s)
    return True, wp.vec2(pl[0], pl[2])


@wp.func
def tip_half_length(h: float, r: float, is_tip: wp.int32) -> float:
    """Distal half length of the contact segment: a tip element's cap ends at the filament end."""
    if is_tip != 0:
        return h - wp.min(r, h)
    return h


@wp.func
def pair_geometry(x: wp.array(dtype=wp.vec3), q: wp.array(dtype=wp.quat), radius: wp.array(dtype=float),
                  half_length: wp.array(dtype=float), element_is_tip: wp.array(dtype=wp.int32),
                  par: ContactParams, i: int, j: int):
    """Overlap ``delta`` [m] (negative: gap), axis distance [m], normal (j -> i) and the contact point
    between the surfaces of elements ``i`` and ``j`` (capsules, or distal spheres)."""
    r_i = radius[i] * par.radius_scale
    r_j = radius[j] * par.radius_scale
    ax_i = element_axis(q[i])
    ax_j = element_axis(q[j])
    a_i = x[i] - ax_i * half_length[i]
    b_i = x[i] + ax_i * tip_half_length(half_length[i], r_i, element_is_tip[i])
    a_j = x[j] - ax_j * half_length[j]
    b_j = x[j] + ax_j * tip_half_length(half_length[j], r_j, element_is_tip[j])
    p_i = b_i
    p_j = b_j
    if par.geometry == GEOM_CAPSULE:
        s, u = closest_segment_segment(a_i, b_i, a_j, b_j)
        p_i = a_i + (b_i - a_i) * s
        p_j = a_j + (b_j - a_j) * u
    dvec = p_i - p_j
    dist = wp.length(dvec)
    n = wp.vec3(1.0, 0.0, 0.0)
    if dist > 1.0e-12:
        n = dvec / dist
    delta = r_i + r_j - dist
    return delta, dist, n, p_i - n * (r_i - 0.5 * delta)


@wp.func
def find_slot(s_partner: wp.array(dtype=wp.int32, ndim=2), i: int, j: int) -> int:
    slot = int(-1)
    for sidx in range(s_partner.shape[1]):
        if s_partner[i, sidx] == j:
            slot = sidx
    return slot


@wp.func
def free_slot(s_partner: wp.array(dtype=wp.int32, ndim=2), i: int) -> int:
    slot = int(-1)
    for sidx in range(s_partner.shape[1]):
        if slot < 0 and s_partner[i, sidx] < 0:
            slot = sidx
    return slot


@wp.kernel
def pin_initial_overlaps_kernel(
    x: wp.array(dtype=wp.vec3),
    q: wp.array(dtype=wp.quat),
    radius: wp.array(dtype=float),
    half_length: wp.array(dtype=float),
    element_is_tip: wp.array(dtype=wp.int32),
    nbr: wp.array(dtype=wp.int32, ndim=2),
    nbr_count: wp.array(dtype=wp.int32),
    par: ContactParams,
    s_partner: wp.array(dtype=wp.int32, ndim=2),
    s_offset: wp.array(dtype=float, ndim=2),
    pinned: wp.array(dtype=wp.int32),
    max_offset: wp.array(dtype=float),
):
    """Pairs that overlap in the initial state get a pinned slot whose offset is that overlap: the pair
    starts force-free and pushes only beyond it (clamped roots of dense patterns touch at t = 0)."""
    i = wp.tid()
    for k in range(nbr_count[i]):
        j = nbr[i, k]
        delta, dist, n, c = pair_geometry(x, q, radius, half_length, element_is_tip, par, i, j)
        if delta > 0.0:
            slot = free_slot(s_partner, i)
            if slot >= 0:
                s_partner[i, slot] = j
                s_offset[i, slot] = delta
                wp.atomic_add(pinned, 0, 1)
                wp.atomic_max(max_offset, 0, delta)
            else:
                wp.atomic_add(pinned, 1, 1)  # could not pin: counted


@wp.kernel
def element_contact_kernel(
    x: wp.array(dtype=wp.vec3),
    q: wp.array(dtype=wp.quat),
    v: wp.array(dtype=wp.vec3),
    w: wp.array(dtype=wp.vec3),
    radius: wp.array(dtype=float),
    half_length: wp.array(dtype=float),
    mass: wp.array(dtype=float),
    element_is_tip: wp.array(dtype=wp.int32),
    nbr: wp.array(dtype=wp.int32, ndim=2),
    nbr_count: wp.array(dtype=wp.int32),
    par: ContactParams,
    dt: float,
    s_partner: wp.array(dtype=wp.int32, ndim=2),
    s_offset: wp.array(dtype=float, ndim=2),
    s_delta0: wp.array(dtype=float, ndim=2),
    s_xi: wp.array(dtype=wp.vec3, ndim=2),
    pose: wp.array(dtype=wp.transform),
    sens: SensorArrays,
    f: wp.array(dtype=wp.vec3),
    t: wp.array(dtype=wp.vec3),
):
    """One thread per element ``i``: contacts with its listed partners ``j > i`` (each pair once).

    History lives in ``i``'s slots keyed by partner id, so it survives neighbour-list rebuilds;
    slots of partners no longer in contact are freed at the end (pinned initial overlaps never are);
    a contact that finds no free slot is computed without history and counted in ``C_SLOT_OVERFLOW``.
    The overlap used is the geometric one minus the slot's pinned offset.
    """
    i = wp.tid()
    r_i = radius[i] * par.radius_scale
    m_i = mass[i]
    touched = int(0)
    for k in range(nbr_count[i]):
        j = nbr[i, k]
        delta, dist, n, c = pair_geometry(x, q, radius, half_length, element_is_tip, par, i, j)
        if dist <= 1.0e-12 or delta <= -RELEASE_GAP * r_i:
            continue
        slot = find_slot(s_partner, i, j)
        offset = float(0.0)
        if slot >= 0:
            offset = s_offset[i, slot]
        delta = delta - offset
        if delta <= 0.0:
            # separated (or within a pinned overlap): a pair still within the release gap keeps its
            # slot (history reset), so a chattering contact is one onset, not one per touch
            if slot >= 0:
                touched = touched | (1 << slot)
                s_delta0[i, slot] = 0.0
                if par.friction != 0:
                    s_xi[i, slot] = wp.vec3(0.0)
            continue
        c = c - n * (0.5 * offset)
        if slot < 0:
            slot = free_slot(s_partner, i)
            if slot >= 0:
                s_partner[i, slot] = j
                s_offset[i, slot] = 0.0
                s_delta0[i, slot] = 0.0
                if par.friction != 0:
                    s_xi[i, slot] = wp.vec3(0.0)
            else:
                wp.atomic_add(sens.counters, C_SLOT_OVERFLOW, 1)
            # the slot table (kept as the "before" of brush_sim.bench.contacts) counts every new
            # element-pair touch: it has no filament-pair table
            wp.atomic_add(sens.counters, C_ONSETS, 1)
            if sens.cf_on != 0:
                if sens.window_on[0] != 0:
                    ok, pl = project_radially(c, pose[0])
                    if ok:
                        deposit_nearest(sens.cf_map, sens.map_origin, sens.map_pitch, pl[0], pl[1], 1.0)
        delta0 = float(0.0)
        xi = wp.vec3(0.0)
        if slot >= 0:
            touched = touched | (1 << slot)
            delta0 = s_delta0[i, slot]
            if par.friction != 0:
                xi = s_xi[i, slot]
        force, delta0, xi = element_pair_force(par, delta, n, c, x[i], x[j], v[i], w[i], v[j], w[j], m_i, mass[j],
                                               delta0, xi, dt)
        if slot >= 0:
            if par.friction != 0:
                s_xi[i, slot] = xi
            s_delta0[i, slot] = delta0
        wp.atomic_add(sens.counters, C_EE_CONTACTS, 1)
        wp.atomic_add(f, i, force)
        wp.atomic_add(f, j, -force)
        wp.atomic_add(t, i, wp.cross(c - x[i], force))
        wp.atomic_add(t, j, wp.cross(c - x[j], -force))
    for sidx in range(s_partner.shape[1]):
        if (touched & (1 << sidx)) == 0 and s_offset[i, sidx] <= 0.0:
            s_partner[i, sidx] = -1


# --------------------------------------------------------------------------------------------
# element - element, CSR pair list (one thread per pair; docs/contacts.md "pair list")
#
# The list holds every pair (i < j) whose shapes were closer than the Verlet skin at the last
# rebuild (the refresh route: whose reference shapes are), in rows ``[row_end[r-1], row_end[r])``
# (row r: the pairs of lower index r; the gather route: those owned by r) after a prefix of
# ``pinned`` fixed pairs (clamped neighbours that overlap at t = 0, with their initial overlap as
# offset). History is one entry per pair (hysteresis offset, tangential spring, the last step the
# pair touched, and whether its gap exceeded the separation gap since); a rebuild writes the new
# list into scratch arrays, carries each surviving pair's history by a search of its old row, then
# commits. This section: the two-pass rebuild (count, scan, fill) and the kernels of every step;
# the one-pass and refresh rebuilds follow at the end of the module. Contact
# onsets follow the separation rule of docs/contacts.md: a touch is a new collision only if the gap
# exceeded ``gap_sep`` since the pair's last touch, more than ``steps_apart`` steps ago; the two
# simpler rules are counted beside it.

NEVER = wp.constant(-(1 << 30))  #: step stamp of a pair that never touched


@wp.func
def ends_moved(x: wp.vec3, q: wp.quat, half_length: float, rq: wp.quat, ref_a: wp.array(dtype=wp.vec3),
               ref_b: wp.array(dtype=wp.vec3), i: int, trigger: float) -> bool:
    """An end of element ``i`` (center ``x``, orientation ``q``) moved more than ``trigger`` [m] in
    the hub frame (``rq``: tool -> hub) since the last rebuild (``ref_a``/``ref_b``): the pair
    list's rebuild rule, in `pair_clock_check_kernel`, `pair_check_kernel` and the rod kernels'
    folded terms (brush_sim.dem.kernels_terms) alike."""
    ax = element_axis(q) * half_length
    xa = wp.quat_rotate(rq, x - ax)
    xb = wp.quat_rotate(rq, x + ax)
    return wp.length(xa - ref_a[i]) > trigger or wp.length(xb - ref_b[i]) > trigger


@wp.kernel
def pair_clock_check_kernel(
    x: wp.array(dtype=wp.vec3),
    q: wp.array(dtype=wp.quat),
    half_length: wp.array(dtype=float),
    hub_angle: wp.array(dtype=wp.float64),
    ref_a: wp.array(dtype=wp.vec3),
    ref_b: wp.array(dtype=wp.vec3),
    trigger: float,
    flag: wp.array(dtype=wp.int32),
    clock: wp.array(dtype=wp.int32),
    touch_count: wp.array(dtype=wp.int32),
):
    """Flag a rebuild if an element end moved more than ``trigger`` [m] in the hub frame since the
    last rebuild; thread 0 advances the contact clock (steps) and empties the touch list (the
    separate sequence: in the folded one the rod kernels do both at the end of the step before)."""
    i = wp.tid()
    if i == 0:
        clock[0] = clock[0] + 1
        touch_count[0] = 0
    if ends_moved(x[i], q[i], half_length[i], hub_rotation(hub_angle[0]), ref_a, ref_b, i, trigger):
        flag[0] = 1


@wp.kernel
def pair_check_kernel(
    x: wp.array(dtype=wp.vec3),
    q: wp.array(dtype=wp.quat),
    half_length: wp.array(dtype=float),
    hub_angle: wp.array(dtype=wp.float64),
    ref_a: wp.array(dtype=wp.vec3),
    ref_b: wp.array(dtype=wp.vec3),
    trigger: float,
    flag: wp.array(dtype=wp.int32),
):
    """The rebuild rule of `pair_clock_check_kernel` alone, on a state the host may have changed
    (the folded sequence runs it once before a run of substeps, not per substep)."""
    i = wp.tid()
    if ends_moved(x[i], q[i], half_length[i], hub_rotation(hub_angle[0]), ref_a, ref_b, i, trigger):
        flag[0] = 1


@wp.kernel
def pair_prepare_kernel(
    x: wp.array(dtype=wp.vec3),
    q: wp.array(dtype=wp.quat),
    half_length: wp.array(dtype=float),
    hub_angle: wp.array(dtype=wp.float64),
    centers_hub: wp.array(dtype=wp.vec3),
    ref_a: wp.array(dtype=wp.vec3),
    ref_b: wp.array(dtype=wp.vec3),
    counters: wp.array(dtype=wp.int32),
):
    """Hub-frame centres (for the hash grid) and element ends (the rebuild reference)."""
    i = wp.tid()
    if i == 0:
        wp.atomic_add(counters, C_REBUILDS, 1)
    rq = hub_rotation(hub_angle[0])
    ax = element_axis(q[i]) * half_length[i]
    ref_a[i] = wp.quat_rotate(rq, x[i] - ax)
    ref_b[i] = wp.quat_rotate(rq, x[i] + ax)
    centers_hub[i] = wp.quat_rotate(rq, x[i])


@wp.func
def row_start(row_end: wp.array(dtype=wp.int32), i: int) -> int:
    if i == 0:
        return 0
    return row_end[i - 1]


@wp.func(inline=True)
def searched_kind(lo: int, hi: int, element_filament: wp.array(dtype=wp.int32),
                  element_index: wp.array(dtype=wp.int32), element_kinematic: wp.array(dtype=wp.int32),
                  pair_mask: int) -> bool:
    """Pair (lo, hi) is of a kind the device search lists: ``pair_mask`` bit 1 keeps pairs of
    different filaments, bit 2 pairs within one filament (self-contact) except joint neighbours;
    never two kinematic (clamped root) elements. The one place of this rule for every rebuild route
    (`listed_pair`, `searched_pair`); the host list's twin is brush_sim.dem.pairlist.host_pairs."""
    if element_filament[hi] == element_filament[lo]:
        if (pair_mask & 2) == 0 or wp.abs(element_index[hi] - element_index[lo]) <= 1:
            return False
    elif (pair_mask & 1) == 0:
        return False
    if element_kinematic[lo] != 0 and element_kinematic[hi] != 0:
        return False
    return True


@wp.func
def listed_pair(i: int, j: int, x: wp.array(dtype=wp.vec3), q: wp.array(dtype=wp.quat),
                radius: wp.array(dtype=float), half_length: wp.array(dtype=float),
                element_filament: wp.array(dtype=wp.int32), element_index: wp.array(dtype=wp.int32),
                element_kinematic: wp.array(dtype=wp.int32), centers_hub: wp.array(dtype=wp.vec3),
                ref_a: wp.array(dtype=wp.vec3), ref_b: wp.array(dtype=wp.vec3),
                pin_row_end: wp.array(dtype=wp.int32), pair_j: wp.array(dtype=wp.int32),
                query_radius: float, skin: float, geometry: int, radius_scale: float, pair_mask: int) -> bool:
    """Pair (i < j) belongs in the searched list: of a kind ``pair_mask`` keeps (bit 1: different
    filaments, bit 2: one filament, self-contact), not joint neighbours, not both kinematic, not
    pinned (pinned pairs live in the fixed prefix), shapes closer than contact distance + skin."""
    if j <= i:
        return False
    if not searched_kind(i, j, element_filament, element_index, element_kinematic, pair_mask):
        return False
    if wp.length(centers_hub[i] - centers_hub[j]) > query_radius:
        return False
    dist = float(0.0)
    if geometry == GEOM_SPHERE:
        dist = wp.length(ref_b[i] - ref_b[j])
    else:
        s, u = closest_segment_segment(ref_a[i], ref_b[i], ref_a[j], ref_b[j])
        dist = wp.length(ref_a[i] + (ref_b[i] - ref_a[i]) * s - ref_a[j] - (ref_b[j] - ref_a[j]) * u)
    if dist >= (radius[i] + radius[j]) * radius_scale + skin:
        return False
    for k in range(row_start(pin_row_end, i), pin_row_end[i]):
        if pair_j[k] == j:
            return False
    return True


@wp.func
def cell_query(grid: wp.uint64, center: wp.vec3, cell: float, k: int):
    """Query of the single hash-grid cell ``k`` (0..26) of the 3 x 3 x 3 block around ``center``."""
    c = wp.vec3(wp.floor(center[0] / cell), wp.floor(center[1] / cell), wp.floor(center[2] / cell))
    o = wp.vec3(float(k % 3 - 1), float((k / 3) % 3 - 1), float(k / 9 - 1))
    return wp.hash_grid_query(grid, (c + o + wp.vec3(0.5)) * cell, 0.25 * cell)


@wp.kernel
def pair_count_kernel(
    grid: wp.uint64,
    x: wp.array(dtype=wp.vec3),
    q: wp.array(dtype=wp.quat),
    radius: wp.array(dtype=float),
    half_length: wp.array(dtype=float),
    element_filament: wp.array(dtype=wp.int32),
    element_index: wp.array(dtype=wp.int32),
    element_kinematic: wp.array(dtype=wp.int32),
    centers_hub: wp.array(dtype=wp.vec3),
    ref_a: wp.array(dtype=wp.vec3),
    ref_b: wp.array(dtype=wp.vec3),
    pin_row_end: wp.array(dtype=wp.int32),
    pair_j: wp.array(dtype=wp.int32),
    query_radius: float,
    skin: float,
    geometry: int,
    radius_scale: float,
    pair_mask: int,
    counts: wp.array(dtype=wp.int32),
):
    """Searched pairs of element i in neighbour cell k, one thread per (i, k): 27 threads per
    element keep enough loads in flight (one thread walking all 27 cells was latency bound)."""
    tid = wp.tid()
    i = tid / 27
    k = tid - 27 * i
    count = int(0)
    query = cell_query(grid, centers_hub[i], query_radius, k)
    j = int(0)
    while wp.hash_grid_query_next(query, j):
        if listed_pair(i, j, x, q, radius, half_length, element_filament, element_index, element_kinematic,
                       centers_hub, ref_a, ref_b, pin_row_end, pair_j, query_radius, skin, geometry,
                       radius_scale, pair_mask):
            count += 1
    counts[tid] = count


@wp.kernel
def pair_fill_kernel(
    grid: wp.uint64,
    x: wp.array(dtype=wp.vec3),
    q: wp.array(dtype=wp.quat),
    radius: wp.array(dtype=float),
    half_length: wp.array(dtype=float),
    element_filament: wp.array(dtype=wp.int32),
    element_index: wp.array(dtype=wp.int32),
    element_kinematic: wp.array(dtype=wp.int32),
    centers_hub: wp.array(dtype=wp.vec3),
    ref_a: wp.array(dtype=wp.vec3),
    ref_b: wp.array(dtype=wp.vec3),
    pin_row_end: wp.array(dtype=wp.int32),
    query_radius: float,
    skin: float,
    geometry: int,
    radius_scale: float,
    pair_mask: int,
    pinned: int,
    friction: int,
    counts: wp.array(dtype=wp.int32),
    cell_end: wp.array(dtype=wp.int32),
    # the live list (read: history to carry)
    pair_j: wp.array(dtype=wp.int32),
    row_end: wp.array(dtype=wp.int32),
    h_delta0: wp.array(dtype=float),
    h_xi: wp.array(dtype=wp.vec3),
    h_touch: wp.array(dtype=wp.int32),
    h_far: wp.array(dtype=wp.int32),
    # the new list (written)
    n_pair_i: wp.array(dtype=wp.int32),
    n_pair_j: wp.array(dtype=wp.int32),
    n_delta0: wp.array(dtype=float),
    n_xi: wp.array(dtype=wp.vec3),
    n_touch: wp.array(dtype=wp.int32),
    n_far: wp.array(dtype=wp.int32),
    new_row_end: wp.array(dtype=wp.int32),
    counters: wp.array(dtype=wp.int32),
):
    """The pairs of (i, k) (same candidates in the same order as `pair_count_kernel`) at their place
    in row i of the new list (``cell_end``: inclusive scan of the counts over (i, k)), each with the
    history it had in the live list, or fresh history."""
    tid = wp.tid()
    i = tid / 27
    k = tid - 27 * i
    if k == 26:
        new_row_end[i] = cell_end[tid]
    cap = n_pair_j.shape[0]
    out = pinned + cell_end[tid] - counts[tid]
    old0 = pinned + row_start(row_end, i)
    old1 = wp.min(pinned + row_end[i], cap)
    query = cell_query(grid, centers_hub[i], query_radius, k)
    j = int(0)
    while wp.hash_grid_query_next(query, j):
        if listed_pair(i, j, x, q, radius, half_length, element_filament, element_index, element_kinematic,
                       centers_hub, ref_a, ref_b, pin_row_end, pair_j, query_radius, skin, geometry,
                       radius_scale, pair_mask):
            if out >= cap:
                wp.atomic_add(counters, C_NBR_OVERFLOW, 1)
                continue
            n_pair_i[out] = i
            n_pair_j[out] = j
            n_delta0[out] = 0.0
            n_touch[out] = NEVER
            n_far[out] = 1
            if friction != 0:
                n_xi[out] = wp.vec3(0.0)
            for kk in range(old0, old1):
                if pair_j[kk] == j:
                    n_delta0[out] = h_delta0[kk]
                    n_touch[out] = h_touch[kk]
                    n_far[out] = h_far[kk]
                    if friction != 0:
                        n_xi[out] = h_xi[kk]
            out += 1


@wp.kernel
def pair_commit_kernel(
    pinned: int,
    friction: int,
    n_pair_i: wp.array(dtype=wp.int32),
    n_pair_j: wp.array(dtype=wp.int32),
    n_delta0: wp.array(dtype=float),
    n_xi: wp.array(dtype=wp.vec3),
    n_touch: wp.array(dtype=wp.int32),
    n_far: wp.array(dtype=wp.int32),
    new_row_end: wp.array(dtype=wp.int32),
    pair_i: wp.array(dtype=wp.int32),
    pair_j: wp.array(dtype=wp.int32),
    h_delta0: wp.array(dtype=float),
    h_xi: wp.array(dtype=wp.vec3),
    h_touch: wp.array(dtype=wp.int32),
    h_far: wp.array(dtype=wp.int32),
    row_end: wp.array(dtype=wp.int32),
):
    """Copy the new list over the live one (the pinned prefix is never rewritten)."""
    p = wp.tid()
    if p < row_end.shape[0]:
        row_end[p] = new_row_end[p]
    n = new_row_end.shape[0]
    if p < pinned or p >= pinned + new_row_end[n - 1] or p >= pair_i.shape[0]:
        return
    pair_i[p] = n_pair_i[p]
    pair_j[p] = n_pair_j[p]
    h_delta0[p] = n_delta0[p]
    h_touch[p] = n_touch[p]
    h_far[p] = n_far[p]
    if friction != 0:
        h_xi[p] = n_xi[p]


@wp.kernel
def pair_narrow_kernel(
    x: wp.array(dtype=wp.vec3),
    q: wp.array(dtype=wp.quat),
    radius: wp.array(dtype=float),
    half_length: wp.array(dtype=float),
    element_is_tip: wp.array(dtype=wp.int32),
    pair_i: wp.array(dtype=wp.int32),
    pair_j: wp.array(dtype=wp.int32),
    row_end: wp.array(dtype=wp.int32),
    pinned: int,
    pin_offset: wp.array(dtype=float),
    par: ContactParams,
    gap_sep: float,
    h_far: wp.array(dtype=wp.int32),
    touch_count: wp.array(dtype=wp.int32),
    touch_pair: wp.array(dtype=wp.int32),
    counters: wp.array(dtype=wp.int32),
):
    """One thread per listed pair (pinned prefix, then the searched rows): the overlap (geometric
    minus the pinned offset); marks pairs whose gap exceeds ``gap_sep`` [m] as separated since
    their last touch (``h_far``, written only when it changes) and appends the touching ones to the
    touch list for `pair_force_kernel`. Small on purpose: most listed pairs do not touch, and a
    lean kernel keeps many of them in flight."""
    p = wp.tid()
    n = row_end.shape[0]
    if p >= pinned + row_end[n - 1] or p >= pair_i.shape[0]:
        return
    delta, dist, nrm, c = pair_geometry(x, q, radius, half_length, element_is_tip, par, pair_i[p], pair_j[p])
    if dist <= 1.0e-12:
        return
    if p < pinned:
        delta = delta - pin_offset[p]
    if delta <= -gap_sep:
        if h_far[p] == 0:
            h_far[p] = 1
        return
    if delta <= 0.0:
        return
    s = wp.atomic_add(touch_count, 0, 1)
    if s < touch_pair.shape[0]:
        touch_pair[s] = p
    else:
        wp.atomic_add(counters, C_SLOT_OVERFLOW, 1)


@wp.kernel
def pair_force_kernel(
    x: wp.array(dtype=wp.vec3),
    q: wp.array(dtype=wp.quat),
    v: wp.array(dtype=wp.vec3),
    w: wp.array(dtype=wp.vec3),
    radius: wp.array(dtype=float),
    half_length: wp.array(dtype=float),
    mass: wp.array(dtype=float),
    element_is_tip: wp.array(dtype=wp.int32),
    pair_i: wp.array(dtype=wp.int32),
    pair_j: wp.array(dtype=wp.int32),
    pinned: int,
    pin_offset: wp.array(dtype=float),
    par: ContactParams,
    dt: float,
    steps_apart: int,
    clock: wp.array(dtype=wp.int32),
    touch_count: wp.array(dtype=wp.int32),
    touch_pair: wp.array(dtype=wp.int32),
    h_delta0: wp.array(dtype=float),
    h_xi: wp.array(dtype=wp.vec3),
    h_touch: wp.array(dtype=wp.int32),
    h_far: wp.array(dtype=wp.int32),
    pose: wp.array(dtype=wp.transform),
    sens: SensorArrays,
    element_filament: wp.array(dtype=wp.int32),
    fp_keys: wp.array(dtype=wp.int32),
    fp_last: wp.array(dtype=wp.int32),
    filament_count: int,
    f: wp.array(dtype=wp.vec3),
    t: wp.array(dtype=wp.vec3),
):
    """One thread per touching pair of this step: force, history, collision onsets.

    History (``delta0``, ``xi``) is used only if the pair also touched in the previous step, so a
    pair that let go starts its next touch from fresh history without any reset write. f_cp counts
    filament-pair collisions (kernels_fpairs: two filaments touching after no touch of the two for
    more than ``steps_apart`` steps); beside it, an element pair's touch is an onset if the pair was
    beyond the separation gap since its last touch and that touch is more than ``steps_apart``
    steps ago (a never-touched pair counts as separated). Touches within one filament are no
    filament-pair collision.
    """
    s = wp.tid()
    if s >= wp.min(touch_count[0], touch_pair.shape[0]):
        return
    p = touch_pair[s]
    i = pair_i[p]
    j = pair_j[p]
    delta, dist, nrm, c = pair_geometry(x, q, radius, half_length, element_is_tip, par, i, j)
    offset = float(0.0)
    if p < pinned:
        offset = pin_offset[p]
        delta = delta - offset
    now = clock[0]
    last_touch = h_touch[p]
    far = h_far[p]
    h_touch[p] = now
    if far != 0:
        h_far[p] = 0
    c = c - nrm * (0.5 * offset)
    fa = element_filament[i]
    fb = element_filament[j]
    fp = int(0)
    if fa != fb:  # the table is kept also outside the window, so a touch before it is remembered
        fp = filament_pair_onset(fp_keys, fp_last, fa, fb, filament_count, now, steps_apart)
    if sens.window_on[0] != 0:  # onsets are counted in the analysis window only
        if fp == 1:
            wp.atomic_add(sens.counters, C_ONSETS, 1)
            if sens.cf_on != 0:
                ok, pl = project_radially(c, pose[0])
                if ok:
                    deposit_nearest(sens.cf_map, sens.map_origin, sens.map_pitch, pl[0], pl[1], 1.0)
        elif fp < 0:
            wp.atomic_add(sens.counters, C_FPAIR_FULL, 1)
        if far != 0 and now - last_touch > steps_apart:
            wp.atomic_add(sens.counters, C_ONSETS_ELEMENT, 1)
        if far != 0:
            wp.atomic_add(sens.counters, C_ONSETS_GAP, 1)
        if now - last_touch > 1:
            wp.atomic_add(sens.counters, C_ONSETS_TOUCH, 1)
    delta0 = float(0.0)
    xi = wp.vec3(0.0)
    if last_touch == now - 1:
        delta0 = h_delta0[p]
        if par.friction != 0:
            xi = h_xi[p]
    force, delta0, xi = element_pair_force(par, delta, nrm, c, x[i], x[j], v[i], w[i], v[j], w[j], mass[i],
                                           mass[j], delta0, xi, dt)
    if par.friction != 0:
        h_xi[p] = xi
    h_delta0[p] = delta0
    wp.atomic_add(sens.counters, C_EE_CONTACTS, 1)
    wp.atomic_add(f, i, force)
    wp.atomic_add(f, j, -force)
    wp.atomic_add(t, i, wp.cross(c - x[i], force))
    wp.atomic_add(t, j, wp.cross(c - x[j], -force))


@wp.kernel
def pair_pin_offset_kernel(
    x: wp.array(dtype=wp.vec3),
    q: wp.array(dtype=wp.quat),
    radius: wp.array(dtype=float),
    half_length: wp.array(dtype=float),
    element_is_tip: wp.array(dtype=wp.int32),
    pair_i: wp.array(dtype=wp.int32),
    pair_j: wp.array(dtype=wp.int32),
    par: ContactParams,
    pin_offset: wp.array(dtype=float),
):
    """Offsets of the pinned prefix: each pair's overlap now, in the contact kernel's own float32
    geometry, so that a pinned pair at rest is exactly force-free."""
    p = wp.tid()
    delta, dist, nrm, c = pair_geometry(x, q, radius, half_length, element_is_tip, par, pair_i[p], pair_j[p])
    pin_offset[p] = wp.max(delta, 0.0)


# --------------------------------------------------------------------------------------------
# element - element, CSR pair list: the one-pass rebuild (FilamentContacts.rebuild_route "gather")
#
# One walk of the hash grid instead of two, over half the neighbour cells: every pair is found by
# one of its two elements, its *owner*: the element whose grid cell comes first (cells ordered by z,
# then y, then x; within one cell the lower index), so the thread of element i walks its own cell
# and the 13 cells after it in that order (14 threads per element, not 27), and a candidate counts
# only if its own cell is the one walked (which also drops the far cells a hash bucket may alias).
# Each (element, cell) thread appends the pairs it finds to the owner's row of a fixed-capacity
# scratch table (``row_j``, one atomic counter per element); a scan over the n row counts (not 27 n
# cell counts) places the rows, and one thread per element sorts its row by partner and writes it
# into the new list, each pair as (lower, higher) index, with the history it had (found in the old
# row of either element). The candidate test rejects by the centre distance (bounding spheres)
# before anything else is loaded. Rows of the list are then grouped by owner, not by the lower
# index; nothing but the rebuild reads them by row.


@wp.func(inline=True)
def searched_pair(lo: int, hi: int, radius: wp.array(dtype=float), element_filament: wp.array(dtype=wp.int32),
                  element_index: wp.array(dtype=wp.int32), element_kinematic: wp.array(dtype=wp.int32),
                  c_lo: wp.vec3, c_hi: wp.vec3, ref_a: wp.array(dtype=wp.vec3), ref_b: wp.array(dtype=wp.vec3),
                  pin_row_end: wp.array(dtype=wp.int32), pair_j: wp.array(dtype=wp.int32),
                  query_radius: float, skin: float, geometry: int, radius_scale: float, pair_mask: int) -> bool:
    """`listed_pair` for the pair ``lo < hi`` with the cheap tests first: the centre distance
    (``c_lo``, ``c_hi``: hub-frame centres; the query radius bounds two elements' reach), then the
    pair kinds, the segment distance of the reference ends and the pinned prefix. The same
    conjunction, so the same pairs."""
    if wp.length(c_lo - c_hi) > query_radius:
        return False
    if not searched_kind(lo, hi, element_filament, element_index, element_kinematic, pair_mask):
        return False
    a_i = ref_a[lo]
    b_i = ref_b[lo]
    a_j = ref_a[hi]
    b_j = ref_b[hi]
    dist = float(0.0)
    if geometry == GEOM_SPHERE:
        dist = wp.length(b_i - b_j)
    else:
        s, u = closest_segment_segment(a_i, b_i, a_j, b_j)
        dist = wp.length(a_i + (b_i - a_i) * s - a_j - (b_j - a_j) * u)
    if dist >= (radius[lo] + radius[hi]) * radius_scale + skin:
        return False
    for k in range(row_start(pin_row_end, lo), pin_row_end[lo]):
        if pair_j[k] == hi:
            return False
    return True


@wp.func(inline=True)
def grid_cell(p: wp.vec3, cell_inv: float):
    """Integer cell of point ``p`` in the hash grid of cell width ``1 / cell_inv`` (``cell_inv``
    exactly as the grid holds it, float32 1 / width: the same product and floor as its binning)."""
    return wp.vec3i(int(wp.floor(p[0] * cell_inv)), int(wp.floor(p[1] * cell_inv)), int(wp.floor(p[2] * cell_inv)))


@wp.func(inline=True)
def row_append(row_count: wp.array(dtype=wp.int32), row_j: wp.array(dtype=wp.int32, ndim=2), row: int, value: int,
               counters: wp.array(dtype=wp.int32)):
    """Append ``value`` to row ``row`` of ``row_j`` (threads in parallel: the slot reserved by an
    atomic); a full row counts the pair in ``C_NBR_OVERFLOW`` and takes the increment back (the
    counter never falls below the capacity once there, so the kept slots are distinct)."""
    s = wp.atomic_add(row_count, row, 1)
    if s < row_j.shape[1]:
        row_j[row, s] = value
    else:
        wp.atomic_add(row_count, row, -1)
        wp.atomic_add(counters, C_NBR_OVERFLOW, 1)


@wp.kernel
def pair_gather_kernel(
    grid: wp.uint64,
    radius: wp.array(dtype=float),
    element_filament: wp.array(dtype=wp.int32),
    element_index: wp.array(dtype=wp.int32),
    element_kinematic: wp.array(dtype=wp.int32),
    centers_hub: wp.array(dtype=wp.vec3),
    ref_a: wp.array(dtype=wp.vec3),
    ref_b: wp.array(dtype=wp.vec3),
    pin_row_end: wp.array(dtype=wp.int32),
    pair_j: wp.array(dtype=wp.int32),
    query_radius: float,
    cell_inv: float,
    skin: float,
    geometry: int,
    radius_scale: float,
    pair_mask: int,
    row_count: wp.array(dtype=wp.int32),
    row_j: wp.array(dtype=wp.int32, ndim=2),
    counters: wp.array(dtype=wp.int32),
):
    """The searched pairs element i owns in cell k of its half shell (one thread per (i, k), k = 0:
    its own cell, 1..13 the cells after it), appended to row i of ``row_j`` (unordered).
    ``row_count`` (zero on entry) ends at the row's length, at most the row capacity (`row_append`)."""
    tid = wp.tid()
    i = tid / 14
    k = tid - 14 * i + 13  # 13: (0, 0, 0); 14..26: the offsets after it, z first
    o = wp.vec3i(k % 3 - 1, (k / 3) % 3 - 1, k / 9 - 1)
    c_i = centers_hub[i]
    walk = grid_cell(c_i, cell_inv) + o
    cell = 1.0 / cell_inv
    at = wp.vec3(float(walk[0]) + 0.5, float(walk[1]) + 0.5, float(walk[2]) + 0.5) * cell
    query = wp.hash_grid_query(grid, at, 0.25 * cell)
    j = int(0)
    while wp.hash_grid_query_next(query, j):
        if k == 13 and j <= i:
            continue
        c_j = centers_hub[j]
        cj = grid_cell(c_j, cell_inv)
        if cj[0] != walk[0] or cj[1] != walk[1] or cj[2] != walk[2]:
            continue
        lo = wp.min(i, j)
        hi = wp.max(i, j)
        c_lo = c_i
        c_hi = c_j
        if j < i:
            c_lo = c_j
            c_hi = c_i
        if searched_pair(lo, hi, radius, element_filament, element_index, element_kinematic, c_lo, c_hi, ref_a, ref_b,
                         pin_row_end, pair_j, query_radius, skin, geometry, radius_scale, pair_mask):
            row_append(row_count, row_j, i, j, counters)


@wp.func(inline=True)
def find_in_row(pair_i: wp.array(dtype=wp.int32), pair_j: wp.array(dtype=wp.int32), row: int, partner: int,
                p0: int, p1: int) -> int:
    """Index in ``[p0, p1)`` (the pairs of row ``row``) of the pair of ``row`` with ``partner``, or -1."""
    for p in range(p0, p1):
        if pair_i[p] + pair_j[p] - row == partner:
            return p
    return -1


@wp.kernel
def pair_compact_kernel(
    pinned: int,
    friction: int,
    row_count: wp.array(dtype=wp.int32),
    row_j: wp.array(dtype=wp.int32, ndim=2),
    row_scan: wp.array(dtype=wp.int32),
    # the live list (read: history to carry)
    pair_i: wp.array(dtype=wp.int32),
    pair_j: wp.array(dtype=wp.int32),
    row_end: wp.array(dtype=wp.int32),
    h_delta0: wp.array(dtype=float),
    h_xi: wp.array(dtype=wp.vec3),
    h_touch: wp.array(dtype=wp.int32),
    h_far: wp.array(dtype=wp.int32),
    # the new list (written)
    n_pair_i: wp.array(dtype=wp.int32),
    n_pair_j: wp.array(dtype=wp.int32),
    n_delta0: wp.array(dtype=float),
    n_xi: wp.array(dtype=wp.vec3),
    n_touch: wp.array(dtype=wp.int32),
    n_far: wp.array(dtype=wp.int32),
    new_row_end: wp.array(dtype=wp.int32),
    counters: wp.array(dtype=wp.int32),
):
    """Row i of the new list (``row_scan``: inclusive scan of ``row_count``), sorted by partner, each
    pair as (lower, higher) index with the history it had in the live list (in the old row of i, or
    of its partner if that element owned it then), or fresh history. Empties ``row_count[i]`` for
    the next rebuild."""
    i = wp.tid()
    c = row_count[i]
    row_count[i] = 0
    for a in range(1, c):  # insertion sort of the row (a few entries)
        v = row_j[i, a]
        b = a - 1
        while b >= 0 and row_j[i, b] > v:
            row_j[i, b + 1] = row_j[i, b]
            b -= 1
        row_j[i, b + 1] = v
    end = row_scan[i]
    new_row_end[i] = end
    cap = n_pair_j.shape[0]
    out = pinned + end - c
    old0 = pinned + row_start(row_end, i)
    old1 = wp.min(pinned + row_end[i], cap)
    for a in range(c):
        j = row_j[i, a]
        if out >= cap:
            wp.atomic_add(counters, C_NBR_OVERFLOW, 1)
            continue
        h = find_in_row(pair_i, pair_j, i, j, old0, old1)
        if h < 0:
            h = find_in_row(pair_i, pair_j, j, i, pinned + row_start(row_end, j), wp.min(pinned + row_end[j], cap))
        n_pair_i[out] = wp.min(i, j)
        n_pair_j[out] = wp.max(i, j)
        if h >= 0:
            n_delta0[out] = h_delta0[h]
            n_touch[out] = h_touch[h]
            n_far[out] = h_far[h]
            if friction != 0:
                n_xi[out] = h_xi[h]
        else:
            n_delta0[out] = 0.0
            n_touch[out] = NEVER
            n_far[out] = 1
            if friction != 0:
                n_xi[out] = wp.vec3(0.0)
        out += 1


# --------------------------------------------------------------------------------------------
# element - element, CSR pair list: the refresh (FilamentContacts.rebuild_route "refresh")
#
# A rebuild that searches again only around the elements that moved. Each element keeps its own
# reference ends (``ref_a``/``ref_b``) and centre, and the list holds exactly the pairs whose
# reference shapes are closer than contact distance + skin: a pair of two elements whose
# references did not change keeps its status, so a rebuild re-references only the elements that
# moved more than ``refresh`` since their own reference (``pair_mark_kernel``), keeps the listed
# pairs of two unmoved elements (``pair_keep_kernel``), and walks the 27 hash cells around each
# moved element only (``pair_refresh_kernel``); rows are by the lower index, the compaction is
# `pair_compact_kernel`'s. The rebuild rule is unchanged (an end moved more than the trigger since
# *its* reference), so every unlisted pair is still at least contact distance + skin - 2 x
# trigger - lag apart: no contact is missed while each end moved less than skin / 2.


@wp.kernel
def pair_mark_kernel(
    x: wp.array(dtype=wp.vec3),
    q: wp.array(dtype=wp.quat),
    half_length: wp.array(dtype=float),
    hub_angle: wp.array(dtype=wp.float64),
    refresh: float,
    late: float,
    centers_hub: wp.array(dtype=wp.vec3),
    ref_a: wp.array(dtype=wp.vec3),
    ref_b: wp.array(dtype=wp.vec3),
    moved: wp.array(dtype=wp.int32),
    moved_list: wp.array(dtype=wp.int32),
    overflow_seen: wp.array(dtype=wp.int32),
    counters: wp.array(dtype=wp.int32),
):
    """Elements whose ends moved more than ``refresh`` [m] in the hub frame since their reference
    get ``moved`` = 1, new references (ends and centre, as `pair_prepare_kernel`) and a place in
    ``moved_list`` (its count in the last entry, zero on entry); the others keep theirs. Thread 0
    counts the rebuild. An element whose ends moved more than ``late`` (skin / 2) is counted in
    ``C_LIST_LATE``: past that, the list may have missed one of its pairs. If pairs were dropped
    for lack of room since the last rebuild (``C_NBR_OVERFLOW`` not ``overflow_seen``), every
    element counts as moved: a full search, so that no dropped pair stays dropped while its two
    elements keep still."""
    i = wp.tid()
    if i == 0:
        wp.atomic_add(counters, C_REBUILDS, 1)
    rq = hub_rotation(hub_angle[0])
    if ends_moved(x[i], q[i], half_length[i], rq, ref_a, ref_b, i, late):
        wp.atomic_add(counters, C_LIST_LATE, 1)
    full = counters[C_NBR_OVERFLOW] != overflow_seen[0]  # != : a sensor reset starts it over
    if full or ends_moved(x[i], q[i], half_length[i], rq, ref_a, ref_b, i, refresh):
        ax = element_axis(q[i]) * half_length[i]
        ref_a[i] = wp.quat_rotate(rq, x[i] - ax)
        ref_b[i] = wp.quat_rotate(rq, x[i] + ax)
        centers_hub[i] = wp.quat_rotate(rq, x[i])
        moved[i] = 1
        s = wp.atomic_add(moved_list, moved_list.shape[0] - 1, 1)
        moved_list[s] = i
    else:
        moved[i] = 0


@wp.kernel
def overflow_seen_kernel(counters: wp.array(dtype=wp.int32), overflow_seen: wp.array(dtype=wp.int32)):
    """One thread, after `pair_mark_kernel`: the overflow total the rebuild starts from (drops in its
    own search then make the next rebuild a full one)."""
    overflow_seen[0] = counters[C_NBR_OVERFLOW]


@wp.kernel
def pair_keep_kernel(
    pinned: int,
    moved: wp.array(dtype=wp.int32),
    pair_j: wp.array(dtype=wp.int32),
    row_end: wp.array(dtype=wp.int32),
    row_count: wp.array(dtype=wp.int32),
    row_j: wp.array(dtype=wp.int32, ndim=2),
    counters: wp.array(dtype=wp.int32),
):
    """Row i of the live list (rows by the lower index): its pairs with an unmoved partner, if i did
    not move either, go on into row i of ``row_j`` (the references they were listed by still hold).
    Runs before `pair_refresh_kernel` and sets ``row_count[i]`` to what it kept."""
    i = wp.tid()
    kept = int(0)
    if moved[i] == 0:
        cap = row_j.shape[1]
        p1 = wp.min(pinned + row_end[i], pair_j.shape[0])
        for p in range(pinned + row_start(row_end, i), p1):
            j = pair_j[p]
            if moved[j] == 0:
                if kept < cap:
                    row_j[i, kept] = j
                    kept += 1
                else:
                    wp.atomic_add(counters, C_NBR_OVERFLOW, 1)
    row_count[i] = kept


@wp.kernel
def pair_refresh_kernel(
    grid: wp.uint64,
    moved: wp.array(dtype=wp.int32),
    moved_list: wp.array(dtype=wp.int32),
    moved_stride: int,
    radius: wp.array(dtype=float),
    element_filament: wp.array(dtype=wp.int32),
    element_index: wp.array(dtype=wp.int32),
    element_kinematic: wp.array(dtype=wp.int32),
    centers_hub: wp.array(dtype=wp.vec3),
    ref_a: wp.array(dtype=wp.vec3),
    ref_b: wp.array(dtype=wp.vec3),
    pin_row_end: wp.array(dtype=wp.int32),
    pair_j: wp.array(dtype=wp.int32),
    query_radius: float,
    cell_inv: float,
    skin: float,
    geometry: int,
    radius_scale: float,
    pair_mask: int,
    row_count: wp.array(dtype=wp.int32),
    row_j: wp.array(dtype=wp.int32, ndim=2),
    counters: wp.array(dtype=wp.int32),
):
    """The searched pairs of the moved elements (``moved_list``, its count in the last entry),
    one thread per (list slot, neighbour cell) for ``dim / 27`` slots at a time (a thread takes
    slot s, s + dim / 27, ... while the list lasts), appended to the row of the pair's lower index;
    a pair of two moved elements is taken by the lower one only."""
    tid = wp.tid()
    slots = moved_stride
    s0 = tid / 27
    k = tid - 27 * s0
    count = moved_list[moved_list.shape[0] - 1]
    cell = 1.0 / cell_inv
    o = wp.vec3i(k % 3 - 1, (k / 3) % 3 - 1, k / 9 - 1)
    slot = s0
    while slot < count:
        i = moved_list[slot]
        slot += slots
        c_i = centers_hub[i]
        walk = grid_cell(c_i, cell_inv) + o
        at = wp.vec3(float(walk[0]) + 0.5, float(walk[1]) + 0.5, float(walk[2]) + 0.5) * cell
        query = wp.hash_grid_query(grid, at, 0.25 * cell)
        j = int(0)
        while wp.hash_grid_query_next(query, j):
            if j == i:
                continue
            if j < i and moved[j] != 0:
                continue
            c_j = centers_hub[j]
            lo = wp.min(i, j)
            hi = wp.max(i, j)
            c_lo = c_i
            c_hi = c_j
            if j < i:
                c_lo = c_j
                c_hi = c_i
            if searched_pair(lo, hi, radius, element_filament, element_index, element_kinematic, c_lo, c_hi, ref_a,
                             ref_b, pin_row_end, pair_j, query_radius, skin, geometry, radius_scale, pair_mask):
                row_append(row_count, row_j, lo, hi, counters)
