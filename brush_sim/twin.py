"""ROS-free facade of the DEM for the twin node and bag replay (the contract of docs/design.md).

``Twin(scene, device="cpu", clamps=None)`` builds the scene's tool (or the given clamps) and
workpiece, in steady rotation, the workpiece at the live start pose (brush_sim.process
``program_from_scene(program="live")``: tips ``start_gap`` away from the plate). Commands are
applied in sim time through :class:`brush_sim.process.TargetFollower` (velocity and acceleration
limits, workspace, jump check), so a command jump cannot teleport the plate into the brush; a pose
whose plate plane would cut into the hub is refused with :class:`UserError`.

``advance(duration_s)`` runs the DEM in chunks of at most ``chunk_s`` (the follower's pose at
each chunk end becomes a linear keyframe segment on the device) and returns a :class:`TwinChunk`
of wrench samples in the dynamometer frame (workpiece axes, origin ``thickness`` below the surface).
Maps are time averages since the last ``contact_map(reset=True)``.
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass

import numpy as np

from brush_sim.errors import UserError

__all__ = ["Twin", "TwinChunk"]


@dataclass(frozen=True, kw_only=True)
class TwinChunk:
    """Wrench samples of one ``advance``: ``times`` (n,) [s], ``force`` (n, 3) [N], ``torque`` (n, 3) [N m]."""

    times: np.ndarray
    force: np.ndarray
    torque: np.ndarray
    wall_time: float  #: [s] spent computing the chunk

    @property
    def real_time_factor(self) -> float:
        span = float(self.times[-1] - self.times[0]) if len(self.times) > 1 else 0.0
        return span / self.wall_time if self.wall_time > 0 else float("inf")


class Twin:
    """The digital twin of one brushing cell (module doc)."""

    def __init__(self, scene, *, device: str = "cpu", clamps=None, limits=None, chunk_s: float = 1.0e-3,
                 sector=None):
        """``limits``: :class:`brush_sim.process.MotionLimits` of the follower; ``chunk_s`` [s]: longest
        DEM chunk per follower segment; ``sector``: :class:`brush_sim.dem.brush.Sector` to simulate only
        part of a round brush (the reduced tool)."""
        from brush_sim.process import TargetFollower, program_from_scene, workspace_from_scene

        self.scene = scene
        self.device = device
        self.sector = sector
        self.chunk_s = float(chunk_s)
        self._program = program_from_scene(scene, program="live")
        start = self._program.position(0.0)
        self.follower = TargetFollower(position=start, limits=limits, workspace=workspace_from_scene(scene),
                                       spindle_speed=self._program.spindle_speed_rad_s)
        self._sim = None
        self._build(clamps, time=0.0)
        self._last = None
        self._wall = 0.0

    # ------------------------------------------------------------ building
    def _build(self, clamps, *, time: float) -> None:
        from brush_sim.dem.run import Simulation

        omega = self.follower.state.spindle_speed
        hub = 0.0 if self._sim is None else float(self._sim.state.hub_angle.numpy()[0])
        self._sim = Simulation(self.scene, device=self.device, clamps=clamps, program=self._program, hub_angle=hub,
                               sector=self.sector)
        sim = self._sim
        sim.sensors.set_time(time)
        sim.sensors.set_window(True)
        p = self.follower.state.position
        sim.driver.set_keyframes([time], [p])
        sim.workpiece.set_pose(p)
        sim.control.set_hub_speed(omega)
        self.clamps = clamps

    def rebuild(self, clamps) -> None:
        """Take a new tool pattern ``clamps`` = (positions (N, 3) [m], directions (N, 3)) in the
        brush_tool frame at hub angle 0; sim time, spindle speed and workpiece pose carry over."""
        self._build(clamps, time=self.sim_time)

    # ------------------------------------------------------------ properties
    @property
    def sim_time(self) -> float:
        """[s]"""
        return self._sim.sim_time

    @property
    def time_step(self) -> float:
        """[s]"""
        return self._sim.dt

    @property
    def simulation(self):
        return self._sim

    # ------------------------------------------------------------ commands
    def set_spindle_speed(self, omega_rad_s: float) -> None:
        why = self.follower.command_spindle_speed(omega_rad_s)
        if why:
            raise UserError(f"spindle speed command refused: {why}")

    def set_workpiece_target(self, position_m, velocity_m_s=None) -> None:
        """Workpiece origin target [m] in brush_tool (``position_m``), or a velocity [m/s] command
        when ``position_m`` is None. Refused (UserError) outside the workspace, as too large a
        jump, or when the plate would cut into the hub."""
        t = self.sim_time
        if position_m is None:
            if velocity_m_s is None:
                raise UserError("set_workpiece_target: give a position [m] or a velocity [m/s]")
            why = self.follower.command_twist(t, velocity_m_s)
        else:
            self._sim.check_clearance(position_m)
            why = self.follower.command_pose(t, position_m)
        if why:
            raise UserError(f"workpiece command refused: {why}")

    # ------------------------------------------------------------ running
    def advance(self, duration_s: float) -> TwinChunk:
        """Run ``duration_s`` of sim time; wrench samples of the span."""
        sim = self._sim
        if duration_s <= 0:
            return TwinChunk(times=np.zeros(0), force=np.zeros((0, 3)), torque=np.zeros((0, 3)), wall_time=0.0)
        t_end = self.sim_time + duration_s
        ts, fs, qs = [], [], []
        wall0 = _time.perf_counter()
        while self.sim_time < t_end - 0.5 * sim.dt:
            t0 = self.sim_time
            t1 = min(t_end, t0 + self.chunk_s)
            p0 = self.follower.state.position
            st = self.follower.advance_to(t1)
            sim.check_clearance(st.position)
            sim.driver.set_keyframes([t0, t1] if t1 > t0 else [t0], [p0, st.position] if t1 > t0 else [p0])
            sim.control.set_hub_speed(st.spindle_speed)
            t, f, q = sim.advance_steps(max(1, sim.steps_for(t1 - t0)))
            ts.append(t), fs.append(f), qs.append(q)
        wall = _time.perf_counter() - wall0
        self._wall += wall
        chunk = TwinChunk(times=np.concatenate(ts), force=np.concatenate(fs), torque=np.concatenate(qs),
                          wall_time=wall)
        self._last = chunk
        return chunk

    # ------------------------------------------------------------ outputs
    def _map(self, data, reset: bool):
        if data is None:
            return None
        g = self._sim.sensors.spec.grid
        if reset:
            self._sim.sensors.reset_window()
        return data, g.pitch, np.asarray(g.origin, dtype=float)

    def contact_map(self, *, reset: bool = False):
        """(mean normal force per node [N] (rows along workpiece z, cols along x), pitch [m],
        origin local (x, z) [m]) since the last reset, or None when the force map is off."""
        return self._map(self._sim.sensors.force_map_mean(), reset)

    def contact_frequency_map(self, *, reset: bool = False):
        """(element-element contact onsets per node [Hz], pitch [m], origin [m]) or None."""
        return self._map(self._sim.sensors.contact_frequency_map(), reset)

    def metrics(self) -> dict:
        """Mean forces of the last chunk [N], contact area [m^2] and pressures [Pa] of the map
        window, real-time factor, time step [s], effects in use."""
        from brush_sim.dem.sensors import contact_metrics

        sim = self._sim
        out = {"sim_time": self.sim_time, "time_step": sim.dt, "device": sim.device,
               "filament_count": sim.model.filament_count, "element_count": sim.model.element_count}
        if self._last is not None and len(self._last.times):
            out["mean_normal_force"] = float(-self._last.force[:, 1].mean())
            out["mean_tangential_force"] = float(self._last.force[:, 0].mean())
            out["real_time_factor"] = self._last.real_time_factor
        fmap = sim.sensors.force_map_mean()
        if fmap is not None:
            out.update({k: v for k, v in contact_metrics(fmap, sim.sensors.spec.grid.node_area).items()
                        if k in ("contact_area", "pressure_max", "pressure_mean")})
        out["contact_frequency"] = sim.sensors.contact_frequency()
        out["contact_slot_overflow"] = sim.sensors.counters()["slot_overflow"]
        out["effects"] = {k: v.on for k, v in sim.analysis.effects.items()}
        return out

    def filament_centerlines(self) -> np.ndarray:
        """(F, n + 1, 3) [m]: each filament's root point and its element end points, brush_tool frame."""
        from brush_sim.dem.analyzer import element_segments

        sim = self._sim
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
