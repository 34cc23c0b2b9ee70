"""Warp kernels of element-workpiece contacts: plane fast path and triangle meshes (docs/physics.md section 3).

Geometry in the workpiece frame (brush_sim.process: x brushing direction, y = surface normal into
the tool, z across; surface at y = 0). Laws and conventions: :mod:`brush_sim.dem.kernels_contact`
(`workpiece_force` is the law, shared with the element-element pairs through `contact_law`).
Also the workpiece motion (`drive_pose`) and the one-thread kernel that closes a step in the folded
sequence (`step_end_kernel`: sensor tick + the pose for the next step).
"""

import warp as wp

from brush_sim.dem.kernels_contact import (
    GEOM_CAPSULE, GEOM_SPHERE, ContactParams, closest_point_segment, element_axis, workpiece_force,
)
from brush_sim.dem.kernels_sensor import (
    C_WP_CONTACTS, WRENCH_F, WRENCH_T, SensorArrays, deposit_bilinear, sensor_tick,
)

__all__ = ["WorkpieceGeometry", "WP_PLANE", "WP_MESH", "plane_contact", "mesh_contact", "workpiece_term",
           "workpiece_term_plane",
           "workpiece_contact_kernel", "drive_pose", "drive_kernel", "step_end_kernel"]

@wp.struct
class WorkpieceGeometry:
    """Workpiece shape in its local frame (brush_sim.process: x brushing direction, y = surface normal
    into the tool, z across; surface at y = 0)."""

    kind: int  # WP_PLANE or WP_MESH
    mesh: wp.uint64  # wp.Mesh id (WP_MESH), vertices in the local frame [m]
    half_x: float  # plane: half length along local x [m]
    half_z: float  # plane: half width along local z [m]
    thickness: float  # [m]; elements deeper than this below the surface are ignored
    lo: wp.vec3  # local bounding box of the surface (mesh) [m]
    hi: wp.vec3


WP_PLANE = wp.constant(0)
WP_MESH = wp.constant(1)
MESH_SAMPLES = wp.constant(3)  # points along the segment tried before refining (ends and middle)


@wp.func
def plane_contact(a: wp.vec3, b: wp.vec3, r: float, geometry: int, g: WorkpieceGeometry):
    """Capsule (or distal sphere) against the plane y = 0 in local coordinates.

    Returns ``(hit, delta, n_local, c_local)``: overlap = deepest end, contact point on the surface
    under the overlap-weighted mean of the penetrating ends (continuous from one end touching to a
    line contact).
    """
    da = r - a[1]
    db = r - b[1]
    if geometry == GEOM_SPHERE:
        da = -1.0
    delta = wp.max(da, db)
    n = wp.vec3(0.0, 1.0, 0.0)
    if delta <= 0.0 or delta > r + g.thickness:
        return False, 0.0, n, wp.vec3(0.0)
    wa = wp.max(da, 0.0)
    wb = wp.max(db, 0.0)
    p = (a * wa + b * wb) / (wa + wb)
    c = wp.vec3(p[0], 0.0, p[2])
    if wp.abs(c[0]) > g.half_x or wp.abs(c[2]) > g.half_z:
        return False, 0.0, n, c
    return True, delta, n, c


@wp.func
def mesh_distance(mesh: wp.uint64, p: wp.vec3, max_dist: float):
    """Signed distance [m] from ``p`` to the mesh surface, closest point and face normal."""
    qr = wp.mesh_query_point_sign_normal(mesh, p, max_dist)
    if not qr.result:
        return False, max_dist, p, wp.vec3(0.0, 1.0, 0.0)
    cp = wp.mesh_eval_position(mesh, qr.face, qr.u, qr.v)
    d = wp.length(p - cp)
    if qr.sign < 0.0:
        d = -d
    return True, d, cp, wp.mesh_eval_face_normal(mesh, qr.face)


@wp.func
def mesh_contact(a: wp.vec3, b: wp.vec3, r: float, geometry: int, g: WorkpieceGeometry):
    """Capsule (or distal sphere) against a triangle mesh: one contact per element.

    The point of the segment nearest to the mesh is found from a few samples and two alternating
    projections; the normal is the direction from the closest surface point to that axis point
    (smooth across edges and vertices, so a face, edge or vertex is one contact, never two). The
    contact point is then placed like :func:`plane_contact` in the tangent plane there, so a flat
    mesh gives exactly the plane result.
    """
    n = wp.vec3(0.0, 1.0, 0.0)
    # bounding box reject
    lo = wp.min(a, b) - wp.vec3(r)
    hi = wp.max(a, b) + wp.vec3(r)
    if geometry == GEOM_SPHERE:
        lo = b - wp.vec3(r)
        hi = b + wp.vec3(r)
    if lo[0] > g.hi[0] or lo[1] > g.hi[1] or lo[2] > g.hi[2] or hi[0] < g.lo[0] or hi[1] < g.lo[1] or hi[2] < g.lo[2]:
        return False, 0.0, n, wp.vec3(0.0)
    max_dist = r + g.thickness
    best_d = max_dist
    best_s = b
    best_c = b
    best_fn = n
    found = False
    if geometry == GEOM_SPHERE:
        ok, d, cp, fn = mesh_distance(g.mesh, b, max_dist)
        if ok:
            found = True
            best_d = d
            best_c = cp
            best_fn = fn
    else:
        for k in range(MESH_SAMPLES):
            s = a + (b - a) * (float(k) / float(MESH_SAMPLES - 1))
            ok, d, cp, fn = mesh_distance(g.mesh, s, max_dist)
            if ok and d < best_d:
                found = True
                best_d = d
                best_s = s
                best_c = cp
                best_fn = fn
        if found:
            for it in range(2):
                s = a + (b - a) * closest_point_segment(a, b, best_c)
                ok, d, cp, fn = mesh_distance(g.mesh, s, max_dist)
                if ok and d < best_d:
                    best_d = d
                    best_s = s
                    best_c = cp
                    best_fn = fn
    if not found:
        return False, 0.0, n, wp.vec3(0.0)
    delta = r - best_d
    if delta <= 0.0:
        return False, 0.0, n, wp.vec3(0.0)
    if wp.abs(best_d) > 1.0e-9:
        n = (best_s - best_c) / best_d
    else:
        n = best_fn
    c = best_c
    if geometry == GEOM_CAPSULE:
        da = r - wp.dot(a - best_c, n)
        db = r - wp.dot(b - best_c, n)
        wa = wp.max(da, 0.0)
        wb = wp.max(db, 0.0)
        if wa + wb > 0.0:
            p = (a * wa + b * wb) / (wa + wb)
            c = p - wp.dot(p - best_c, n) * n
    return True, delta, n, c


# --------------------------------------------------------------------------------------------
# element - workpiece


# The workpiece term is split so that the rod kernels can take a plate-only variant (no mesh code:
# the mesh query alone costs the separate kernel 255 registers on sm_90) without a second copy of
# the law. Inlined by force: they take the sensor arrays by value (no copy per element).
@wp.func(inline=True)
def workpiece_segment(x: wp.vec3, q: wp.quat, r: float, h: float, is_tip: bool, Xi: wp.transform):
    """Ends of the element's contact segment in the workpiece frame (``Xi``: tool -> workpiece)."""
    ax = element_axis(q)
    h_tip = h
    if is_tip:
        h_tip = h - wp.min(r, h)  # the tip cap ends at the filament end, not r beyond it
    return wp.transform_point(Xi, x - ax * h), wp.transform_point(Xi, x + ax * h_tip)


@wp.func(inline=True)
def workpiece_response(i: int, hit: bool, delta: float, n_l: wp.vec3, c_l: wp.vec3, x: wp.vec3, v: wp.vec3,
                       w: wp.vec3, r: float, mass: wp.array(dtype=float), fil: int, is_tip: bool, X: wp.transform,
                       pose_vel: wp.array(dtype=wp.vec3), par: ContactParams, dt: float,
                       h_active: wp.array(dtype=wp.int32), h_delta0: wp.array(dtype=float),
                       h_xi: wp.array(dtype=wp.vec3), sens: SensorArrays):
    """Given the contact found (``hit``, overlap ``delta``, local normal and point): the law
    (`workpiece_force`), history and sensors; returns ``(hit, force [N], torque [N m])``."""
    if not hit:
        h_active[i] = 0
        if sens.tip_on != 0 and is_tip:
            sens.tip_force[fil] = wp.vec2(0.0)
        return False, wp.vec3(0.0), wp.vec3(0.0)
    n = wp.transform_vector(X, n_l)
    c = wp.transform_point(X, c_l)
    delta0 = float(0.0)
    xi = wp.vec3(0.0)
    if h_active[i] != 0:
        delta0 = h_delta0[i]
        if par.friction != 0:
            xi = h_xi[i]
    force, fn, ft_mag, slip, delta0, xi = workpiece_force(par, delta, n, c, x, v, w, pose_vel[0], mass[i], delta0,
                                                          xi, dt)
    if par.friction != 0:
        h_xi[i] = xi
        if sens.slip_on != 0:
            wp.atomic_add(sens.slip_acc, 0, wp.float64(slip))
    h_active[i] = 1
    h_delta0[i] = delta0
    o = wp.transform_point(X, sens.dyn_origin_local)
    wp.atomic_add(sens.wrench, WRENCH_F, -force)
    wp.atomic_add(sens.wrench, WRENCH_T, wp.cross(c - o, -force))
    wp.atomic_add(sens.counters, C_WP_CONTACTS, 1)
    if sens.map_on != 0:
        if sens.window_on[0] != 0:
            deposit_bilinear(sens.force_map, sens.map_origin, sens.map_pitch, c_l[0], c_l[2], fn)
    if sens.area_on != 0:
        if sens.sample_flag[0] != 0:
            wp.atomic_add(sens.area_acc, 0, wp.float64(wp.pi * (2.0 * r * delta - delta * delta)))
    if sens.tip_on != 0 and is_tip:
        sens.tip_force[fil] = wp.vec2(fn, ft_mag)
    return True, force, wp.cross(c - x, force)


@wp.func(inline=True)
def workpiece_term(i: int, x: wp.vec3, q: wp.quat, v: wp.vec3, w: wp.vec3, r: float, h: float,
                   mass: wp.array(dtype=float), fil: int, is_tip: bool, pose: wp.array(dtype=wp.transform),
                   pose_vel: wp.array(dtype=wp.vec3), geom: WorkpieceGeometry, par: ContactParams, dt: float,
                   h_active: wp.array(dtype=wp.int32), h_delta0: wp.array(dtype=float),
                   h_xi: wp.array(dtype=wp.vec3), sens: SensorArrays):
    """Element ``i`` (center ``x``, orientation ``q``, velocities ``v``/``w``, radius ``r``, half
    length ``h``, filament ``fil``) against the workpiece (plane or mesh): history and sensors
    updated, returns ``(hit, force [N], torque [N m])`` on the element (the workpiece gets the
    opposite, summed into the sensors' wrench). The per-element law of `workpiece_contact_kernel`
    and of the rod kernels' folded terms (brush_sim.dem.kernels_terms) alike."""
    X = pose[0]
    a, b = workpiece_segment(x, q, r, h, is_tip, wp.transform_inverse(X))
    hit = False
    delta = float(0.0)
    n_l = wp.vec3(0.0, 1.0, 0.0)
    c_l = wp.vec3(0.0)
    if geom.kind == WP_PLANE:
        hit, delta, n_l, c_l = plane_contact(a, b, r, par.geometry, geom)
    else:
        hit, delta, n_l, c_l = mesh_contact(a, b, r, par.geometry, geom)
    return workpiece_response(i, hit, delta, n_l, c_l, x, v, w, r, mass, fil, is_tip, X, pose_vel, par, dt,
                              h_active, h_delta0, h_xi, sens)


@wp.func(inline=True)
def workpiece_term_plane(i: int, x: wp.vec3, q: wp.quat, v: wp.vec3, w: wp.vec3, r: float, h: float,
                         mass: wp.array(dtype=float), fil: int, is_tip: bool, pose: wp.array(dtype=wp.transform),
                         pose_vel: wp.array(dtype=wp.vec3), geom: WorkpieceGeometry, par: ContactParams,
                         dt: float, h_active: wp.array(dtype=wp.int32), h_delta0: wp.array(dtype=float),
                         h_xi: wp.array(dtype=wp.vec3), sens: SensorArrays):
    """`workpiece_term` for a plate (``geom.kind == WP_PLANE``) only: the same code without the
    mesh path."""
    X = pose[0]
    a, b = workpiece_segment(x, q, r, h, is_tip, wp.transform_inverse(X))
    hit, delta, n_l, c_l = plane_contact(a, b, r, par.geometry, geom)
    return workpiece_response(i, hit, delta, n_l, c_l, x, v, w, r, mass, fil, is_tip, X, pose_vel, par, dt,
                              h_active, h_delta0, h_xi, sens)


@wp.kernel
def workpiece_contact_kernel(
    x: wp.array(dtype=wp.vec3),
    q: wp.array(dtype=wp.quat),
    v: wp.array(dtype=wp.vec3),
    w: wp.array(dtype=wp.vec3),
    radius: wp.array(dtype=float),
    half_length: wp.array(dtype=float),
    mass: wp.array(dtype=float),
    element_filament: wp.array(dtype=wp.int32),
    element_is_tip: wp.array(dtype=wp.int32),
    pose: wp.array(dtype=wp.transform),
    pose_vel: wp.array(dtype=wp.vec3),
    geom: WorkpieceGeometry,
    par: ContactParams,
    dt: float,
    h_active: wp.array(dtype=wp.int32),
    h_delta0: wp.array(dtype=float),
    h_xi: wp.array(dtype=wp.vec3),
    sens: SensorArrays,
    f: wp.array(dtype=wp.vec3),
    t: wp.array(dtype=wp.vec3),
):
    """One thread per element: `workpiece_term`, its force and torque added into ``f``/``t`` (the
    separate sequence; the folded one evaluates the term inside the rod kernels)."""
    i = wp.tid()
    hit, force, torque = workpiece_term(i, x[i], q[i], v[i], w[i], radius[i], half_length[i], mass,
                                        element_filament[i], element_is_tip[i] != 0, pose, pose_vel, geom, par, dt,
                                        h_active, h_delta0, h_xi, sens)
    if hit:
        wp.atomic_add(f, i, force)
        wp.atomic_add(t, i, torque)


# --------------------------------------------------------------------------------------------
# workpiece motion and the end of a step


@wp.func
def drive_pose(t: wp.float64, key_t: wp.array(dtype=wp.float64), key_p: wp.array(dtype=wp.vec3),
               key_count: wp.array(dtype=wp.int32)):
    """Workpiece position [m] and velocity [m/s] at sim time ``t`` [s] on piecewise-linear keyframes
    (before the first: the first position, at rest; after the last: the last, at rest)."""
    n = key_count[0]
    p = key_p[0]
    v = wp.vec3(0.0)
    if n > 1 and t >= key_t[0]:
        p = key_p[n - 1]
        for k in range(n - 1):
            t0 = key_t[k]
            t1 = key_t[k + 1]
            if t >= t0 and t < t1:
                v = (key_p[k + 1] - key_p[k]) / float(t1 - t0)
                p = key_p[k] + v * float(t - t0)
    return p, v


@wp.kernel
def drive_kernel(time: wp.array(dtype=wp.float64), key_t: wp.array(dtype=wp.float64), key_p: wp.array(dtype=wp.vec3),
                 key_count: wp.array(dtype=wp.int32), rot: wp.quat,
                 pose: wp.array(dtype=wp.transform), vel: wp.array(dtype=wp.vec3)):
    """One thread: the workpiece pose and velocity at the sim time ``time[0]`` (brush_sim.dem.workpieces)."""
    p, v = drive_pose(time[0], key_t, key_p, key_count)
    pose[0] = wp.transform(p, rot)
    vel[0] = v


@wp.kernel
def step_end_kernel(sens: SensorArrays, pose: wp.array(dtype=wp.transform), pose_vel: wp.array(dtype=wp.vec3),
                    dt: float, key_t: wp.array(dtype=wp.float64), key_p: wp.array(dtype=wp.vec3),
                    key_count: wp.array(dtype=wp.int32), rot: wp.quat):
    """One thread at the end of a step (the folded sequence): the sensor tick (wrench sums and
    samples, sim time), then the workpiece pose and velocity at the new sim time, i.e. for the
    next step (what `drive_kernel` would compute at its start)."""
    now = sensor_tick(sens, pose, pose_vel, dt)
    p, v = drive_pose(now, key_t, key_p, key_count)
    pose[0] = wp.transform(p, rot)
    pose_vel[0] = v
