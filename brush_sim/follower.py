"""The live target follower (ROS-free): commanded poses, twists and spindle speeds in the
twin's time, followed within velocity and acceleration limits.

The :class:`TargetFollower` takes commanded poses or twists stamped in the twin's time base (sim
time, or wall time minus the twin's origin: :mod:`brush_sim.timebase`), interpolates them and moves
the workpiece within :class:`MotionLimits`, so a command jump cannot teleport the workpiece into the
brush; the spindle speed command passes through the same follower (acceleration-limited). Bad
commands are refused with a reason (the follower keeps its state). Frames and programs:
:mod:`brush_sim.motion`. The twin (:class:`brush_sim.twin.Twin`) owns the one follower of a session.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from brush_sim.errors import UserError
from brush_sim.motion import check_positive, cup_tip_reach, vec3

_ZERO = (0.0, 0.0, 0.0)
SNAP = 1e-9
"""[m] the follower counts as on its reference within this distance (and within twice the feedback
velocity of it, ``2 gain SNAP``): :meth:`TargetFollower.advance_to`."""

__all__ = [
    "MotionLimits",
    "Workspace",
    "workspace_from_scene",
    "FollowerState",
    "TargetFollower",
]

@dataclass(frozen=True, kw_only=True)
class MotionLimits:
    """Limits of the live follower (all SI).

    ``max_velocity`` [m/s] and ``max_acceleration`` [m/s^2] of the workpiece;
    ``max_jump`` [m]: a pose command further than this from the last accepted command (or
    the current position) is refused; ``max_spindle_speed`` [rad/s],
    ``max_spindle_acceleration`` [rad/s^2]; ``extrapolation`` [s]: how long past the last
    pose command its velocity is extrapolated (0 = hold the last pose); ``twist_timeout``
    [s]: a twist older than this is taken as zero velocity; ``step`` [s]: internal
    integration step; ``gain`` [1/s]: position error feedback.
    """

    max_velocity: float = 1.0
    max_acceleration: float = 200.0
    max_jump: float = 0.01
    max_spindle_speed: float = 1000.0
    max_spindle_acceleration: float = 1.0e5
    extrapolation: float = 0.0
    twist_timeout: float = 0.1
    step: float = 1.0e-5
    gain: float = 2000.0

    def __post_init__(self) -> None:
        for name in ("max_velocity", "max_acceleration", "max_jump", "max_spindle_speed",
                     "max_spindle_acceleration", "step", "gain", "twist_timeout"):
            check_positive(f"limits.{name}", getattr(self, name))
        check_positive("limits.extrapolation", self.extrapolation, allow_zero=True)
        if self.gain * self.step > 0.5:
            raise UserError(f"limits.gain * limits.step = {self.gain * self.step:g}: must be <= 0.5 "
                            "for a stable discrete follower")


@dataclass(frozen=True, kw_only=True)
class Workspace:
    """Axis-aligned box in the tool frame where the workpiece origin may be [m]."""

    lower: tuple[float, float, float]
    upper: tuple[float, float, float]

    def __post_init__(self) -> None:
        lo, hi = vec3(self.lower, "workspace.lower"), vec3(self.upper, "workspace.upper")
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(lo < hi)):
            raise UserError(f"workspace lower {tuple(lo)} must be finite and below upper {tuple(hi)}")

    def problem(self, position: Any) -> str | None:
        """None if ``position`` [m] is inside, else why not."""
        p = np.asarray(position, dtype=float)
        lo, hi = np.asarray(self.lower), np.asarray(self.upper)
        bad = np.nonzero((p < lo) | (p > hi))[0]
        if bad.size:
            i = int(bad[0])
            return (f"position {tuple(np.round(p, 6))} m is outside the workspace: axis "
                    f"{'xyz'[i]} {p[i]:.6g} not in [{lo[i]:.6g}, {hi[i]:.6g}] m")
        return None

    def clamp(self, position: np.ndarray) -> np.ndarray:
        return np.clip(position, self.lower, self.upper)


def workspace_from_scene(scene: Any, *, margin: float = 0.05) -> Workspace:
    """A box around the tool that keeps the plate surface out of the brush body [m].

    Round: the surface may come no closer to the axis than the hub radius plus one filament
    diameter; cup: no closer than 10 % of the tip reach to the holder. ``margin`` [m] of
    free space around the tip envelope elsewhere.
    """
    tool = scene.tool
    lx, wz = (float(v) for v in scene.workpiece.size)
    if tool.kind == "round":
        r_tip = 0.5 * tool.outer_diameter
        near = tool.hub_radius + tool.filament_diameter
        return Workspace(lower=(-lx - margin, -(r_tip + margin), -wz - margin),
                         upper=(lx + margin, -near, wz + margin))
    reach = cup_tip_reach(tool)
    return Workspace(lower=(-lx - margin, -wz - margin, -(reach + margin)),
                     upper=(lx + margin, wz + margin, -0.1 * reach))


@dataclass(frozen=True, kw_only=True)
class FollowerState:
    """What the twin applies: time [s], position [m] (3,), velocity [m/s] (3,), spindle [rad/s]."""

    time: float
    position: np.ndarray
    velocity: np.ndarray
    spindle_speed: float
    mode: Literal["idle", "pose", "twist"]


class TargetFollower:
    """Follows commanded poses or twists in sim time within :class:`MotionLimits`.

    ``command_pose(stamp, position)``, ``command_twist(stamp, velocity)`` and
    ``command_spindle_speed(omega)`` return None when accepted or a reason string when
    refused. ``advance_to(t)`` integrates the workpiece to sim time ``t`` [s] and returns a
    :class:`FollowerState`. Pose commands are interpolated linearly between stamps; the
    workpiece tracks the interpolated reference with a velocity feed-forward and an error
    feedback whose speed is capped by the braking distance ``sqrt(2 a_max |e|)``, then the
    velocity is limited to ``max_velocity`` and its change to ``max_acceleration * step``;
    positions advance with the mean velocity of the step (exact for piecewise-constant
    acceleration).
    """

    def __init__(self, *, position: Any, limits: MotionLimits | None = None,
                 workspace: Workspace | None = None, spindle_speed: float = 0.0,
                 time: float = 0.0, history: int = 256):
        self.limits = limits or MotionLimits()
        self.workspace = workspace
        p = vec3(position, "initial position")
        if workspace is not None and (why := workspace.problem(p)):
            raise UserError(f"initial workpiece position: {why}")
        self._p = p.copy()
        self._v = np.zeros(3)
        self._t = float(time)
        self._omega = float(spindle_speed)
        self._omega_cmd = float(spindle_speed)
        self._mode: Literal["idle", "pose", "twist"] = "idle"
        self._poses: deque[tuple[float, tuple[float, float, float]]] = deque(maxlen=history)
        self._twist: tuple[float, np.ndarray] | None = None

    # -- state
    @property
    def time(self) -> float:
        return self._t

    @property
    def state(self) -> FollowerState:
        return FollowerState(time=self._t, position=self._p.copy(), velocity=self._v.copy(),
                             spindle_speed=self._omega, mode=self._mode)

    # -- commands
    def command_pose(self, stamp: float, position: Any) -> str | None:
        """Accept a commanded workpiece position [m] at sim time ``stamp`` [s], or say why not."""
        try:
            p = vec3(position, "pose")
        except (TypeError, ValueError) as exc:
            return str(exc)
        if not (math.isfinite(stamp) and np.all(np.isfinite(p))):
            return f"pose command has a non-finite value (stamp {stamp!r}, position {tuple(p)})"
        if self.workspace is not None and (why := self.workspace.problem(p)):
            return why
        if self._mode == "pose" and self._poses:
            t_last, p_last = self._poses[-1]
        else:
            t_last, p_last = -math.inf, self._p
        if stamp < t_last:
            return f"pose stamp {stamp:.9f} s is older than the last command ({t_last:.9f} s)"
        jump = float(np.linalg.norm(p - p_last))
        if jump > self.limits.max_jump:
            return (f"pose jumps {jump * 1e3:.3f} mm from the last command, more than "
                    f"max_jump {self.limits.max_jump * 1e3:.3f} mm")
        if self._mode != "pose":
            self._poses.clear()
            self._mode = "pose"
            if stamp > self._t:  # ramp from where the workpiece is now to the first command
                self._poses.append((self._t, tuple(self._p.tolist())))
        if self._poses and stamp == self._poses[-1][0]:
            self._poses.pop()
        self._poses.append((float(stamp), tuple(float(c) for c in p)))
        return None

    def command_twist(self, stamp: float, velocity: Any) -> str | None:
        """Accept a commanded workpiece velocity [m/s] from sim time ``stamp`` [s], or say why not."""
        try:
            v = vec3(velocity, "twist")
        except (TypeError, ValueError) as exc:
            return str(exc)
        if not (math.isfinite(stamp) and np.all(np.isfinite(v))):
            return f"twist command has a non-finite value (stamp {stamp!r}, velocity {tuple(v)})"
        speed = float(np.linalg.norm(v))
        if speed > self.limits.max_velocity:
            return (f"twist speed {speed:.6g} m/s is above max_velocity "
                    f"{self.limits.max_velocity:.6g} m/s")
        if self._twist is not None and self._mode == "twist" and stamp < self._twist[0]:
            return f"twist stamp {stamp:.9f} s is older than the last command ({self._twist[0]:.9f} s)"
        self._twist = (float(stamp), v)
        self._mode = "twist"
        return None

    def command_spindle_speed(self, omega: float) -> str | None:
        """Accept a spindle speed command [rad/s], or say why not."""
        try:
            omega = float(omega)
        except (TypeError, ValueError):
            return f"spindle speed {omega!r} is not a number"
        if not math.isfinite(omega):
            return f"spindle speed {omega!r} is not finite"
        if abs(omega) > self.limits.max_spindle_speed:
            return (f"spindle speed {omega:.6g} rad/s exceeds max_spindle_speed "
                    f"{self.limits.max_spindle_speed:.6g} rad/s")
        self._omega_cmd = omega
        return None

    # -- reference
    def reference(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Reference position [m] and velocity [m/s] at time ``t`` from the pose commands."""
        if not self._poses:
            return self._p.copy(), np.zeros(3)
        p, v, _ = self._ref(float(t), prune=False)
        return np.array(p), np.array(v)

    def _ref(self, t: float, *, prune: bool = True) -> tuple[tuple, tuple, float]:
        """(position, velocity, end of the linear piece holding ``t``) of the pose reference at
        ``t`` (float tuples; the end is inf for a held pose). With ``prune``, commands before the
        piece holding ``t`` are dropped (``t`` only grows while integrating): each lookup is O(1)."""
        poses = self._poses
        if prune:
            while len(poses) > 2 and poses[1][0] <= t:
                poses.popleft()
        t_first, p_first = poses[0]
        if len(poses) == 1 or t < t_first:
            return (tuple(p_first) if t < t_first else tuple(poses[-1][1])), _ZERO, \
                (t_first if t < t_first else math.inf)
        t_last, p_last = poses[-1]
        if t >= t_last:
            t_prev, p_prev = poses[-2]
            k = 1.0 / (t_last - t_prev)
            v = ((p_last[0] - p_prev[0]) * k, (p_last[1] - p_prev[1]) * k, (p_last[2] - p_prev[2]) * k)
            ext = self.limits.extrapolation
            dt = min(t - t_last, ext)
            pos = (p_last[0] + v[0] * dt, p_last[1] + v[1] * dt, p_last[2] + v[2] * dt)
            if t - t_last < ext:
                return pos, v, t_last + ext
            return pos, _ZERO, math.inf
        if prune or len(poses) == 2:
            j = 1
        else:
            j = int(np.searchsorted([s for s, _ in poses], t, side="right"))
        (t0, p0), (t1, p1) = poses[j - 1], poses[j]
        k = 1.0 / (t1 - t0)
        v = ((p1[0] - p0[0]) * k, (p1[1] - p0[1]) * k, (p1[2] - p0[2]) * k)
        dt = t - t0
        return (p0[0] + v[0] * dt, p0[1] + v[1] * dt, p0[2] + v[2] * dt), v, t1

    # -- integration
    def advance_to(self, t: float) -> FollowerState:
        """Move the workpiece and the spindle to time ``t`` [s] within the limits.

        The loop runs on Python floats (a 3-vector in numpy costs more than its arithmetic). On the
        reference (within ``SNAP`` in position and velocity, at a speed within the limit) it stays
        on it to the end of the reference's linear piece in one jump, so tracking commands that
        respect the limits costs a few steps per command, not one per ``step``; idle at rest or
        a twist held at its velocity likewise."""
        lim = self.limits
        t = float(t)
        if not math.isfinite(t):
            raise ValueError(f"advance_to({t!r}): time must be finite")
        t_start = self._t
        if t_start >= t - 1e-15:
            return self.state
        px, py, pz = (float(c) for c in self._p)
        vx, vy, vz = (float(c) for c in self._v)
        tn, h0 = t_start, lim.step
        vmax, amax, gain = lim.max_velocity, lim.max_acceleration, lim.gain
        mode = self._mode
        ws = self.workspace
        lo, hi = (ws.lower, ws.upper) if ws is not None else (None, None)
        twist = self._twist
        sqrt = math.sqrt
        snap_v2 = (2.0 * gain * SNAP) ** 2  # the feedback's velocity at SNAP of error, doubled
        while tn < t - 1e-15:
            h = min(h0, t - tn)
            if mode == "pose" and self._poses:
                (rx, ry, rz), (fx, fy, fz), t_piece = self._ref(tn)
                ex, ey, ez = rx - px, ry - py, rz - pz
                dist = sqrt(ex * ex + ey * ey + ez * ez)
                if (dist <= SNAP and (vx - fx) ** 2 + (vy - fy) ** 2 + (vz - fz) ** 2 <= snap_v2
                        and fx * fx + fy * fy + fz * fz <= vmax * vmax):
                    te = min(t, t_piece)
                    if te > tn:  # on the reference: follow it exactly to the end of its piece
                        d = te - tn
                        px, py, pz, vx, vy, vz, tn = rx + fx * d, ry + fy * d, rz + fz * d, fx, fy, fz, te
                        continue
                if dist > 0.0:
                    corr = min(gain * dist, sqrt(2.0 * amax * dist)) / dist
                    dx, dy, dz = fx + ex * corr, fy + ey * corr, fz + ez * corr
                else:
                    dx, dy, dz = fx, fy, fz
            elif mode == "twist" and twist is not None:
                stamp, (cx, cy, cz) = twist[0], (float(c) for c in twist[1])
                t_out = stamp + lim.twist_timeout
                dx, dy, dz = (cx, cy, cz) if tn + h <= t_out else (0.0, 0.0, 0.0)
                if (dx, dy, dz) == (vx, vy, vz) and dx * dx + dy * dy + dz * dz <= vmax * vmax:
                    te = min(t, t_out - h) if (dx, dy, dz) != (0.0, 0.0, 0.0) else t
                    if te > tn:  # held at the commanded velocity until the timeout
                        d = te - tn
                        px, py, pz, tn = px + vx * d, py + vy * d, pz + vz * d, te
                        if lo is None or not any(q < a or q > b for q, a, b in zip((px, py, pz), lo, hi)):
                            continue
                        px, py, pz = (min(max(q, a), b) for q, a, b in zip((px, py, pz), lo, hi))
                        vx, vy, vz = (0.0 if q in (a, b) else w for q, a, b, w in
                                      zip((px, py, pz), lo, hi, (vx, vy, vz)))
                        continue
            else:
                dx = dy = dz = 0.0
                if vx == vy == vz == 0.0:
                    tn = t  # idle at rest
                    break
            speed = sqrt(dx * dx + dy * dy + dz * dz)
            if speed > vmax:
                k = vmax / speed
                dx, dy, dz = dx * k, dy * k, dz * k
            ax, ay, az = dx - vx, dy - vy, dz - vz
            dvn = sqrt(ax * ax + ay * ay + az * az)
            dv_max = amax * h
            if dvn > dv_max:
                k = dv_max / dvn
                ax, ay, az = ax * k, ay * k, az * k
            nx, ny, nz = vx + ax, vy + ay, vz + az
            px, py, pz = px + 0.5 * (vx + nx) * h, py + 0.5 * (vy + ny) * h, pz + 0.5 * (vz + nz) * h
            vx, vy, vz = nx, ny, nz
            if lo is not None:
                q = [px, py, pz]
                v = [vx, vy, vz]
                for i in range(3):
                    if q[i] < lo[i] or q[i] > hi[i]:
                        q[i] = min(max(q[i], lo[i]), hi[i])
                        v[i] = 0.0
                px, py, pz = q
                vx, vy, vz = v
            tn += h
        self._p = np.array([px, py, pz])
        self._v = np.array([vx, vy, vz])
        self._t = t
        # the spindle: stepwise clipping towards a constant command adds up to one clip of the span
        span = self._t - t_start
        a = lim.max_spindle_acceleration * span
        self._omega += float(min(max(self._omega_cmd - self._omega, -a), a))
        if self._poses:
            self._ref(self._t)  # prune
        return self.state
