"""Warp structs, functions and kernels of the sensors (docs/physics.md section 6).

Every sensor has an ``*_on`` flag; when it is 0 its arrays are 1-element dummies and the code that
feeds it is skipped, so a sensor nobody asked for costs a branch and no memory.

Frames: contact points arrive in the tool (world) frame; maps live on the workpiece plane in
workpiece-local ``(x, z)`` [m] (brush_sim.process: x = brushing direction, y = plate normal into the
tool, z = across). A map has ``rows`` along local z and ``cols`` along local x; node ``(r, c)`` sits
at local ``(x, z) = origin + (c, r) * pitch``.
"""

import warp as wp

__all__ = ["SensorArrays", "deposit_bilinear", "deposit_nearest", "sensor_tick", "sensor_tick_kernel", "WRENCH_SLOTS",
           "C_LIST_LATE", "COUNTER_COUNT"]

#: indices into SensorArrays.wrench: instantaneous force [N] and torque [N m] on the workpiece in
#: the tool frame (reset every step), then their running sums over the current sample interval.
WRENCH_F = wp.constant(0)
WRENCH_T = wp.constant(1)
WRENCH_SUM_F = wp.constant(2)
WRENCH_SUM_T = wp.constant(3)
WRENCH_SLOTS = 4

#: indices into SensorArrays.counters (int32)
C_STEP = wp.constant(0)  #: steps done since the sensors were reset
C_SAMPLE = wp.constant(1)  #: wrench samples written into the series since the last read
C_WP_CONTACTS = wp.constant(2)  #: element-workpiece contact-steps since the reset
C_ONSETS = wp.constant(3)  #: filament-pair collisions since the last reset: f_cp (docs/contacts.md, kernels_fpairs)
C_SLOT_OVERFLOW = wp.constant(4)  #: element-element contacts without room: no history slot (slot table) or no
#: place in the touch list (pair list), per step, summed
C_NBR_OVERFLOW = wp.constant(5)  #: neighbour-list entries dropped for lack of capacity (summed over rebuilds)
C_REBUILDS = wp.constant(6)  #: neighbour-list rebuilds
C_EE_CONTACTS = wp.constant(7)  #: element-element contact-steps since the reset
C_WINDOW_STEPS = wp.constant(8)  #: steps accumulated into the maps (window length = this * dt)
C_ONSETS_GAP = wp.constant(9)  #: onsets counting every touch after one step beyond the separation gap
C_ONSETS_TOUCH = wp.constant(10)  #: onsets counting every touch after one step without overlap
C_ONSETS_ELEMENT = wp.constant(11)  #: element-pair onsets under the separation rule (gap and time apart)
C_FPAIR_FULL = wp.constant(12)  #: filament-pair touches without room in the collision table (kernels_fpairs)
C_LIST_LATE = wp.constant(13)  #: elements found at a refresh rebuild more than skin / 2 from their reference (pairs may have been missed)
COUNTER_COUNT = 14


@wp.struct
class SensorArrays:
    """Device-side sensor state; all arrays live on the simulation device."""

    wrench: wp.array(dtype=wp.vec3)  # (4,) see WRENCH_*
    dyn_origin_local: wp.vec3  # dynamometer origin in the workpiece frame [m]
    counters: wp.array(dtype=wp.int32)  # (COUNTER_COUNT,)
    window_on: wp.array(dtype=wp.int32)  # (1,) 1 while maps accumulate (set by the host)
    sample_flag: wp.array(dtype=wp.int32)  # (1,) 1 during a step that ends a wrench sample
    steps_per_sample: int
    series: wp.array(dtype=wp.vec3, ndim=2)  # (capacity, 2) force, torque in the dynamometer frame
    series_time: wp.array(dtype=wp.float64)  # (capacity,) sim time at the end of each sample [s]
    time: wp.array(dtype=wp.float64)  # (1,) sim time [s], advanced by the tick
    map_on: int
    force_map: wp.array(dtype=float, ndim=2)  # (rows, cols) summed normal force [N] per node
    map_pitch: float  # [m]
    map_origin: wp.vec2  # local (x, z) of node (0, 0) [m]
    cf_on: int
    cf_map: wp.array(dtype=float, ndim=2)  # (rows, cols) contact onsets per node (count)
    area_on: int
    area_acc: wp.array(dtype=wp.float64)  # (1,) cumulative sum of patch areas at sample steps [m^2]
    slip_on: int
    slip_acc: wp.array(dtype=wp.float64)  # (1,) cumulative slipped length [m]; float64: a step adds ~1e-8 m per tip
    # to metres in all, below float32's resolution there (the sum stalled at 4.0 m at 900 rpm)
    tip_on: int
    tip_force: wp.array(dtype=wp.vec2)  # (filament_count,) tip element normal, tangential force [N]
    work_speed: wp.array(dtype=float)  # (1,) omega r_tip [m/s] of the health guard's work estimate (host-set)
    work_acc: wp.array(dtype=wp.float64)  # (1,) sum over steps of |F| (|v_workpiece| + work_speed) dt [J] (dem.health)


@wp.func
def deposit_bilinear(grid: wp.array(dtype=float, ndim=2), origin: wp.vec2, pitch: float,
                     px: float, py: float, value: float):
    """Share ``value`` among the four nodes around map point ``(px, py)`` = local (x, z) (bilinear)."""
    gx = (px - origin[0]) / pitch
    gy = (py - origin[1]) / pitch
    c0 = int(wp.floor(gx))
    r0 = int(wp.floor(gy))
    fx = gx - float(c0)
    fy = gy - float(r0)
    rows = grid.shape[0]
    cols = grid.shape[1]
    for dr in range(2):
        for dc in range(2):
            r = r0 + dr
            c = c0 + dc
            if r >= 0 and r < rows and c >= 0 and c < cols:
                wx = fx
                if dc == 0:
                    wx = 1.0 - fx
                wy = fy
                if dr == 0:
                    wy = 1.0 - fy
                wp.atomic_add(grid, r, c, value * wx * wy)


@wp.func
def deposit_nearest(grid: wp.array(dtype=float, ndim=2), origin: wp.vec2, pitch: float,
                    px: float, py: float, value: float):
    """Add ``value`` to the node nearest to map point ``(px, py)`` = local (x, z)."""
    c = int(wp.round((px - origin[0]) / pitch))
    r = int(wp.round((py - origin[1]) / pitch))
    if r >= 0 and r < grid.shape[0] and c >= 0 and c < grid.shape[1]:
        wp.atomic_add(grid, r, c, value)


@wp.func
def sensor_tick(sens: SensorArrays, pose: wp.array(dtype=wp.transform), pose_vel: wp.array(dtype=wp.vec3),
                dt: float):
    """End of a step: sum the wrench, write a sample when due, advance time; returns the new sim
    time [s]."""
    f = sens.wrench[WRENCH_F]
    tq = sens.wrench[WRENCH_T]
    sens.wrench[WRENCH_SUM_F] = sens.wrench[WRENCH_SUM_F] + f
    sens.work_acc[0] = sens.work_acc[0] + wp.float64(wp.length(f) * (wp.length(pose_vel[0]) + sens.work_speed[0]) * dt)
    sens.wrench[WRENCH_SUM_T] = sens.wrench[WRENCH_SUM_T] + tq
    sens.wrench[WRENCH_F] = wp.vec3(0.0)
    sens.wrench[WRENCH_T] = wp.vec3(0.0)
    step = sens.counters[C_STEP] + 1
    sens.counters[C_STEP] = step
    now = sens.time[0] + wp.float64(dt)
    sens.time[0] = now
    if sens.window_on[0] != 0:
        sens.counters[C_WINDOW_STEPS] = sens.counters[C_WINDOW_STEPS] + 1
    n = sens.steps_per_sample
    if step % n == 0:
        k = sens.counters[C_SAMPLE]
        if k < sens.series.shape[0]:
            qi = wp.quat_inverse(wp.transform_get_rotation(pose[0]))
            inv = 1.0 / float(n)
            sens.series[k, 0] = wp.quat_rotate(qi, sens.wrench[WRENCH_SUM_F] * inv)
            sens.series[k, 1] = wp.quat_rotate(qi, sens.wrench[WRENCH_SUM_T] * inv)
            sens.series_time[k] = now
            sens.counters[C_SAMPLE] = k + 1
        sens.wrench[WRENCH_SUM_F] = wp.vec3(0.0)
        sens.wrench[WRENCH_SUM_T] = wp.vec3(0.0)
    if (step + 1) % n == 0:
        sens.sample_flag[0] = 1
    else:
        sens.sample_flag[0] = 0
    return now


@wp.kernel
def sensor_tick_kernel(sens: SensorArrays, pose: wp.array(dtype=wp.transform), pose_vel: wp.array(dtype=wp.vec3),
                       dt: float):
    """End of a step (one thread): `sensor_tick` (the separate sequence; the folded one launches
    brush_sim.dem.kernels_workpiece.step_end_kernel, which also moves the workpiece)."""
    sensor_tick(sens, pose, pose_vel, dt)
