"""Twin node: the DEM digital twin (:class:`brush_sim.twin.Twin`) as a ROS 2 node.

A worker thread advances the twin in chunks of ``chunk`` seconds of sim time so
the executor stays responsive. Before each chunk the workpiece target comes from
the live :class:`brush_sim.process.TargetFollower` (fed by ``robot/workpiece_pose``
or ``robot/workpiece_twist`` and ``spindle/speed_cmd``; limits from parameters)
or, with ``input:=program``, from the scene's own motion program. After each
chunk it publishes every wrench sample of the chunk (stamped with its sim time,
in order), ``/clock`` at the chunk end, and at their periods ``twin/metrics``,
the contact maps (+ MapMetaData, + rgb8 preview) and ``twin/filaments`` markers;
maps and markers are converted only while someone subscribes or the scene's
outputs ask for them. ``vision/clamps`` (transient local) can replace the tool
pattern (``use_clamps``): the twin is rebuilt between chunks.

Bad commands (NaN/inf, outside the workspace, a jump beyond ``max_jump``, a twist
above ``max_velocity``, a foreign frame, unusable clamps) are refused with a
throttled warning and a ``rejected/...`` entry in ``twin/metrics``; the node runs on.
"""

from __future__ import annotations

import inspect
import math
import sys
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from brush_msgs_py.contract import TOOL_FRAME, TOPICS, WORKPIECE_FRAME
from brush_msgs_py.stamps import to_stamp
from brush_msgs_py.metrics import RealTimeFactor, format_value
from brush_nodes.diagnostics import DiagnosticsPublisher, twin_report
from brush_nodes.lifecycle import AUTOSTART, ManagedNode, lifecycle_state
from brush_nodes.tf import TfPublisher
from brush_nodes.node_common import (RejectLog, diagnostic_status, make_publisher,
                                     make_subscription, node_kwargs, run_node, sim_seconds)
from brush_nodes.params import ParamSpec, declare

__all__ = ["TwinNode", "SPECS", "main"]

SPECS = (
    ParamSpec(name="scene", default="seed1_round_brush", read_only=True,
              description="scene file or packaged scene name"),
    ParamSpec(name="overrides", default=[], element=str, read_only=True,
              description="scene overrides 'a.b=value' (fidelity: model.elements_per_filament=8, ...)"),
    ParamSpec(name="fidelity", default="scene", choices=("scene", "coarse", "medium", "fine"),
              read_only=True,
              description="preset of scene.model applied before overrides: coarse = 4 elements per "
                          "filament and sphere contacts, medium = 10 elements, fine = 20 elements "
                          "(seed 1) with capsules; scene = as the scene file says"),
    ParamSpec(name="device", default="cpu", read_only=True,
              check=lambda v: None if v == "cpu" or v.startswith("cuda") else
              f"device = {v!r}: expected cpu, cuda or cuda:N",
              description="Warp device: cpu, cuda, cuda:N"),
    ParamSpec(name="input", default="pose", choices=("pose", "twist", "program"),
              description="workpiece motion: follow pose or twist commands, or the scene's program"),
    ParamSpec(name="chunk", default=0.001, low=1e-5, high=1.0, unit="s",
              description="sim time advanced per worker step (wrenches are published per chunk)"),
    ParamSpec(name="duration", default=0.0, low=0.0, high=1e6, unit="s",
              description="stop advancing at this sim time (0 = run on; program input: its duration)"),
    ParamSpec(name="sync_commands", default=False,
              description="wait (up to sync_timeout) for a command stamped at or after the chunk end"),
    ParamSpec(name="sync_timeout", default=1.0, low=0.0, high=60.0, unit="s",
              description="wall seconds a chunk waits for commands with sync_commands"),
    ParamSpec(name="real_time_factor_max", default=0.0, low=0.0, high=1e6,
              description="never run faster than this x real time (0 = as fast as possible)"),
    ParamSpec(name="max_velocity", default=1.0, low=1e-4, high=100.0, unit="m/s",
              description="workpiece speed limit of the live follower"),
    ParamSpec(name="max_acceleration", default=200.0, low=1e-3, high=1e6, unit="m/s^2",
              description="workpiece acceleration limit of the live follower"),
    ParamSpec(name="max_jump", default=0.01, low=1e-6, high=1.0, unit="m",
              description="a pose command further than this from the last one is refused"),
    ParamSpec(name="max_spindle_speed", default=1000.0, low=0.0, high=1e5, unit="rad/s",
              description="spindle speed commands above this are refused"),
    ParamSpec(name="extrapolation", default=0.0, low=0.0, high=1.0, unit="s",
              description="extrapolate the last pose command this long (0 = hold)"),
    ParamSpec(name="workspace_margin", default=0.05, low=0.0, high=10.0, unit="m",
              description="free space around the tool where the workpiece may be"),
    ParamSpec(name="metrics_period", default=0.01, low=1e-5, high=60.0, unit="s",
              description="sim-time period of twin/metrics"),
    ParamSpec(name="map_period", default=0.02, low=1e-5, high=60.0, unit="s",
              description="sim-time period of the contact maps"),
    ParamSpec(name="markers_period", default=0.05, low=1e-5, high=60.0, unit="s",
              description="sim-time period of twin/filaments"),
    ParamSpec(name="marker_stride", default=10, low=1, high=1_000_000,
              description="draw every n-th filament in twin/filaments"),
    ParamSpec(name="use_clamps", default=False,
              description="rebuild the tool from vision/clamps when a pattern arrives"),
    ParamSpec(name="wait_for_clamps", default=False, read_only=True,
              description="build the twin only once the first vision/clamps pattern arrived"),
    ParamSpec(name="publish_clock", default=True, description="publish /clock (sim time)"),
    ParamSpec(name="paused", default=False,
              description="hold sim time (the twin is built and answers, but does not advance)"),
    AUTOSTART,
)


FIDELITY: dict[str, list[str]] = {
    "scene": [],
    "coarse": ["model.elements_per_filament=4", "model.contact_geometry=sphere"],
    "medium": ["model.elements_per_filament=10"],
    "fine": ["model.elements_per_filament=20", "model.contact_geometry=capsule"],
}
"""Fidelity presets of the twin node (scene overrides applied before the ``overrides`` parameter)."""


def _quat_ok(q: Any) -> str | None:
    v = np.array([q.x, q.y, q.z, q.w], float)
    if not np.all(np.isfinite(v)):
        return f"orientation {tuple(v)} is not finite"
    n = float(np.linalg.norm(v))
    if abs(n - 1.0) > 1e-3:
        return f"orientation {tuple(np.round(v, 6))} is not a unit quaternion (norm {n:.6g})"
    return None


class TwinNode(ManagedNode):
    """The twin node, a managed node (brush_nodes.lifecycle): configure builds the twin in the
    worker, activate advances it, deactivate holds sim time, cleanup frees it.
    ``twin_factory(scene, device=..., clamps=..., **kw)`` builds the twin
    (default :class:`brush_sim.twin.Twin`; tests pass a stand-in)."""

    def __init__(self, *, name: str = "twin", twin_factory: Callable[..., Any] | None = None,
                 **kwargs: Any):
        super().__init__(name, **node_kwargs(**kwargs))
        from brush_sim.process import (MotionLimits, TargetFollower, program_from_scene,
                                       workspace_from_scene)
        from brush_sim.scene import load_scene

        self.params = p = declare(self, SPECS)
        self.rejects = RejectLog(self.get_logger())
        self.scene = load_scene(p.scene, overrides=FIDELITY[p.fidelity] + list(p.overrides))
        self.program = program_from_scene(self.scene)
        self.workspace = workspace_from_scene(self.scene, margin=p.workspace_margin)
        self._limits = lambda: MotionLimits(
            max_velocity=p.max_velocity, max_acceleration=p.max_acceleration,
            max_jump=p.max_jump, max_spindle_speed=max(p.max_spindle_speed, 1e-9),
            extrapolation=p.extrapolation)
        self._new_follower = lambda: TargetFollower(  # noqa: E731 (again at lifecycle cleanup)
            position=self.program.position(0.0), limits=self._limits(), workspace=self.workspace,
            spindle_speed=self.program.spindle_speed_rad_s)
        self.follower = self._new_follower()
        for key in ("max_velocity", "max_acceleration", "max_jump", "max_spindle_speed",
                    "extrapolation"):
            p.on_change(key, lambda _v: self._update_limits())
        self._factory = twin_factory
        self.twin: Any = None
        self.error: str | None = None
        self._lock = threading.Lock()  # follower + pending clamps
        self._cmd = threading.Condition(self._lock)
        self._last_cmd_stamp = -math.inf
        self._pending_clamps: tuple[np.ndarray, np.ndarray] | None = None
        self._stop = threading.Event()
        self.ready = threading.Event()
        self.chunks = 0
        self.samples_published = 0
        self._next = {"metrics": 0.0, "map": 0.0, "markers": 0.0}
        self._grid_sent: dict[str, tuple] = {}
        self.rtf_meter = RealTimeFactor()  # the one real-time factor (brush_msgs_py.metrics)
        self.rtf = float("nan")
        self.last_state = self.follower.state
        self._make_io()
        self.tf = TfPublisher(self)  # /tf, /tf_static where tf2_msgs is installed (brush_nodes.tf)
        self.diag = DiagnosticsPublisher(self, what="twin", hardware_id=self.scene.name,
                                         collect=lambda: twin_report(self))
        self._worker: threading.Thread | None = None
        self._starting = True
        self.autostart()  # configure + activate unless autostart:=false
        self._starting = False

    # -- lifecycle (brush_nodes.lifecycle)
    def configure_node(self) -> str | None:
        """Start the worker, which builds the twin (after the first clamps with wait_for_clamps);
        outside start-up, wait for the build and fail the transition if it failed."""
        self._stop.clear()
        self.ready.clear()
        self.error = None
        self._worker = threading.Thread(target=self._run, name="twin-worker", daemon=True)
        self._worker.start()
        if self._starting or self.params.wait_for_clamps:
            return None
        while not self.ready.wait(0.1):
            if not self._worker.is_alive():
                break
        return self.error

    def cleanup_node(self) -> str | None:
        """Stop the worker and free the twin; counters, rejections and the follower start afresh."""
        self.close()
        with self._lock:
            self.twin, self.error, self._pending_clamps = None, None, None
            self.follower = self._new_follower()
            self._last_cmd_stamp = -math.inf
        self.rejects.clear()
        self.chunks = self.samples_published = 0
        self._next = {"metrics": 0.0, "map": 0.0, "markers": 0.0}
        self._grid_sent = {}
        self.rtf_meter, self.rtf = RealTimeFactor(), float("nan")
        self.ready.clear()
        return None

    def paused_now(self) -> bool:
        """True while sim time is held: the ``paused`` parameter, or not in the active state."""
        return self.params.paused or not self.active

    # -- ROS interface
    def _make_io(self) -> None:
        pub = lambda key: make_publisher(self, key)  # noqa: E731
        self.wrench_pub, self.clock_pub, self.metrics_pub = pub("wrench"), pub("clock"), pub("metrics")
        self.map_pub, self.map_info_pub = pub("contact_map"), pub("contact_map_info")
        self.preview_pub = pub("contact_map_preview")
        self.freq_pub, self.freq_info_pub = pub("contact_frequency"), pub("contact_frequency_info")
        self.markers_pub = pub("filaments")
        # deep local queues: commands arrive in bursts (a robot streaming ahead of sim time)
        make_subscription(self, "workpiece_pose", self._on_pose, depth=10000)
        make_subscription(self, "workpiece_twist", self._on_twist, depth=10000)
        make_subscription(self, "spindle_speed_cmd", self._on_spindle)
        make_subscription(self, "clamps", self._on_clamps)

    def _update_limits(self) -> None:
        with self._lock:
            self.follower.limits = self._limits()

    def _frame_ok(self, source: str, frame: str) -> bool:
        if frame not in ("", TOOL_FRAME):
            self.rejects.reject(source, f"frame_id {frame!r}; expected {TOOL_FRAME!r}")
            return False
        return True

    def _on_pose(self, msg: Any) -> None:
        src = TOPICS["workpiece_pose"].name
        if self.params.input != "pose" or not self._frame_ok(src, msg.header.frame_id):
            return
        if (why := _quat_ok(msg.pose.orientation)) is not None:
            self.rejects.reject(src, why)
            return
        pos = msg.pose.position
        self._command(src, sim_seconds(msg.header.stamp), self.follower.command_pose, [pos.x, pos.y, pos.z])

    def _on_twist(self, msg: Any) -> None:
        src = TOPICS["workpiece_twist"].name
        if self.params.input != "twist" or not self._frame_ok(src, msg.header.frame_id):
            return
        lin = msg.twist.linear
        self._command(src, sim_seconds(msg.header.stamp), self.follower.command_twist, [lin.x, lin.y, lin.z])

    def _command(self, src: str, stamp: float, command, value: list[float]) -> None:
        """Hand a pose or twist command to the follower; wake a waiting chunk, or record the refusal."""
        with self._cmd:
            why = command(stamp, value)
            if why is None:
                self._last_cmd_stamp = max(self._last_cmd_stamp, stamp)
                self._cmd.notify_all()
        if why:
            self.rejects.reject(src, why)

    def _on_spindle(self, msg: Any) -> None:
        with self._lock:
            why = self.follower.command_spindle_speed(msg.data)
        if why:
            self.rejects.reject(TOPICS["spindle_speed_cmd"].name, why)

    def _on_clamps(self, msg: Any) -> None:
        if not self.params.use_clamps and (self.twin is not None or not self.params.wait_for_clamps):
            return
        from brush_msgs_py.geometry import pose_array_to_numpy, quaternions_to_directions

        try:
            pos, quat = pose_array_to_numpy(msg)
            if len(pos) == 0:
                raise ValueError("the clamp pattern is empty")
            if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(quat))):
                raise ValueError("non-finite clamp position or orientation")
            dirs = quaternions_to_directions(quat)
        except ValueError as exc:
            self.rejects.reject(TOPICS["clamps"].name, str(exc))
            return
        with self._lock:
            self._pending_clamps = (pos, dirs)
        self.get_logger().info(f"clamp pattern with {len(pos)} clamps received; rebuilding the tool")

    # -- worker
    def _build_twin(self, clamps: Any = None) -> Any:
        factory = self._factory
        if factory is None:
            from brush_sim.twin import Twin as factory
        kw: dict[str, Any] = {"device": self.params.device, "clamps": clamps}
        params = inspect.signature(factory).parameters
        if "limits" in params:
            # The node's follower applies the limits; the twin's own follower gets permissive ones
            # and exact stamped poses (see _apply_target), so it adds no second lag.
            from brush_sim.process import MotionLimits

            kw["limits"] = MotionLimits(max_velocity=100.0, max_acceleration=1e7, max_jump=1.0,
                                        max_spindle_speed=1e5, max_spindle_acceleration=1e9)
        if "chunk_s" in params:
            kw["chunk_s"] = self.params.chunk
        return factory(self.scene, **kw)

    def _first_clamps(self) -> Any:
        """With wait_for_clamps: block until a pattern arrives (or the node stops)."""
        if not self.params.wait_for_clamps:
            return None
        self.get_logger().info("waiting for a clamp pattern on vision/clamps")
        while not self._stop.is_set():
            with self._lock:
                clamps, self._pending_clamps = self._pending_clamps, None
            if clamps is not None:
                return clamps
            self._stop.wait(0.05)
        return None

    def _run(self) -> None:
        try:
            clamps = self._first_clamps()
            if self._stop.is_set():
                return
            self.twin = self._build_twin(clamps)
            self.ready.set()
            self.get_logger().info(
                f"twin ready: scene {self.scene.name}, device {self.params.device}, "
                f"dt {self.twin.time_step:.3e} s, chunk {self.params.chunk:g} s, input {self.params.input}")
            self._publish_clock(self.twin.sim_time)  # sim-time followers can start commanding
            self.tf.send_static(thickness=self.scene.workpiece.thickness)
            while not self._stop.is_set():
                held = self.paused_now()  # paused, or not active (lifecycle)
                if held:
                    self.rtf_meter.pause()
                else:
                    self.rtf_meter.start(self.twin.sim_time)
                if held or not self._step():
                    self._stop.wait(0.05)
        except Exception as exc:  # keep the node alive; report the failure in the metrics
            self.error = f"{type(exc).__name__}: {exc}"
            self.get_logger().error(f"twin worker stopped: {self.error}")
            self._publish_metrics(force=True)
            self.ready.set()

    def _end_time(self) -> float:
        p = self.params
        if p.duration > 0:
            return p.duration
        return self.program.duration if p.input == "program" else math.inf

    def _step(self) -> bool:
        """Advance one chunk; False when there is nothing to do (duration reached)."""
        twin, p = self.twin, self.params
        with self._lock:
            clamps, self._pending_clamps = self._pending_clamps, None
        if clamps is not None:
            twin.rebuild(clamps)
        t0 = twin.sim_time
        # Chunk ends on the grid k * chunk, so whole-step rounding (sim time within dt/2 of a
        # requested end) never accumulates over chunks.
        k = math.floor((t0 + 0.5 * twin.time_step) / p.chunk) + 1
        t_end = min(k * p.chunk, self._end_time())
        if t_end - t0 < 0.5 * twin.time_step:
            return False
        h = t_end - t0
        if p.input == "program":
            p0, p1 = self.program.position(t0), self.program.position(t_end)
            omega = float(self.program.spindle_speed(t0))
            self.last_state = None
        else:
            self._wait_for_commands(t_end)
            with self._lock:
                s0 = self.follower.advance_to(t0) if self.follower.time < t0 else self.follower.state
                s1 = self.follower.advance_to(t_end)
            p0, p1, omega = s0.position, s1.position, s1.spindle_speed
            self.last_state = s1
        twin.set_spindle_speed(omega)
        self._apply_target(twin, t0, t_end, np.asarray(p0, float), np.asarray(p1, float))
        chunk = twin.advance(h)
        self.chunks += 1
        self._publish_chunk(chunk, twin.sim_time)
        self._throttle()
        return True

    def _apply_target(self, twin: Any, t0: float, t1: float, p0: np.ndarray, p1: np.ndarray) -> None:
        """Hand the followed motion of [t0, t1] to the twin.

        A twin with its own follower (brush_sim.twin.Twin) gets the end pose stamped t1, which
        it interpolates linearly from where it is (exact: its limits are permissive); otherwise
        the contract call ``set_workpiece_target(p0, (p1 - p0) / (t1 - t0))``.
        """
        follower = getattr(twin, "follower", None)
        if follower is None:
            twin.set_workpiece_target(p0, (p1 - p0) / (t1 - t0))
            return
        sim = getattr(twin, "simulation", None)
        if sim is not None and hasattr(sim, "check_clearance"):
            sim.check_clearance(p1)  # UserError: the plate would cut into the hub
        why = follower.command_pose(t1, p1)
        if why is not None:
            raise RuntimeError(f"the twin refused the followed pose at {t1:.9f} s: {why}")

    def _wait_for_commands(self, t_end: float) -> None:
        p = self.params
        if not p.sync_commands:
            return
        deadline = time.monotonic() + p.sync_timeout
        next_clock = time.monotonic() + 0.2
        with self._cmd:
            while self._last_cmd_stamp < t_end - 1e-12 and not self._stop.is_set():
                now = time.monotonic()
                left = deadline - now
                if left <= 0:
                    self.rejects.reject("sync", f"no command stamped >= {t_end:.6f} s within "
                                        f"{p.sync_timeout:g} s; holding the last one")
                    return
                if now >= next_clock:  # a commander that started late needs a /clock to start
                    self._publish_clock(self.twin.sim_time)
                    next_clock = now + 0.2
                self._cmd.wait(min(left, 0.05))

    def _throttle(self) -> None:
        cap, meter = self.params.real_time_factor_max, self.rtf_meter
        meter.update(self.twin.sim_time)
        if cap > 0 and meter.sim_seconds / cap > meter.wall_seconds:
            self._stop.wait(meter.sim_seconds / cap - meter.wall_seconds)
        self.rtf = meter.value

    # -- outputs
    def _publish_chunk(self, chunk: Any, t_end: float) -> None:
        from brush_msgs_py.geometry import wrench_to_msg

        times = np.asarray(chunk.times, float)
        force, torque = np.asarray(chunk.force, float), np.asarray(chunk.torque, float)
        for t, f, m in zip(times, force, torque):
            self.wrench_pub.publish(wrench_to_msg(f, m, stamp=int(round(t * 1e9))))
        self.samples_published += len(times)
        if self.tf.enabled:
            pos = self.last_state.position if self.last_state is not None else self.program.position(t_end)
            self.tf.send_workpiece(pos, self.program.orientation_xyzw, stamp_ns=int(round(t_end * 1e9)))
        self._publish_clock(t_end)
        self._periodic(t_end)

    def _publish_clock(self, t: float) -> None:
        if self.params.publish_clock:
            from rosgraph_msgs.msg import Clock

            self.clock_pub.publish(Clock(clock=to_stamp(int(round(t * 1e9)))))

    def _due(self, key: str, t: float, period: float) -> bool:
        if t + 1e-12 >= self._next[key]:
            self._next[key] = t + period
            return True
        return False

    def _periodic(self, t: float) -> None:
        p, out = self.params, self.scene.outputs
        if self._due("metrics", t, p.metrics_period):
            self._publish_metrics()
        wants_map = (self.map_pub.get_subscription_count() + self.preview_pub.get_subscription_count()
                     + self.freq_pub.get_subscription_count()) > 0
        if (wants_map or out.force_map or out.contact_frequency) and self._due("map", t, p.map_period):
            self._publish_maps(t)
        if self.markers_pub.get_subscription_count() > 0 and self._due("markers", t, p.markers_period):
            self._publish_markers(t)

    def _publish_maps(self, t: float) -> None:
        from brush_msgs_py.geometry import GridInfo, map_metadata
        from brush_msgs_py.image import array_to_image, colormap_rgb8

        stamp = int(round(t * 1e9))
        for key, getter, pub, info_pub in (
                ("contact_map", self.twin.contact_map, self.map_pub, self.map_info_pub),
                ("contact_frequency", self.twin.contact_frequency_map, self.freq_pub,
                 self.freq_info_pub)):
            got = getter()
            if got is None:
                continue
            arr, pitch, origin = got
            arr = np.asarray(arr, np.float32)
            o = tuple(float(v) for v in np.ravel(origin))
            o3 = (o[0], o[1], 0.0) if len(o) == 2 else o[:3]
            grid = (arr.shape, float(pitch), o3)
            if self._grid_sent.get(key) != grid:
                info = GridInfo(resolution=float(pitch), width=arr.shape[1], height=arr.shape[0],
                                origin=o3, load_time_ns=stamp)
                info_pub.publish(map_metadata(info))
                self._grid_sent[key] = grid
            pub.publish(array_to_image(arr, "32FC1", stamp=stamp, frame_id=WORKPIECE_FRAME))
            if key == "contact_map" and self.preview_pub.get_subscription_count() > 0:
                rgb, _, vmax = colormap_rgb8(arr)
                self.map_vmax = vmax
                self.preview_pub.publish(array_to_image(rgb, "rgb8", stamp=stamp,
                                                        frame_id=WORKPIECE_FRAME))

    def _publish_markers(self, t: float) -> None:
        from geometry_msgs.msg import Point
        from visualization_msgs.msg import Marker, MarkerArray

        lines = np.asarray(self.twin.filament_centerlines(), float)[::self.params.marker_stride]
        m = Marker(type=Marker.LINE_LIST, action=Marker.ADD, ns="filaments", id=0)
        m.header.stamp = to_stamp(int(round(t * 1e9)))
        m.header.frame_id = TOOL_FRAME
        m.pose.orientation.w = 1.0
        m.scale.x = float(self.scene.tool.filament_diameter)
        m.color.r, m.color.g, m.color.b, m.color.a = 0.9, 0.6, 0.1, 1.0
        seg = np.concatenate([lines[:, :-1, None, :], lines[:, 1:, None, :]], axis=2).reshape(-1, 3)
        m.points = [Point(x=x, y=y, z=z) for x, y, z in seg.tolist()]
        self.markers_pub.publish(MarkerArray(markers=[m]))

    def metric_values(self) -> list[tuple[str, str]]:
        """Key/values of twin/metrics (keys: brush_msgs_py.metrics): the twin's metrics, follower
        state, the node's real-time factor, rejections."""
        vals: list[tuple[str, str]] = []
        if self.twin is not None:
            m = {**self.twin.metrics(), "sim_time": f"{self.twin.sim_time:.9f}", "chunks": self.chunks,
                 "real_time_factor": self.rtf}
            vals += [(str(k), format_value(v)) for k, v in sorted(m.items())]
        s = self.last_state
        if s is not None:
            vals += [("workpiece_position_m", " ".join(f"{c:.9f}" for c in s.position)),
                     ("workpiece_velocity_m_s", " ".join(f"{c:.6f}" for c in s.velocity)),
                     ("spindle_speed_rad_s", f"{s.spindle_speed:.6g}"), ("input_mode", s.mode)]
        if hasattr(self, "map_vmax"):
            vals.append(("contact_map_preview_vmax_N", f"{self.map_vmax:.6g}"))
        if self.error:
            vals.append(("error", self.error))
        vals.append(("lifecycle_state", lifecycle_state(self)))
        return vals + self.rejects.values()

    def _publish_metrics(self, force: bool = False) -> None:
        from diagnostic_msgs.msg import DiagnosticArray

        arr = DiagnosticArray()
        t = self.twin.sim_time if self.twin is not None else 0.0
        arr.header.stamp = to_stamp(int(round(t * 1e9)))
        level, msg, values = twin_report(self)
        arr.status = [diagnostic_status(name=f"{self.get_name()}: twin", hardware_id=self.scene.name,
                                        level=level, message=msg, values=values)]
        self.metrics_pub.publish(arr)

    def close(self) -> None:
        """Stop the worker after its current chunk (waits at most 60 s)."""
        self._stop.set()
        with self._cmd:
            self._cmd.notify_all()
        if self._worker is not None:
            self._worker.join(timeout=60.0)


def main(args: list[str] | None = None) -> int:
    """Console script ``brush-twin [--ros-args ...]``."""
    return run_node(lambda: TwinNode(), args, threads=3)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
