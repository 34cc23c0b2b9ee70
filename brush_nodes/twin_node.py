"""Twin node: the digital twin (:class:`brush_sim.twin.Twin`) as a ROS 2 node.

A worker thread advances the twin in chunks of ``chunk`` seconds so the executor stays
responsive. Commands (``robot/workpiece_pose`` or ``robot/workpiece_twist``, ``spindle/speed_cmd``)
go to the twin's one follower (``brush_sim.follower.TargetFollower``, limits from parameters);
with ``input:=program`` the scene's own program is fed to it instead. After each chunk the node
publishes every wrench sample of the chunk (in order, stamped on the twin's time base), ``/clock``
at the chunk end (sim time only), and at their periods ``twin/metrics``, the contact maps (+
MapMetaData, + rgb8 preview) and ``twin/filaments`` markers; maps and markers are converted only
while someone subscribes or the scene's outputs ask for them. ``vision/clamps`` (transient local)
can replace the tool pattern (``use_clamps``): the twin is rebuilt between chunks.

Time base (brush_sim.timebase): with ``use_sim_time`` true the twin is the sim clock (free
running, capped by ``real_time_factor_max``, or waiting for commands with ``sync_commands``);
with ``use_sim_time`` false it advances paced by the wall clock from the moment it is ready and
stamps everything in wall time; a chunk whose wrench goes out more than one chunk after its end
is a missed deadline (counted). A command stamped on the other base or more than
``stamp_tolerance`` from the twin's clock is refused, naming both clocks.

Bad commands (NaN/inf, outside the workspace, a jump beyond ``max_jump``, a twist above
``max_velocity``, a foreign frame, a stamp on another time base, unusable clamps) are refused with
a throttled warning and a ``rejected/...`` entry in ``twin/metrics``; the node runs on. Input that
is only partly used (a twist while ``input`` is pose, an orientation other than the program's,
which the follower ignores) is reported once and counted under ``ignored/...``.
"""

from __future__ import annotations

import math
import sys
import threading
import time
from collections import deque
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
                                     make_subscription, node_kwargs, run_node)
from brush_nodes.params import ParamSpec, declare

__all__ = ["TwinNode", "SPECS", "main"]

SPECS = (
    ParamSpec(name="scene", default="seed1_round_brush", read_only=True,
              description="scene file or packaged scene name"),
    ParamSpec(name="overrides", default=[], element=str, read_only=True,
              description="scene overrides 'a.b=value' (fidelity: model.elements_per_filament=8, ...)"),
    ParamSpec(name="fidelity", default="realtime",
              choices=("realtime", "scene", "coarse", "medium", "fine"), read_only=True,
              description="realtime = the reduced-order model (ready in seconds, keeps up with the "
                          "wall clock); DEM: preset of scene.model applied before overrides: coarse "
                          "= 4 elements per filament and sphere contacts, medium = 10 elements, "
                          "fine = 20 elements (seed 1) with capsules; scene = as the scene file says"),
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
              description="sim time: never run faster than this x real time (0 = as fast as "
                          "possible); the wall clock paces at 1"),
    ParamSpec(name="stamp_tolerance", default=1.0, low=1e-6, high=1e6, unit="s",
              description="a command stamped further than this from the twin's clock (or on the "
                          "other time base: sim vs wall) is refused"),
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
    ParamSpec(name="publish_clock", default=True,
              description="publish /clock (sim time base only: on the wall clock there is none)"),
    ParamSpec(name="paused", default=False,
              description="hold sim time (the twin is built and answers, but does not advance)"),
    AUTOSTART,
)


SWITCH_INTERVAL = 5e-4
"""[s] Python's thread switch interval on the wall clock (default 5 ms): the worker's numpy work holds
the interpreter between switches, and at 5 ms the executor thread took 1 kHz commands too slowly
(delivery p50 0.8 s, a third refused beyond stamp_tolerance in `bench live`; at 0.5 ms: 6 ms, none)."""
CATCH_UP = 100
"""Most chunks one worker step advances on the wall clock when the twin is behind it."""
ORIENTATION_TOLERANCE = 1e-3
"""[rad] a commanded orientation further than this from the program's is reported as ignored."""


def _quat_ok(q: Any) -> str | None:
    v = (q.x, q.y, q.z, q.w)  # plain floats: this runs for every command (1 kHz)
    if not all(math.isfinite(c) for c in v):
        return f"orientation {v} is not finite"
    n = math.sqrt(sum(c * c for c in v))
    if abs(n - 1.0) > 1e-3:
        return f"orientation {tuple(round(c, 6) for c in v)} is not a unit quaternion (norm {n:.6g})"
    return None


def _quat_angle(a: Any, b: Any) -> float:
    """Angle [rad] between two unit quaternions (x, y, z, w)."""
    d = abs(sum(x * y for x, y in zip(a, b)))
    return 2.0 * math.acos(min(1.0, d))


class NoticeLog:
    """Input that is only partly used: counted per kind, reported once (the first time)."""

    def __init__(self, logger: Any):
        self._logger = logger
        self._lock = threading.Lock()
        self.counts: dict[str, int] = {}
        self.last: dict[str, str] = {}

    def note(self, kind: str, what: str) -> None:
        with self._lock:
            first = kind not in self.counts
            self.counts[kind] = self.counts.get(kind, 0) + 1
            self.last[kind] = what
        if first:
            self._logger.warning(f"{what} (reported once; counted under ignored/{kind} in twin/metrics)")

    def values(self) -> list[tuple[str, str]]:
        with self._lock:
            out = []
            for kind in sorted(self.counts):
                out += [(f"ignored/{kind}", str(self.counts[kind])), (f"ignored/{kind}/what", self.last[kind])]
            return out


class TwinNode(ManagedNode):
    """The twin node, a managed node (brush_nodes.lifecycle): configure builds the twin's backend in
    the worker, activate advances it, deactivate holds its time, cleanup frees it.
    ``backend_factory(scene, *, clamps, hub_angle)`` builds the twin's backend instead of the
    ``fidelity`` level (tests pass a stand-in that satisfies :class:`brush_sim.twin.Backend`)."""

    def __init__(self, *, name: str = "twin", backend_factory: Callable[..., Any] | None = None,
                 **kwargs: Any):
        super().__init__(name, **node_kwargs(**kwargs))
        from brush_sim.motion import program_from_scene
        from brush_sim.scene import load_scene
        from brush_sim.timebase import TimeBase
        from brush_sim.twin import Twin, fidelity_overrides

        self.params = p = declare(self, SPECS)
        self.rejects = RejectLog(self.get_logger())
        self.notices = NoticeLog(self.get_logger())
        self.scene = load_scene(p.scene, overrides=fidelity_overrides(p.fidelity) + list(p.overrides))
        self.program = program_from_scene(self.scene)
        self.wall_clock = not bool(self.get_parameter("use_sim_time").value)
        if self.wall_clock and sys.getswitchinterval() > SWITCH_INTERVAL:
            sys.setswitchinterval(SWITCH_INTERVAL)  # process-wide: command intake beside the worker
        self.timebase = TimeBase(kind="sim", tolerance=p.stamp_tolerance)
        # the one follower of the session is the twin's; its backend is built on the worker thread
        self._new_twin = lambda: Twin(  # noqa: E731 (again at lifecycle cleanup)
            self.scene, fidelity=p.fidelity, device=p.device, limits=self._limits(),
            workspace_margin=p.workspace_margin, chunk_s=p.chunk, backend=backend_factory, build=False,
            log=self.get_logger().info)
        self.twin = self._new_twin()
        for key in ("max_velocity", "max_acceleration", "max_jump", "max_spindle_speed",
                    "extrapolation"):
            p.on_change(key, lambda _v: self._update_limits())
        self.error: str | None = None
        self._lock = threading.Lock()  # command stamps + pending clamps (the twin locks its follower)
        self._cmd = threading.Condition(self._lock)
        self._last_cmd_stamp = -math.inf
        self._pending_clamps: tuple[np.ndarray, np.ndarray] | None = None
        self._stop = threading.Event()
        self.ready = threading.Event()
        self.chunks = 0
        self.samples_published = 0
        self.missed_deadlines = 0
        self._delays: deque[int] = deque(maxlen=100_000)  # wall clock: arrival - stamp of commands [ns]
        self.lag = 0.0  #: [s] wall clock: how far the last published chunk end was behind its deadline
        self._next = {"metrics": 0.0, "map": 0.0, "markers": 0.0}
        self._grid_sent: dict[str, tuple] = {}
        self._wall0: float | None = None  # [s] monotonic time of twin time 0 (wall clock)
        self.rtf_meter = RealTimeFactor()  # the one real-time factor (brush_msgs_py.metrics)
        self.rtf = float("nan")
        self.last_state = self.twin.state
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
        from brush_sim.timebase import TimeBase

        self.close()
        with self._lock:
            self.twin, self.error, self._pending_clamps = self._new_twin(), None, None
            self._last_cmd_stamp = -math.inf
            self.timebase = TimeBase(kind="sim", tolerance=self.params.stamp_tolerance)
            self._wall0 = None
        self.rejects.clear()
        self.chunks = self.samples_published = self.missed_deadlines = 0
        self._delays.clear()
        self._next = {"metrics": 0.0, "map": 0.0, "markers": 0.0}
        self._grid_sent = {}
        self.rtf_meter, self.rtf = RealTimeFactor(), float("nan")
        self.ready.clear()
        return None

    def paused_now(self) -> bool:
        """True while sim time is held: the ``paused`` parameter, or not in the active state."""
        return self.params.paused or not self.active

    @property
    def follower(self) -> Any:
        """The twin's follower (brush_sim.follower.TargetFollower)."""
        return self.twin.follower

    def _limits(self) -> Any:
        from brush_sim.follower import MotionLimits

        p = self.params
        return MotionLimits(max_velocity=p.max_velocity, max_acceleration=p.max_acceleration,
                            max_jump=p.max_jump, max_spindle_speed=max(p.max_spindle_speed, 1e-9),
                            extrapolation=p.extrapolation)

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
        self.twin.set_limits(self._limits())

    def _frame_ok(self, source: str, frame: str) -> bool:
        if frame not in ("", TOOL_FRAME):
            self.rejects.reject(source, f"frame_id {frame!r}; expected {TOOL_FRAME!r}")
            return False
        return True

    def _on_pose(self, msg: Any) -> None:
        src = TOPICS["workpiece_pose"].name
        if self.params.input != "pose":
            self.notices.note("pose_while_" + self.params.input,
                              f"{src}: a pose command while input is {self.params.input!r} is ignored")
            return
        if not self._frame_ok(src, msg.header.frame_id):
            return
        o = msg.pose.orientation
        if (why := _quat_ok(o)) is not None:
            self.rejects.reject(src, why)
            return
        want = self.program.orientation_xyzw
        angle = _quat_angle((o.x, o.y, o.z, o.w), want)
        if angle > ORIENTATION_TOLERANCE:
            self.notices.note("orientation", f"{src}: orientation {tuple(round(v, 6) for v in (o.x, o.y, o.z, o.w))} "
                              f"is {math.degrees(angle):.3g} deg from the workpiece's fixed orientation "
                              f"{tuple(round(v, 6) for v in want)}: the follower moves the plate by "
                              "translation only and ignores it")
        pos = msg.pose.position
        self._command(src, msg.header.stamp, self.twin.command_pose, [pos.x, pos.y, pos.z])

    def _on_twist(self, msg: Any) -> None:
        src = TOPICS["workpiece_twist"].name
        if self.params.input != "twist":
            self.notices.note("twist_while_" + self.params.input,
                              f"{src}: a twist command while input is {self.params.input!r} is ignored "
                              "(set input:=twist to follow twists)")
            return
        if not self._frame_ok(src, msg.header.frame_id):
            return
        lin = msg.twist.linear
        self._command(src, msg.header.stamp, self.twin.command_twist, [lin.x, lin.y, lin.z])

    def _command(self, src: str, stamp_msg: Any, command, value: list[float]) -> None:
        """Check the stamp's time base, hand a pose or twist command to the twin's follower; wake a
        waiting chunk, or record the refusal."""
        stamp_ns = int(stamp_msg.sec) * 10**9 + int(stamp_msg.nanosec)
        with self._cmd:
            if self.wall_clock and not self.ready.is_set():
                why = f"the twin is not ready yet (building the {self.params.fidelity} level)"
            else:
                why = self.timebase.check(stamp_ns, self._clock_now())
            if why is None:
                if self.wall_clock:
                    self._delays.append(time.time_ns() - stamp_ns)
                stamp = self.timebase.to_twin(stamp_ns)
                why = command(stamp, value)
                if why is None:
                    self._last_cmd_stamp = max(self._last_cmd_stamp, stamp)
                    self._cmd.notify_all()
        if why:
            self.rejects.reject(src, why)

    def command_delay_ms(self, percentile: float) -> float:
        """Wall clock: a percentile of arrival time - stamp of the accepted commands [ms] (the last
        100,000); NaN before any or on sim time."""
        with self._lock:
            d = np.array(self._delays, dtype=np.float64)
        return float(np.percentile(d, percentile)) * 1e-6 if len(d) else float("nan")

    def _clock_now(self) -> float:
        """The twin's clock now [s, twin time]: sim time reached, or the wall clock since the origin."""
        if self.wall_clock and self._wall0 is not None:
            return time.monotonic() - self._wall0
        return self.twin.sim_time

    def _on_spindle(self, msg: Any) -> None:
        why = self.twin.command_spindle_speed(msg.data)
        if why:
            self.rejects.reject(TOPICS["spindle_speed_cmd"].name, why)

    def _on_clamps(self, msg: Any) -> None:
        if not self.params.use_clamps and (self.ready.is_set() or not self.params.wait_for_clamps):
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
        from brush_sim.timebase import TimeBase

        try:
            clamps = self._first_clamps()
            if self._stop.is_set():
                return
            self.twin.build(clamps)
            with self._lock:
                self._wall0 = time.monotonic()  # wall clock: twin time t is due at _wall0 + t
                if self.wall_clock:  # twin time t is wall stamp origin + t from now on
                    origin = time.time_ns() - int(round(self.twin.sim_time * 1e9))
                    self.timebase = TimeBase(kind="wall", origin_ns=origin, tolerance=self.params.stamp_tolerance)
                    self._wall0 -= self.twin.sim_time
            self.ready.set()
            self.get_logger().info(
                f"twin ready: scene {self.scene.name}, fidelity {self.params.fidelity}, device "
                f"{self.params.device}, dt {self.twin.time_step:.3e} s, chunk {self.params.chunk:g} s, "
                f"input {self.params.input}, time base {self.timebase.label}")
            if self.wall_clock and self.params.sync_commands:
                self.get_logger().warning("sync_commands has no effect on the wall clock (the twin is "
                                          "paced by it)")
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
        # Chunk ends on the grid k * chunk, so whole-step rounding (twin time within dt/2 of a
        # requested end) never accumulates over chunks.
        k = math.floor((t0 + 0.5 * twin.time_step) / p.chunk) + 1
        t_end = min(k * p.chunk, self._end_time())
        if t_end - t0 < 0.5 * twin.time_step:
            return False
        if self.wall_clock:  # the chunk is computed once the wall clock has passed its end
            now = time.monotonic() - self._wall0
            if t_end > now:
                self._stop.wait(t_end - now)
                return True
            # behind the wall clock: catch up in one call (up to CATCH_UP chunks), whose fixed costs
            # are paid once
            k_now = math.floor((now + 0.5 * twin.time_step) / p.chunk)
            t_end = min(max(t_end, min(k_now, k + CATCH_UP - 1) * p.chunk), self._end_time())
        elif p.input != "program":
            self._wait_for_commands(t_end)
        if p.input == "program":  # the program through the same follower, one pose per chunk end
            why = twin.command_pose(t_end, self.program.position(t_end))
            if why:
                raise RuntimeError(f"the program's pose at {t_end:.9f} s was refused: {why}")
        twin.chunk_s = t_end - t0 if self.wall_clock else p.chunk  # one backend call per step
        chunk = twin.advance_to(t_end)  # the twin locks its follower, not the backend's work
        self.last_state = twin.state
        self.chunks += 1
        self._publish_chunk(chunk, twin.sim_time)
        if self.wall_clock:
            self.lag = (time.monotonic() - self._wall0) - twin.sim_time
            if self.lag > p.chunk:
                self.missed_deadlines += 1
        self._throttle()
        return True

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
        if cap > 0 and not self.wall_clock and meter.sim_seconds / cap > meter.wall_seconds:
            self._stop.wait(meter.sim_seconds / cap - meter.wall_seconds)
        self.rtf = meter.value

    def _stamp_ns(self, t: float) -> int:
        """Stamp [ns] of twin time ``t`` [s] on the node's time base."""
        return self.timebase.to_stamp_ns(t)

    # -- outputs
    def _publish_chunk(self, chunk: Any, t_end: float) -> None:
        from brush_msgs_py.geometry import wrench_to_msg

        times = np.asarray(chunk.times, float)
        if len(times):
            # one message refilled per sample (publish copies it): a third of the cost of a new one
            # per sample, which matters at 10 kHz on the wall clock
            msg = wrench_to_msg(np.zeros(3), np.zeros(3))
            st, w = msg.header.stamp, msg.wrench
            stamps = self.timebase.origin_ns + np.round(times * 1e9).astype(np.int64)
            rows = np.column_stack([np.asarray(chunk.force, float), np.asarray(chunk.torque, float)]).tolist()
            for ns, (fx, fy, fz, qx, qy, qz) in zip(stamps.tolist(), rows):
                st.sec, st.nanosec = divmod(ns, 1_000_000_000)
                w.force.x, w.force.y, w.force.z = fx, fy, fz
                w.torque.x, w.torque.y, w.torque.z = qx, qy, qz
                self.wrench_pub.publish(msg)
        self.samples_published += len(times)
        if self.tf.enabled:
            pos = self.last_state.position if self.last_state is not None else self.program.position(t_end)
            self.tf.send_workpiece(pos, self.program.orientation_xyzw, stamp_ns=self._stamp_ns(t_end))
        self._publish_clock(t_end)
        self._periodic(t_end)

    def _publish_clock(self, t: float) -> None:
        if self.params.publish_clock and not self.wall_clock:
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

        stamp = self._stamp_ns(t)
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

        got = self.twin.filament_centerlines()
        if got is None:  # a backend without filament geometry (the realtime level)
            return
        lines = np.asarray(got, float)[::self.params.marker_stride]
        m = Marker(type=Marker.LINE_LIST, action=Marker.ADD, ns="filaments", id=0)
        m.header.stamp = to_stamp(self._stamp_ns(t))
        m.header.frame_id = TOOL_FRAME
        m.pose.orientation.w = 1.0
        m.scale.x = float(self.scene.tool.filament_diameter)
        m.color.r, m.color.g, m.color.b, m.color.a = 0.9, 0.6, 0.1, 1.0
        seg = np.concatenate([lines[:, :-1, None, :], lines[:, 1:, None, :]], axis=2).reshape(-1, 3)
        m.points = [Point(x=x, y=y, z=z) for x, y, z in seg.tolist()]
        self.markers_pub.publish(MarkerArray(markers=[m]))

    def metric_values(self) -> list[tuple[str, str]]:
        """Key/values of twin/metrics (keys: brush_msgs_py.metrics): the twin's metrics, follower
        state, time base, the node's real-time factor, deadlines, rejections and ignored input."""
        vals: list[tuple[str, str]] = [("time_base", self.timebase.kind),
                                       ("stamp_tolerance", format_value(self.timebase.tolerance))]
        if self.ready.is_set() and self.twin.ready:
            m = {**self.twin.metrics(), "sim_time": f"{self.twin.sim_time:.9f}", "chunks": self.chunks,
                 "real_time_factor": self.rtf}
            if self.wall_clock:
                m.update({"missed_deadlines": self.missed_deadlines, "lag": self.lag,
                          "command_delay_p50": self.command_delay_ms(50) * 1e-3,
                          "command_delay_max": self.command_delay_ms(100) * 1e-3})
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
        return vals + self.rejects.values() + self.notices.values()

    def _publish_metrics(self, force: bool = False) -> None:
        from diagnostic_msgs.msg import DiagnosticArray

        arr = DiagnosticArray()
        ready = self.ready.is_set() and self.twin.ready
        t = self.twin.sim_time if ready else 0.0
        arr.header.stamp = to_stamp(self._stamp_ns(t))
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
