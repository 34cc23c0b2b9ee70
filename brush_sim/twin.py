"""ROS-free facade of the digital twin for the twin node, bag replay and `bench live` (the contract
of docs/design.md).

``Twin(scene, fidelity=..., device=..., clamps=None, limits=None)`` owns the one
:class:`brush_sim.follower.TargetFollower` of a session and one *backend* that computes the
brush: the DEM (:class:`DemBackend` over :class:`brush_sim.dem.run.Simulation`, the DEM fidelity
presets of :data:`FIDELITY`) or the realtime level (``brush_sim.realtime.RealtimeBrush``). Both
satisfy :class:`Backend`. The workpiece starts at the live start pose
(``brush_sim.motion.program_from_scene(program="live")``: tips ``start_gap`` away from the plate).

Commands go to the follower in the twin's time [s] (:mod:`brush_sim.timebase` maps stamps):
``command_pose``, ``command_twist`` and ``command_spindle_speed`` return None or the reason for a
refusal. ``advance(duration)`` / ``advance_to(t)`` is the one chunked advance loop: for each chunk
of at most ``chunk_s`` the follower is integrated to the chunk end, its spindle speed and the
linear segment of the workpiece go to the backend, the backend advances, and the wrench samples
come back as one :class:`TwinChunk` (dynamometer frame: workpiece axes, origin ``thickness`` below
the surface). Maps are time averages since the last ``contact_map(reset=True)``.
"""

from __future__ import annotations

import math
import threading
import time as _time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from brush_sim.errors import UserError

__all__ = ["Twin", "TwinChunk", "Backend", "DemBackend", "FIDELITY", "DEM_FIDELITIES",
           "fidelity_overrides"]

FIDELITY: dict[str, list[str]] = {
    "realtime": ["model.fidelity=realtime"],
    "scene": [],
    "coarse": ["model.elements_per_filament=4", "model.contact_geometry=sphere"],
    "medium": ["model.elements_per_filament=10"],
    "fine": ["model.elements_per_filament=20", "model.contact_geometry=capsule"],
}
"""Fidelity levels: ``realtime`` (the reduced-order model of brush_sim.realtime) and the DEM presets
(scene overrides applied before the user's: coarse = 4 elements per filament and sphere contacts,
medium = 10 elements, fine = 20 elements with capsules, scene = as the scene file says: its
``model.fidelity`` picks realtime or the DEM)."""
DEM_FIDELITIES = ("scene", "coarse", "medium", "fine")
AREA_PERIOD = 0.5
"""[s] of twin time: the contact area in :meth:`Twin.metrics` is at most this old."""


def fidelity_overrides(fidelity: str) -> list[str]:
    """Scene overrides of a fidelity level (UserError for an unknown one)."""
    if fidelity not in FIDELITY:
        raise UserError(f"fidelity {fidelity!r}: expected one of {', '.join(FIDELITY)}")
    return list(FIDELITY[fidelity])


@runtime_checkable
class Backend(Protocol):
    """What the twin needs of a brush model (the DEM adapter and RealtimeBrush both satisfy it)."""

    dt: float  #: [s] internal step
    sim_time: float  #: [s] time reached
    grid: Any  #: brush_sim.dem.sensors.MapGrid of the workpiece nodes
    health: dict  #: {"status": "ok"|"warn"|"stopped", "bounds", "maxima", "warnings"}

    def set_segment(self, t0: float, t1: float, p0: Any, p1: Any) -> None: ...
    def set_spindle_speed(self, omega: float) -> None: ...
    def advance(self, duration: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...
    def force_map(self, reset: bool = False) -> np.ndarray: ...
    def contact_area(self) -> float: ...


class DemBackend:
    """:class:`Backend` over the DEM (:class:`brush_sim.dem.run.Simulation`); kept small so it can
    point at the Simulation's own advance loop. Extras the node uses when present:
    ``contact_frequency_map``, ``filament_centerlines``, ``metrics``, ``check_clearance``."""

    def __init__(self, scene, *, clamps=None, hub_angle: float = 0.0, device: str = "cpu", sector=None,
                 program=None, base_dir=None, position=None, window: bool = True, keep_going: bool = False):
        from brush_sim.dem.run import Simulation

        self.sim = Simulation(scene, device=device, clamps=clamps, program=program, hub_angle=hub_angle,
                              sector=sector, base_dir=base_dir, keep_going=keep_going)
        self.sim.sensors.set_window(window)
        if position is not None:
            self.sim.workpiece.set_pose(position)
        self.dt = self.sim.dt
        self.grid = self.sim.sensors.spec.grid

    @property
    def sim_time(self) -> float:
        return self.sim.sim_time

    @property
    def hub_angle(self) -> float:
        """[rad] now (a rebuild carries it over)."""
        return float(self.sim.state.hub_angle.numpy()[0])

    @property
    def health(self) -> dict:
        """The health guard's report of the simulation (brush_sim.dem.health)."""
        return self.sim.health

    def check_clearance(self, position) -> None:
        self.sim.check_clearance(position)

    def set_segment(self, t0, t1, p0, p1) -> None:
        if t1 > t0:
            self.sim.driver.set_keyframes([t0, t1], [p0, p1])
        else:
            self.sim.driver.set_keyframes([t0], [p1])

    def set_spindle_speed(self, omega: float) -> None:
        self.sim.control.set_hub_speed(float(omega))

    def advance(self, duration: float):
        return self.sim.advance(max(1, self.sim.steps_for(duration)))  # the health guard checks every chunk

    def force_map(self, reset: bool = False):
        """(rows, cols) [N], or None when the scene's force-map sensor is off."""
        m = self.sim.sensors.force_map_mean()
        if reset:
            self.sim.sensors.reset_window()
        return m

    def contact_area(self) -> float:
        from brush_sim.dem.sensors import contact_metrics

        m = self.sim.sensors.force_map_mean()
        return float("nan") if m is None else contact_metrics(m, self.grid.node_area)["contact_area"]

    def contact_frequency_map(self, reset: bool = False):
        m = self.sim.sensors.contact_frequency_map()
        if reset:
            self.sim.sensors.reset_window()
        return m

    def filament_centerlines(self) -> np.ndarray:
        from brush_sim.dem.analyzer import element_segments

        sim = self.sim
        a, b = element_segments(sim.state, sim.model)
        counts = sim.model.host["filament_element_count"]
        n = int(counts.max())
        if not np.all(counts == n):
            raise ValueError("filament_centerlines: filaments with different element counts")
        f = sim.model.filament_count
        out = np.empty((f, n + 1, 3))
        out[:, 0] = a.reshape(f, n, 3)[:, 0]
        out[:, 1:] = b.reshape(f, n, 3)
        return out

    def metrics(self) -> dict:
        sim = self.sim
        out = {"device": sim.device, "filament_count": sim.model.filament_count,
               "element_count": sim.model.element_count,
               "contact_slot_overflow": sim.sensors.counters()["slot_overflow"],
               "effects": {k: v.on for k, v in sim.analysis.effects.items()}}
        if sim.sensors.spec.contact_frequency:  # a sensor that is off is not reported (docs/stability.md, effects)
            out["contact_frequency"] = sim.sensors.contact_frequency()
        return out


def _realtime_backend(scene, *, clamps=None, hub_angle: float = 0.0, base_dir=None, **_ignored):
    try:
        from brush_sim.realtime import RealtimeBrush
    except ImportError as exc:
        raise UserError(f"fidelity realtime: the realtime level (brush_sim.realtime) is not available "
                        f"here ({exc}); use a DEM fidelity (scene, coarse, medium, fine)") from None
    return RealtimeBrush(scene, clamps=clamps, hub_angle=hub_angle, base_dir=base_dir)


@dataclass(frozen=True, kw_only=True)
class TwinChunk:
    """Wrench samples of one ``advance``: ``times`` (n,) [s], ``force`` (n, 3) [N], ``torque`` (n, 3) [N m]."""

    times: np.ndarray
    force: np.ndarray
    torque: np.ndarray
    wall_time: float  #: [s] spent computing the chunk
    duration: float = 0.0  #: [s] of twin time advanced

    @property
    def real_time_factor(self) -> float:
        span = self.duration or (float(self.times[-1] - self.times[0]) if len(self.times) > 1 else 0.0)
        return span / self.wall_time if self.wall_time > 0 else float("inf")


def _empty_chunk() -> TwinChunk:
    return TwinChunk(times=np.zeros(0), force=np.zeros((0, 3)), torque=np.zeros((0, 3)), wall_time=0.0)


class Twin:
    """The digital twin of one brushing cell (module doc).

    ``fidelity``: a key of :data:`FIDELITY` naming the backend (``realtime`` or a DEM level; the DEM
    presets are *not* applied to ``scene`` here: load the scene with :func:`fidelity_overrides`);
    ``backend``: a factory ``backend(scene, *, clamps, hub_angle)`` instead (tests: a stand-in);
    ``limits``: :class:`brush_sim.follower.MotionLimits` of the follower; ``workspace_margin`` [m];
    ``chunk_s`` [s]: longest backend segment; ``sector``: a round-brush sector (DEM only);
    ``build``: build the backend now (else :meth:`build` later, e.g. on a worker thread, while the
    follower already takes commands); ``log``: a callable taking one line (what a build is doing);
    ``position`` [m]: the workpiece's start position in brush_tool (default: the live start pose, the
    tips ``start_gap`` off the plate); ``keep_going``: the DEM's health guard records a crossed bound
    in ``health`` instead of raising HealthError (brush_sim.dem.health).
    """

    def __init__(self, scene, *, fidelity: str = "scene", device: str = "cpu", clamps=None, limits=None,
                 workspace_margin: float = 0.05, chunk_s: float = 1.0e-3, sector=None,
                 backend: Callable[..., Any] | None = None, build: bool = True,
                 log: Callable[[str], None] | None = None, base_dir=None, position=None,
                 keep_going: bool = False):
        from brush_sim.follower import TargetFollower, workspace_from_scene
        from brush_sim.motion import program_from_scene

        fidelity_overrides(fidelity)  # a known level
        if fidelity == "scene" and scene.model.fidelity == "realtime":
            fidelity = "realtime"  # as the scene file says
        if not (math.isfinite(chunk_s) and chunk_s > 0):
            raise UserError(f"chunk_s = {chunk_s!r} s: expected a finite value > 0")
        self.scene, self.fidelity, self.device, self.sector = scene, fidelity, device, sector
        self.chunk_s = float(chunk_s)
        self._factory = backend
        self._log = log or (lambda _line: None)
        self._base_dir = base_dir
        self.keep_going = bool(keep_going)
        self.program = program_from_scene(scene, program="live")
        start = self.program.position(0.0) if position is None else position
        self.follower = TargetFollower(position=start, limits=limits,
                                       workspace=workspace_from_scene(scene, margin=workspace_margin),
                                       spindle_speed=self.program.spindle_speed_rad_s)
        self.backend: Any = None
        self._offset = 0.0  #: [s] twin time of the backend's time 0 (a rebuilt backend starts at its 0)
        self.lock = threading.RLock()  #: guards the follower: commands may come from other threads
        self.clamps = clamps
        self.build_time = float("nan")  #: [s] wall time of the last build
        self._last: TwinChunk | None = None
        self._area: tuple[float, float] | None = None  #: (A_c [m^2], twin time [s]) of the last map read
        self.wall_time = 0.0  #: [s] spent in advance()
        self.advanced = 0.0  #: [s] of twin time advanced
        if build:
            self.build(clamps)

    # ------------------------------------------------------------ building
    @property
    def ready(self) -> bool:
        return self.backend is not None

    def _describe(self) -> str:
        tool, m = self.scene.tool, self.scene.model
        what = "realtime level" if self.fidelity == "realtime" else f"DEM ({self.fidelity})"
        if self._factory is not None:
            what = f"backend {getattr(self._factory, '__name__', type(self._factory).__name__)}"
        n = f"{len(self.clamps[0])} (clamp pattern)" if self.clamps is not None else str(tool.filament_count)
        if self.fidelity == "realtime" or self._factory is not None:
            return f"{what}: {n} filaments"
        return (f"{what}: {n} filaments x {m.elements_per_filament} elements on {self.device}"
                + (f", sector {math.degrees(self.sector.angle):.0f} deg" if self.sector is not None else ""))

    def build(self, clamps=None) -> None:
        """Build the backend with ``clamps`` = (positions (N, 3) [m], directions (N, 3)) in the
        brush_tool frame at hub angle 0 (None: the scene's pattern); twin time (the new backend starts
        at its own 0, offset to the twin's), spindle speed, hub angle and workpiece pose carry over
        from a previous build."""
        t = self.sim_time
        hub = float(getattr(self.backend, "hub_angle", 0.0)) if self.backend is not None else 0.0
        self.clamps = clamps
        wall0 = _time.perf_counter()
        dem = self._factory is None and self.fidelity != "realtime"
        self._log(f"building the twin, {self._describe()}"
                  + ("; the first run on this machine compiles Warp kernels, and a full tool on CPU takes "
                     "minutes to build (fidelity realtime is ready in seconds)" if dem else "") + " ...")
        if self._factory is not None:
            backend = self._factory(self.scene, clamps=clamps, hub_angle=hub)
        elif self.fidelity == "realtime":
            backend = _realtime_backend(self.scene, clamps=clamps, hub_angle=hub, base_dir=self._base_dir)
        else:
            backend = DemBackend(self.scene, clamps=clamps, hub_angle=hub, device=self.device, sector=self.sector,
                                 program=self.program, base_dir=self._base_dir,
                                 position=self.follower.state.position, keep_going=self.keep_going)
        st = self.state
        backend.set_segment(backend.sim_time, backend.sim_time, st.position, st.position)
        backend.set_spindle_speed(st.spindle_speed)
        self._offset = t - float(backend.sim_time)  # twin time = backend time + offset
        self.backend = backend
        self.build_time = _time.perf_counter() - wall0
        self._log(f"twin built in {self.build_time:.1f} s: dt {backend.dt:.3g} s" + (self._dem_cost() if dem else ""))

    def _dem_cost(self) -> str:
        """The DEM's expected wall time per ms of twin time (brush_sim.plan.COSTS), for the build log."""
        from brush_sim.plan import COSTS

        sim = self.backend.sim
        cost = COSTS["cuda" if str(self.device).startswith("cuda") else "cpu"]
        per_el = cost.with_contact if sim.contact.inter_filament else cost.without_contact
        step = sim.model.element_count * per_el + cost.per_step_floor
        return (f", {sim.model.element_count} elements: expect about {1e-3 / sim.dt * step:.3g} s of wall time "
                f"per ms of twin time here (real-time factor {sim.dt / step:.2g}; brush_sim.plan.COSTS)")

    def rebuild(self, clamps) -> None:
        """A new tool pattern (see :meth:`build`)."""
        self.build(clamps)

    # ------------------------------------------------------------ properties
    @property
    def sim_time(self) -> float:
        """Twin time reached [s]."""
        return float(self.backend.sim_time) + self._offset if self.backend is not None else self.follower.time

    @property
    def time_step(self) -> float:
        """[s] the backend's internal step."""
        return float(self.backend.dt)

    @property
    def simulation(self):
        """The DEM Simulation (None for other backends)."""
        return getattr(self.backend, "sim", None)

    @property
    def state(self):
        """The follower's :class:`brush_sim.follower.FollowerState` (time, pose, spindle speed)."""
        with self.lock:
            return self.follower.state

    def set_limits(self, limits) -> None:
        """New :class:`brush_sim.follower.MotionLimits` for the follower."""
        with self.lock:
            self.follower.limits = limits

    # ------------------------------------------------------------ commands
    def _clearance(self, position) -> str | None:
        check = getattr(self.backend, "check_clearance", None)
        if check is None:
            return None
        try:
            check(position)
        except UserError as exc:
            return str(exc)
        return None

    def command_pose(self, stamp: float, position) -> str | None:
        """Workpiece origin [m] in brush_tool at twin time ``stamp`` [s]; None or why refused."""
        try:
            why = self._clearance(np.asarray(position, float).reshape(3))
        except (TypeError, ValueError):
            why = None  # the follower names the bad value
        if why:
            return why
        with self.lock:
            return self.follower.command_pose(stamp, position)

    def command_twist(self, stamp: float, velocity) -> str | None:
        """Workpiece velocity [m/s] from twin time ``stamp`` [s]; None or why refused."""
        with self.lock:
            return self.follower.command_twist(stamp, velocity)

    def command_spindle_speed(self, omega: float) -> str | None:
        """Spindle speed [rad/s] (reached within max_spindle_acceleration); None or why refused."""
        with self.lock:
            return self.follower.command_spindle_speed(omega)

    def set_spindle_speed(self, omega_rad_s: float) -> None:
        """As :meth:`command_spindle_speed`; raises UserError when refused."""
        why = self.command_spindle_speed(omega_rad_s)
        if why:
            raise UserError(f"spindle speed command refused: {why}")

    def set_workpiece_target(self, position_m, velocity_m_s=None) -> None:
        """A pose (``position_m`` [m]) or, with ``position_m`` None, a twist (``velocity_m_s`` [m/s])
        command stamped now; raises UserError when refused (outside the workspace, too large a jump,
        the plate would cut into the hub)."""
        t = self.sim_time
        if position_m is None:
            if velocity_m_s is None:
                raise UserError("set_workpiece_target: give a position [m] or a velocity [m/s]")
            why = self.command_twist(t, velocity_m_s)
        else:
            why = self.command_pose(t, position_m)
        if why:
            raise UserError(f"workpiece command refused: {why}")

    # ------------------------------------------------------------ running
    def advance(self, duration_s: float) -> TwinChunk:
        """Run ``duration_s`` of twin time; the wrench samples of the span."""
        if duration_s <= 0:
            return _empty_chunk()
        return self.advance_to(self.sim_time + duration_s)

    def advance_to(self, t_end: float) -> TwinChunk:
        """Run to twin time ``t_end`` [s] (within half a backend step) in chunks of at most
        ``chunk_s``; the wrench samples of the span."""
        be, fol = self.backend, self.follower
        if be is None:
            raise RuntimeError("advance: the twin is not built yet")
        ts, fs, qs = [], [], []
        start = self.sim_time
        wall0 = _time.perf_counter()
        while self.sim_time < t_end - 0.5 * be.dt:
            t0 = self.sim_time
            t1 = min(t_end, t0 + self.chunk_s)
            with self.lock:
                if fol.time < t0:
                    fol.advance_to(t0)
                p0 = fol.state.position
                st = fol.advance_to(t1)
            be.set_spindle_speed(st.spindle_speed)
            off = self._offset
            be.set_segment(t0 - off, t1 - off, p0, st.position)
            t, f, q = be.advance(t1 - t0)
            ts.append(np.asarray(t, float) + off), fs.append(f), qs.append(q)
        wall = _time.perf_counter() - wall0
        if not ts:
            return _empty_chunk()
        self.wall_time += wall
        self.advanced += self.sim_time - start
        chunk = TwinChunk(times=np.concatenate(ts), force=np.concatenate(fs), torque=np.concatenate(qs),
                          wall_time=wall, duration=self.sim_time - start)
        self._last = chunk
        return chunk

    # ------------------------------------------------------------ outputs
    def _map(self, data, reset: bool):
        if data is None:
            return None
        g = self.backend.grid
        return data, g.pitch, np.asarray(g.origin, dtype=float)

    def contact_map(self, *, reset: bool = False):
        """(mean normal force per node [N] (rows along workpiece z, cols along x), pitch [m],
        origin local (x, z) [m]) since the last reset, or None when the force map is off. Its contact
        area is what :meth:`metrics` reports until the next map."""
        from brush_sim.dem.sensors import contact_metrics

        data = self.backend.force_map(reset=reset)
        if data is not None:
            self._area = (contact_metrics(np.asarray(data, float), self.backend.grid.node_area)["contact_area"],
                          self.sim_time)
        return self._map(data, reset)

    def contact_frequency_map(self, *, reset: bool = False):
        """(element-element contact onsets per node [Hz], pitch [m], origin [m]) or None (a backend
        without it)."""
        get = getattr(self.backend, "contact_frequency_map", None)
        return None if get is None else self._map(get(reset=reset), reset)

    def filament_centerlines(self) -> np.ndarray | None:
        """(F, n + 1, 3) [m] root and element end points per filament in brush_tool, or None."""
        get = getattr(self.backend, "filament_centerlines", None)
        return None if get is None else get()

    @property
    def health(self) -> dict:
        return dict(self.backend.health) if self.backend is not None else {"status": "ok", "warnings": []}

    def metrics(self) -> dict:
        """Keys of brush_msgs_py.metrics: twin time, step, fidelity, build time, mean forces of the last
        chunk [N], contact area [m^2] (of the last contact map read, at most ``AREA_PERIOD`` of twin
        time old), the real-time factor of the last chunk, the backend's health status
        real-time factor of the last chunk and overall, health status; a backend's own metrics."""
        be = self.backend
        out: dict = {"sim_time": self.sim_time, "time_step": float(be.dt), "fidelity": self.fidelity,
                     "build_time": self.build_time}
        last = self._last
        if last is not None and len(last.times):
            sign = 1.0 if self.follower.state.spindle_speed >= 0 else -1.0
            out["mean_normal_force"] = float(-last.force[:, 1].mean())
            out["mean_tangential_force"] = float(sign * last.force[:, 0].mean())
            out["real_time_factor"] = last.real_time_factor
        # A_c of the last map read, at most AREA_PERIOD old (a map costs the realtime level tens of ms:
        # not once per metrics message)
        if self._area is None or self.sim_time - self._area[1] > AREA_PERIOD:
            self._area = (float(be.contact_area()), self.sim_time)
        out["contact_area"] = float(self._area[0])
        out["health_status"] = be.health.get("status", "ok")  # the rest: Twin.health
        extra = getattr(be, "metrics", None)
        if extra is not None:
            out.update(extra())
        return out
