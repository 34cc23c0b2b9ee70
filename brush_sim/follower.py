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
        self._poses: deque[tuple[float, np.ndarray]] = deque(maxlen=history)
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
                self._poses.append((self._t, self._p.copy()))
        if self._poses and stamp == self._poses[-1][0]:
            self._poses.pop()
        self._poses.append((float(stamp), p))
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
        """Reference position [m] and velocity [m/s] at sim time ``t`` from the pose commands."""
        poses = self._poses
        if not poses:
            return self._p.copy(), np.zeros(3)
        if len(poses) == 1 or t < poses[0][0]:
            return (poses[0][1].copy() if t < poses[0][0] else poses[-1][1].copy()), np.zeros(3)
        t_last, p_last = poses[-1]
        if t >= t_last:
            t_prev, p_prev = poses[-2]
            v = (p_last - p_prev) / (t_last - t_prev)
            dt = t - t_last
            if dt < self.limits.extrapolation:
                return p_last + v * dt, v
            return p_last + v * self.limits.extrapolation, np.zeros(3)
        stamps = [s for s, _ in poses]
        j = int(np.searchsorted(stamps, t, side="right"))
        (t0, p0), (t1, p1) = poses[j - 1], poses[j]
        v = (p1 - p0) / (t1 - t0)
        return p0 + v * (t - t0), v

    def _prune(self) -> None:
        while len(self._poses) > 2 and self._poses[1][0] <= self._t:
            self._poses.popleft()

    # -- integration
    def advance_to(self, t: float) -> FollowerState:
        """Move the workpiece and the spindle to sim time ``t`` [s] within the limits."""
        lim = self.limits
        t = float(t)
        if not math.isfinite(t):
            raise ValueError(f"advance_to({t!r}): time must be finite")
        while self._t < t - 1e-15:
            h = min(lim.step, t - self._t)
            self._step(h)
        self._prune()
        return self.state

    def _step(self, h: float) -> None:
        lim = self.limits
        t_next = self._t + h
        if self._mode == "pose":
            # error and feed-forward at the start of the step, so a reference within the
            # limits is tracked without a lag
            p_ref, v_ref = self.reference(self._t)
            e = p_ref - self._p
            dist = float(np.linalg.norm(e))
            if dist > 0.0:
                corr = min(lim.gain * dist, math.sqrt(2.0 * lim.max_acceleration * dist))
                v_des = v_ref + e / dist * corr
            else:
                v_des = v_ref
        elif self._mode == "twist" and self._twist is not None:
            stamp, v_cmd = self._twist
            v_des = v_cmd if t_next - stamp <= lim.twist_timeout else np.zeros(3)
        else:
            v_des = np.zeros(3)
        speed = float(np.linalg.norm(v_des))
        if speed > lim.max_velocity:
            v_des = v_des * (lim.max_velocity / speed)
        dv = v_des - self._v
        dv_norm = float(np.linalg.norm(dv))
        dv_max = lim.max_acceleration * h
        if dv_norm > dv_max:
            dv *= dv_max / dv_norm
        v_new = self._v + dv
        p_new = self._p + 0.5 * (self._v + v_new) * h
        if self.workspace is not None and self.workspace.problem(p_new):
            clamped = self.workspace.clamp(p_new)
            v_new = np.where(clamped != p_new, 0.0, v_new)
            p_new = clamped
        self._p, self._v, self._t = p_new, v_new, t_next
        dw = np.clip(self._omega_cmd - self._omega, -lim.max_spindle_acceleration * h,
                     lim.max_spindle_acceleration * h)
        self._omega += float(dw)
