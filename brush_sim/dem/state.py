"""`State` (time-varying element arrays, double-buffered by the solver) and `Control` (inputs).

State arrays, shape ``(element_count,)`` unless noted, world (= ``brush_tool``) frame:
- ``x`` vec3 element center [m]; ``x_residual`` vec3 [m], the rounding excess of ``x`` kept by
  the compensated (Kahan) position update: the position is ``x - x_residual`` to ~1e-15 m
  (the joints use it; evaluators may read ``x`` alone); ``q`` quat body -> world
  (x, y, z, w);
- ``v`` vec3 velocity [m/s]; ``w`` vec3 angular velocity [rad/s] (world);
- ``f`` vec3 force [N] and ``t`` vec3 torque [N m] accumulators. Every force evaluator ADDS into
  them (``wp.atomic_add``) for the substep; the integration kernel consumes them (reads, then
  zeroes ``state_in.f/t``), so they are clear at the start of every substep;
- ``hub_angle`` float64, shape (1,): hub rotation angle about z [rad], wrapped to (-pi, pi].
  It is a state variable (advanced by ``hub_speed * dt`` every substep on the device).

Control arrays: ``hub_speed`` float32 (1,) [rad/s]; ``viscous_damping`` float32 (1,) [1/s], a
settling aid (mass-proportional damping of the motion relative to the rigid hub rotation, 0 = off);
``tip_force`` vec3 (filament_count,) [N] and ``tip_torque`` vec3 [N m], world frame, applied at
each filament's tip point (allocated only with ``tip_loads=True``; None otherwise, costing nothing).
"""

from __future__ import annotations

import numpy as np

from brush_sim.dem.quat import quat_from_axis_angle, quat_multiply, quat_rotate

__all__ = ["State", "Control"]

_Z = np.array([0.0, 0.0, 1.0])


class State:
    """Element positions, orientations, velocities and force accumulators (see module doc)."""

    def __init__(self, model, *, arrays: dict[str, np.ndarray] | None = None, hub_angle: float = 0.0):
        import warp as wp

        n = model.element_count
        dev = model.device
        self.device = dev
        self.element_count = n
        a = arrays or {}
        x64 = np.asarray(a.get("x", np.zeros((n, 3))), dtype=np.float64)
        x32 = x64.astype(np.float32)
        self.x = wp.array(x32, dtype=wp.vec3, device=dev)
        # the rounding excess of float32 x (position = x - x_residual): a rest pose given in float64
        # stays an exact equilibrium of the joints
        self.x_residual = wp.array((x32.astype(np.float64) - x64).astype(np.float32), dtype=wp.vec3,
                                   device=dev)
        q0 = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
        self.q = wp.array(a.get("q", q0).astype(np.float32), dtype=wp.quat, device=dev)
        self.v = wp.array(a.get("v", np.zeros((n, 3))).astype(np.float32), dtype=wp.vec3, device=dev)
        self.w = wp.array(a.get("w", np.zeros((n, 3))).astype(np.float32), dtype=wp.vec3, device=dev)
        self.f = wp.zeros(n, dtype=wp.vec3, device=dev)
        self.t = wp.zeros(n, dtype=wp.vec3, device=dev)
        self.hub_angle = wp.array([_wrap(hub_angle)], dtype=wp.float64, device=dev)

    @classmethod
    def rigid(cls, model, *, hub_angle: float = 0.0, hub_speed: float = 0.0) -> "State":
        """Rest pose turned by ``hub_angle`` [rad] about z, rigidly rotating at ``hub_speed`` [rad/s]."""
        h = model.host
        qh = quat_from_axis_angle(_Z, hub_angle)
        x = quat_rotate(qh, h["element_rest_x"])
        q = quat_multiply(np.broadcast_to(qh, h["element_rest_q"].shape), h["element_rest_q"])
        wz = _Z * hub_speed
        v = np.cross(wz, x)
        w = np.tile(wz, (len(x), 1))
        return cls(model, arrays={"x": x, "q": q, "v": v, "w": w}, hub_angle=hub_angle)

    # ------------------------------------------------------------ copies
    _NAMES = ("x", "x_residual", "q", "v", "w", "f", "t", "hub_angle")

    def assign(self, other: "State") -> None:
        """Copy every array of ``other`` into this state (device copies, graph-capturable)."""
        import warp as wp

        for name in self._NAMES:
            wp.copy(getattr(self, name), getattr(other, name))

    def clone(self) -> "State":
        import warp as wp

        new = object.__new__(State)
        new.device, new.element_count = self.device, self.element_count
        for name in self._NAMES:
            setattr(new, name, wp.clone(getattr(self, name)))
        return new

    def numpy(self) -> dict[str, np.ndarray]:
        """Host copies (float64) of x (= x - x_residual, the compensated position), q, v, w and
        hub_angle."""
        out = {k: getattr(self, k).numpy().astype(np.float64) for k in ("x", "q", "v", "w", "hub_angle")}
        out["x"] -= self.x_residual.numpy().astype(np.float64)
        return out

    def set_numpy(self, **arrays: np.ndarray) -> None:
        """Overwrite some of x, q, v, w from host arrays of shape (element_count, 3 or 4)
        (x in float64 sets its rounding residual too)."""
        for k, a in arrays.items():
            if k not in ("x", "q", "v", "w"):
                raise KeyError(f"set_numpy: unknown state array {k!r}; expected x, q, v or w")
            getattr(self, k).assign(np.asarray(a, dtype=np.float32))
        if "x" in arrays:
            x64 = np.asarray(arrays["x"], dtype=np.float64)
            self.x_residual.assign((x64.astype(np.float32).astype(np.float64) - x64).astype(np.float32))

    # ------------------------------------------------------------ read-outs (host)
    def tip_points(self, model) -> np.ndarray:
        """World position [m] of every filament's tip end point, (filament_count, 3)."""
        tips = model.tip_elements
        x = (self.x.numpy()[tips].astype(np.float64)
             - self.x_residual.numpy()[tips].astype(np.float64))
        q = self.q.numpy()[tips].astype(np.float64)
        h = model.host["element_half_length"][tips][:, None]
        return x + h * quat_rotate(q, _Z)

    def tip_rotations(self, model) -> np.ndarray:
        """Rotation vector [rad] (world) of every tip element relative to its rest orientation
        turned by the current hub angle, (filament_count, 3)."""
        from brush_sim.dem.quat import quat_conjugate, quat_rotation_vector

        tips = model.tip_elements
        q = self.q.numpy()[tips].astype(np.float64)
        qh = quat_from_axis_angle(_Z, float(self.hub_angle.numpy()[0]))
        q0 = quat_multiply(np.broadcast_to(qh, (len(tips), 4)), model.host["element_rest_q"][tips])
        return quat_rotation_vector(quat_multiply(q, quat_conjugate(q0)))

    # ------------------------------------------------------------ shapes
    def bend_filament(self, model, filament: int, angles, *, axis) -> None:
        """Pose one filament as a chain bent about world ``axis``: element k turned by
        ``angles[k]`` [rad] from its current orientation about ``axis``, re-chained from the root
        anchor so that every joint stays closed. Velocities of the filament are set to zero."""
        sl = model.filament_elements(filament)
        st = self.numpy()
        h = model.host
        angles = np.asarray(angles, dtype=np.float64)
        if angles.shape != (sl.stop - sl.start,):
            raise ValueError(f"bend_filament: angles shape {angles.shape}, expected ({sl.stop - sl.start},)")
        x, q = st["x"], st["q"]
        dq = quat_from_axis_angle(np.broadcast_to(np.asarray(axis, float), (len(angles), 3)), angles)
        q_new = quat_multiply(dq, q[sl])
        hl = h["element_half_length"][sl]
        e_old = quat_rotate(q[sl], _Z)
        p = x[sl][0] - hl[0] * e_old[0]  # root end point of the root element
        e = quat_rotate(q_new, _Z)
        xs = np.empty_like(e)
        for k in range(len(angles)):
            xs[k] = p + hl[k] * e[k]
            p = xs[k] + hl[k] * e[k]
        x[sl], q[sl] = xs, q_new
        st["v"][sl] = 0.0
        st["w"][sl] = 0.0
        self.set_numpy(x=x, q=q, v=st["v"], w=st["w"])


class Control:
    """Inputs of a step: hub speed, settling damping, optional tip loads (see module doc)."""

    def __init__(self, model, *, hub_speed: float = 0.0, tip_loads: bool = False):
        import warp as wp

        dev = model.device
        self.device = dev
        self.hub_speed = wp.array([hub_speed], dtype=wp.float32, device=dev)
        self.viscous_damping = wp.zeros(1, dtype=wp.float32, device=dev)
        self.tip_force = wp.zeros(model.filament_count, dtype=wp.vec3, device=dev) if tip_loads else None
        self.tip_torque = wp.zeros(model.filament_count, dtype=wp.vec3, device=dev) if tip_loads else None

    def set_hub_speed(self, omega_rad_s: float) -> None:
        self.hub_speed.fill_(float(omega_rad_s))

    def set_viscous_damping(self, rate_per_s: float) -> None:
        """Mass-proportional damping rate c [1/s] of motion relative to the rigid hub rotation."""
        if rate_per_s < 0:
            raise ValueError(f"viscous damping rate {rate_per_s} 1/s must be >= 0")
        self.viscous_damping.fill_(float(rate_per_s))

    def set_tip_loads(self, force=None, torque=None) -> None:
        """Tip force [N] and torque [N m] (world), one (3,) for all filaments or (filament_count, 3)."""
        if self.tip_force is None:
            raise ValueError("Control was made without tip_loads=True; no tip-load arrays to set")
        n = self.tip_force.shape[0]
        if force is not None:
            self.tip_force.assign(np.broadcast_to(np.asarray(force, np.float32), (n, 3)).copy())
        if torque is not None:
            self.tip_torque.assign(np.broadcast_to(np.asarray(torque, np.float32), (n, 3)).copy())


def _wrap(angle: float) -> float:
    return float(np.arctan2(np.sin(angle), np.cos(angle)))
