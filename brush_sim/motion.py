"""Motion programs of the workpiece in sim time (ROS-free).

Conventions (shared with :mod:`brush_sim.follower`, :mod:`brush_sim.twin` and the ROS nodes):

* A program gives the pose of the ``workpiece`` frame in the ``brush_tool`` frame
  (origin on the spindle axis in the brush mid-plane, z along the axis) as a
  function of sim time ``t`` [s]: ``position(t)`` [m] and a fixed orientation
  quaternion ``orientation_xyzw`` (workpiece -> tool). The workpiece frame has its
  origin on the plate surface, x along the brushing/path direction, y along the
  surface normal pointing into the tool, z across (the scene's ``workpiece.size``
  is ``(length_x, width_z)``).
* Round brush (seed 000): the plate lies below the tool, parallel to the axis;
  the workpiece frame is the tool frame moved to ``(0, -h, 0)`` where ``h`` is the
  distance from the axis to the plate surface; infeed ``a_e`` means
  ``h = d_b/2 - a_e``. ``surface_normal = (0, 1, 0)`` in the tool frame.
* Cup brush (seed 001): the rods hang from the holder plane ``z = 0`` towards
  ``-z``, their tips reaching ``z = -tip_reach`` (default
  ``filament_length * cos(mount_angle)``); the plate lies below with its normal
  along ``+z`` of the tool (workpiece y -> tool z, workpiece x -> tool x,
  workpiece z -> tool -y). Penetration ``p`` means the plate surface is at
  ``z = -(tip_reach - p)``.
* ``penetration(t)`` is the depth of the plate surface inside the tip envelope
  along the normal [m] (negative: a gap), for either tool.

Programs are piecewise linear in position (constant velocity per segment);
``velocity(t)`` is right-continuous. Before 0 and after ``duration`` the
workpiece rests at the first/last waypoint. The live follower of commanded poses is
:mod:`brush_sim.follower`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from brush_sim.errors import UserError

__all__ = [
    "MotionProgram",
    "approach_dwell_retract",
    "cup_path",
    "hold",
    "program_from_scene",
    "cup_tip_reach",
    "IDENTITY_XYZW",
    "CUP_ORIENTATION_XYZW",
    "vec3",
    "check_positive",
]


IDENTITY_XYZW = (0.0, 0.0, 0.0, 1.0)
"""Workpiece frame = tool frame orientation (round brush)."""
CUP_ORIENTATION_XYZW = (math.sqrt(0.5), 0.0, 0.0, math.sqrt(0.5))
"""+90 deg about x: workpiece y (normal) -> tool z, workpiece z -> tool -y (cup brush)."""


def vec3(value: Any, what: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.shape != (3,):
        raise ValueError(f"{what}: expected 3 components, got shape {np.shape(value)}")
    return arr


# ----------------------------------------------------------------------------- programs
@dataclass(frozen=True, kw_only=True)
class MotionProgram:
    """A piecewise-linear workpiece motion in sim time.

    ``times`` [s] (n,) strictly increasing from 0, ``positions`` [m] (n, 3) of the
    workpiece origin in the tool frame, ``phases`` (n-1,) segment names,
    ``spindle_speed_rad_s`` constant spindle speed, ``analysis_windows`` named
    ``(name, t0, t1)`` intervals over which means are taken (the first one is the
    ``dwell_window``), ``tip_envelope`` [m] the distance from the tool origin to the
    tips along ``-surface_normal`` (d_b/2 round, tip reach cup).
    """

    name: str
    times: tuple[float, ...]
    positions: tuple[tuple[float, float, float], ...]
    phases: tuple[str, ...]
    spindle_speed_rad_s: float
    surface_normal: tuple[float, float, float]
    orientation_xyzw: tuple[float, float, float, float]
    tip_envelope: float
    analysis_windows: tuple[tuple[str, float, float], ...] = ()
    _t: np.ndarray = field(init=False, repr=False, compare=False)
    _p: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        t = np.asarray(self.times, dtype=float)
        p = np.asarray(self.positions, dtype=float)
        if t.ndim != 1 or t.size < 1 or p.shape != (t.size, 3):
            raise ValueError(f"program {self.name!r}: times (n,) and positions (n, 3) expected, "
                             f"got {t.shape} and {p.shape}")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(p))):
            raise ValueError(f"program {self.name!r}: non-finite waypoint")
        if t[0] != 0.0 or np.any(np.diff(t) <= 0.0):
            raise ValueError(f"program {self.name!r}: times must start at 0 and increase strictly")
        if len(self.phases) != max(t.size - 1, 0):
            raise ValueError(f"program {self.name!r}: {len(self.phases)} phase names for "
                             f"{t.size - 1} segments")
        for name, t0, t1 in self.analysis_windows:
            if not (0.0 <= t0 < t1 <= t[-1] + 1e-12):
                raise ValueError(f"program {self.name!r}: window {name!r} ({t0}, {t1}) outside "
                                 f"[0, {t[-1]}]")
        object.__setattr__(self, "_t", t)
        object.__setattr__(self, "_p", p)

    @property
    def duration(self) -> float:
        """Time of the last waypoint [s]."""
        return float(self._t[-1])

    @property
    def dwell_window(self) -> tuple[float, float]:
        """The main averaging window ``(t0, t1)`` [s] (seed 1: the dwell at full infeed)."""
        if not self.analysis_windows:
            raise ValueError(f"program {self.name!r} has no analysis window")
        _, t0, t1 = self.analysis_windows[0]
        return (t0, t1)

    def run_window(self, max_time: float | None) -> tuple[float, float, float, list[str], str | None]:
        """What a run that stops at ``max_time`` [s] (None: the whole program) can average:
        ``(t0, t1, end, notes, early)``, the dwell window cut at the run's ``end``, the notes a
        summary carries about the cut, and ``early``, the note when the run ends before the window
        starts (no mean can be measured), else None."""
        w0, w1 = self.dwell_window
        end = self.duration if max_time is None else min(self.duration, max_time)
        notes: list[str] = []
        early = None
        if end <= w0:
            early = (f"--max-time {max_time:g} s ends before the averaging window [{w0:.6g}, {w1:.6g}] s of "
                     f"program {self.name} starts: no mean can be measured (use --max-time above {w0:.6g} s "
                     "or leave it out)")
            notes.append(early)
        elif end < w1:
            notes.append(f"--max-time {max_time:g} s cuts the averaging window to [{w0:.6g}, {end:.6g}] s of "
                         f"[{w0:.6g}, {w1:.6g}] s")
        return w0, min(w1, end), end, notes, early

    def window(self, name: str) -> tuple[float, float]:
        """The analysis window called ``name`` [s]."""
        for n, t0, t1 in self.analysis_windows:
            if n == name:
                return (t0, t1)
        raise KeyError(f"program {self.name!r}: no window {name!r}; has "
                       f"{[w[0] for w in self.analysis_windows]}")

    def _segment(self, t: np.ndarray) -> np.ndarray:
        """Index of the segment [t_i, t_i+1) holding t, clipped to the valid range."""
        n = self._t.size
        return np.clip(np.searchsorted(self._t, t, side="right") - 1, 0, max(n - 2, 0))

    def position(self, t: float | np.ndarray) -> np.ndarray:
        """Workpiece origin in the tool frame [m]: (3,) for a scalar t, (k, 3) for (k,) times."""
        ta = np.asarray(t, dtype=float)
        out = np.stack([np.interp(ta, self._t, self._p[:, i]) for i in range(3)], axis=-1)
        return out

    def velocity(self, t: float | np.ndarray) -> np.ndarray:
        """Workpiece velocity [m/s], right-continuous; zero before 0 and from ``duration`` on."""
        ta = np.asarray(t, dtype=float)
        if self._t.size < 2:
            return np.zeros(ta.shape + (3,))
        i = self._segment(ta)
        slope = (self._p[1:] - self._p[:-1]) / np.diff(self._t)[:, None]
        v = slope[i]
        inside = (ta >= 0.0) & (ta < self._t[-1])
        return np.where(inside[..., None], v, 0.0)

    def phase(self, t: float) -> str:
        """Name of the segment at time t ('before' / 'after' outside the program)."""
        if t < 0.0:
            return "before"
        if t >= self.duration or not self.phases:
            return "after"
        return self.phases[int(self._segment(np.asarray(t)))]

    def spindle_speed(self, t: float | np.ndarray) -> float | np.ndarray:
        """Spindle angular speed [rad/s] (constant over the program)."""
        if np.ndim(t) == 0:
            return self.spindle_speed_rad_s
        return np.full(np.shape(t), self.spindle_speed_rad_s)

    def penetration(self, t: float | np.ndarray) -> float | np.ndarray:
        """Depth of the plate surface inside the tip envelope along the normal [m] (< 0: gap)."""
        n = np.asarray(self.surface_normal, dtype=float)
        return self.tip_envelope + self.position(t) @ n

    def sample(self, rate_hz: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Times (k,) [s], positions (k, 3) [m], velocities (k, 3) [m/s] at ``rate_hz``, 0..duration."""
        if not rate_hz > 0:
            raise ValueError(f"sample rate {rate_hz!r} Hz must be > 0")
        k = int(math.floor(self.duration * rate_hz + 1e-9)) + 1
        t = np.arange(k) / rate_hz
        return t, self.position(t), self.velocity(t)


def check_positive(name: str, value: float, *, allow_zero: bool = False) -> float:
    value = float(value)
    ok = value >= 0.0 if allow_zero else value > 0.0
    if not (math.isfinite(value) and ok):
        raise UserError(f"{name} = {value!r}: expected a finite value "
                        f"{'>= 0' if allow_zero else '> 0'}")
    return value


class _Builder:
    """Accumulates constant-velocity moves between waypoints."""

    def __init__(self, start: np.ndarray):
        self.times = [0.0]
        self.positions = [np.asarray(start, dtype=float)]
        self.phases: list[str] = []

    @property
    def t(self) -> float:
        return self.times[-1]

    def move(self, target: Any, speed: float, phase: str) -> tuple[float, float]:
        target = np.asarray(target, dtype=float)
        dist = float(np.linalg.norm(target - self.positions[-1]))
        if dist == 0.0:
            return (self.t, self.t)
        return self.wait(dist / speed, phase, target=target)

    def wait(self, duration: float, phase: str, *, target: Any = None) -> tuple[float, float]:
        t0 = self.t
        if duration <= 0.0:
            return (t0, t0)
        self.times.append(t0 + duration)
        self.positions.append(self.positions[-1] if target is None else np.asarray(target, float))
        self.phases.append(phase)
        return (t0, self.t)


def approach_dwell_retract(*, outer_diameter: float, infeed: float, feed_rate: float,
                           dwell: float, spindle_speed: float, start_gap: float = 0.0005,
                           settle_time: float = 0.0) -> MotionProgram:
    """Seed-1 program: settle, approach radially at ``feed_rate`` to ``infeed``, dwell, retract.

    ``outer_diameter`` d_b [m], ``infeed`` a_e [m], ``feed_rate`` v_fr [m/s], ``dwell`` t_b [s],
    ``spindle_speed`` [rad/s], ``start_gap`` tip-to-plate gap at t = 0 [m], ``settle_time``
    [s] at the start position before the approach. The plate surface starts at
    ``d_b/2 + start_gap`` from the axis and dwells at ``d_b/2 - infeed``; the retract ends at
    the start position. Window ``dwell`` = the time at full infeed.
    """
    r_tip = 0.5 * check_positive("outer_diameter", outer_diameter)
    infeed = check_positive("infeed", infeed, allow_zero=True)
    if infeed >= r_tip:
        raise UserError(f"infeed {infeed} m: must be below the tip radius {r_tip} m")
    v = check_positive("feed_rate", feed_rate)
    dwell = check_positive("dwell", dwell)
    start_gap = check_positive("start_gap", start_gap, allow_zero=True)
    settle_time = check_positive("settle_time", settle_time, allow_zero=True)
    start = np.array([0.0, -(r_tip + start_gap), 0.0])
    full = np.array([0.0, -(r_tip - infeed), 0.0])
    b = _Builder(start)
    b.wait(settle_time, "settle")
    b.move(full, v, "approach")
    window = b.wait(dwell, "dwell")
    b.move(start, v, "retract")
    return MotionProgram(name="approach_dwell_retract", times=tuple(b.times),
                         positions=tuple(tuple(p) for p in b.positions), phases=tuple(b.phases),
                         spindle_speed_rad_s=float(spindle_speed), surface_normal=(0.0, 1.0, 0.0),
                         orientation_xyzw=IDENTITY_XYZW, tip_envelope=r_tip,
                         analysis_windows=(("dwell",) + window,))


def _cup_origin(a: float, b: float, s: float) -> np.ndarray:
    """Workpiece origin in the tool frame with the tool axis over plate point (x=a, z=b), surface at z_tool=s."""
    return np.array([-a, b, s])


def cup_path(*, tip_reach: float, spindle_speed: float, penetration: float = 0.001,
             feed_rate: float = 0.01, lateral_speed: float = 0.15, path_length: float = 0.0515,
             pass_offsets: tuple[float, float] = (0.0, 0.0), dwell: float = 0.0,
             start_gap: float = 0.0005, lift_speed: float = 0.1, travel_speed: float = 0.5,
             settle_time: float = 0.0, tip_radius: float | None = None) -> MotionProgram:
    """Seed-2 cup path: down at ``feed_rate`` to ``penetration``, across ``path_length`` at
    ``lateral_speed``, lift; move to the second pass; down, back across, lift.

    ``tip_reach`` [m]: depth of the rod tips below the holder plane. Passes run along the
    workpiece x from ``-path_length/2`` to ``+path_length/2`` (pass 1) and back (pass 2), at
    workpiece z = ``pass_offsets`` [m] (pass 1 on the bumpy edge, pass 2 in the middle in the
    seed). ``dwell`` [s] at full penetration before each pass; ``start_gap`` [m] tip-plate gap
    before the descents; ``lift_speed`` and ``travel_speed`` [m/s] for the moves out of contact.
    Windows: ``pass_1`` (first, the ``dwell_window``), ``pass_2``, ``dwell_1``, ``dwell_2``.
    ``tip_radius`` is informative only (kept for callers that size workspaces).
    """
    reach = check_positive("tip_reach", tip_reach)
    pen = check_positive("penetration", penetration, allow_zero=True)
    if pen >= reach:
        raise UserError(f"penetration {pen} m: must be below the tip reach {reach} m")
    vz, vx = check_positive("feed_rate", feed_rate), check_positive("lateral_speed", lateral_speed)
    half = 0.5 * check_positive("path_length", path_length)
    vl, vt = check_positive("lift_speed", lift_speed), check_positive("travel_speed", travel_speed)
    gap = check_positive("start_gap", start_gap, allow_zero=True)
    dwell = check_positive("dwell", dwell, allow_zero=True)
    s_up, s_down = -(reach + gap), -(reach - pen)
    z1, z2 = (float(v) for v in pass_offsets)
    b = _Builder(_cup_origin(-half, z1, s_up))
    b.wait(check_positive("settle_time", settle_time, allow_zero=True), "settle")
    b.move(_cup_origin(-half, z1, s_down), vz, "down_1")
    d1 = b.wait(dwell, "dwell_1")
    p1 = b.move(_cup_origin(half, z1, s_down), vx, "pass_1")
    b.move(_cup_origin(half, z1, s_up), vl, "lift_1")
    b.move(_cup_origin(half, z2, s_up), vt, "travel")
    b.move(_cup_origin(half, z2, s_down), vz, "down_2")
    d2 = b.wait(dwell, "dwell_2")
    p2 = b.move(_cup_origin(-half, z2, s_down), vx, "pass_2")
    b.move(_cup_origin(-half, z2, s_up), vl, "lift_2")
    windows = [("pass_1",) + p1, ("pass_2",) + p2]
    windows += [(n,) + w for n, w in (("dwell_1", d1), ("dwell_2", d2)) if w[1] > w[0]]
    return MotionProgram(name="cup_path", times=tuple(b.times),
                         positions=tuple(tuple(p) for p in b.positions), phases=tuple(b.phases),
                         spindle_speed_rad_s=float(spindle_speed), surface_normal=(0.0, 0.0, 1.0),
                         orientation_xyzw=CUP_ORIENTATION_XYZW, tip_envelope=reach,
                         analysis_windows=tuple(windows))


def hold(*, position: Any, spindle_speed: float, surface_normal: Any, orientation_xyzw: Any,
         tip_envelope: float, name: str = "live") -> MotionProgram:
    """A program that rests at ``position`` [m] (the start pose of a live session)."""
    p = vec3(position, "hold position")
    return MotionProgram(name=name, times=(0.0,), positions=(tuple(p),), phases=(),
                         spindle_speed_rad_s=float(spindle_speed),
                         surface_normal=tuple(vec3(surface_normal, "surface_normal")),
                         orientation_xyzw=tuple(float(v) for v in orientation_xyzw),
                         tip_envelope=float(tip_envelope))


def cup_tip_reach(tool: Any) -> float:
    """Depth of the lowest point of the rod tips below the holder plane [m]:
    ``(l_f - r) cos(mount_angle) + r`` with ``r = d_f / 2``: the tip element's end cap (centre
    ``r`` short of the rod end, as the contact kernels place it) reaches ``r (1 - cos(mount_angle))``
    below the rod end's axis point ``l_f cos(mount_angle)`` (6.8 um for seed 2's rods). A plate at
    this depth just touches the straight tips, so ``start_gap = 0`` starts without overlap."""
    r = 0.5 * float(tool.filament_diameter)
    c = math.cos(float(tool.mount_angle))
    return (float(tool.filament_length) - r) * c + r


def program_from_scene(scene: Any, *, program: str | None = None) -> MotionProgram:
    """The motion program of a :class:`brush_sim.scene.Scene` (``scene.process.program``).

    ``program`` overrides the scene's choice (``approach_dwell_retract`` | ``cup_path`` |
    ``live``; ``live`` gives a :func:`hold` at the start position).
    """
    tool, proc = scene.tool, scene.process
    kind = program or proc.program
    omega = float(proc.omega(tool.tip_radius))
    settle = float(proc.settle_revolutions) * 2.0 * math.pi / omega if omega > 0 else 0.0
    if tool.kind == "round":
        normal, orient, envelope = (0.0, 1.0, 0.0), IDENTITY_XYZW, 0.5 * tool.outer_diameter
        start = (0.0, -(envelope + proc.start_gap), 0.0)
    else:
        normal, orient, envelope = (0.0, 0.0, 1.0), CUP_ORIENTATION_XYZW, cup_tip_reach(tool)
        start = tuple(_cup_origin(-0.5 * proc.path_length, _cup_pass_offsets(scene, tool)[0],
                                  -(envelope + proc.start_gap)))
    if kind == "live":
        return hold(position=start, spindle_speed=omega, surface_normal=normal,
                    orientation_xyzw=orient, tip_envelope=envelope)
    if kind == "approach_dwell_retract":
        if tool.kind != "round":
            raise UserError("process.program = approach_dwell_retract needs tool.kind = round "
                            f"(got {tool.kind!r}); use cup_path for a cup brush")
        return approach_dwell_retract(outer_diameter=tool.outer_diameter, infeed=proc.infeed,
                                      feed_rate=proc.feed_rate, dwell=proc.dwell,
                                      spindle_speed=omega, start_gap=proc.start_gap,
                                      settle_time=settle)
    if kind == "cup_path":
        if tool.kind != "cup":
            raise UserError(f"process.program = cup_path needs tool.kind = cup (got {tool.kind!r})")
        return cup_path(tip_reach=envelope, spindle_speed=omega, penetration=proc.infeed,
                        feed_rate=proc.feed_rate, lateral_speed=proc.lateral_speed,
                        path_length=proc.path_length, pass_offsets=_cup_pass_offsets(scene, tool),
                        dwell=proc.dwell, start_gap=proc.start_gap, settle_time=settle,
                        tip_radius=tool.tip_radius)
    raise UserError(f"process.program = {kind!r}: expected approach_dwell_retract, cup_path or live")


def _cup_pass_offsets(scene: Any, tool: Any) -> tuple[float, float]:
    """Pass 1 along the edge of the plate (tool just inside it), pass 2 along the middle [m]."""
    width = float(scene.workpiece.size[1])
    edge = -0.5 * width + float(tool.tip_radius)
    return (min(edge, 0.0), 0.0)
