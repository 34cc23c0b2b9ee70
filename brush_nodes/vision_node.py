"""Vision node: LLTS profiles or heightmaps -> clamp pattern (brush_sim.vision pipeline).

Inputs: ``llts/profile`` PointCloud2 line profiles (x along the line, z height
[m]) accumulated into a scan, the tangential position of each profile from its
stamp and ``rotation_speed`` x ``body_radius`` (or, with ``rotation_source:=joint``,
from ``llts/joint_state`` angles); or whole ``llts/heightmap`` 32FC1 images with
``heightmap_pitch`` [dy, dx]. A profile scan is complete after one revolution,
``scan_rows`` profiles, or ``idle_timeout`` seconds without a profile.
Detection runs in a worker thread. Outputs: ``vision/clamps`` (PoseArray, transient
local, clamp centers on the body in ``brush_tool``, filament direction as +x of
each pose), ``vision/clamp_cloud`` (x, y, z, u, v, radius, metric),
``vision/debug_image`` (downscaled binary scan with the circles, rgb8) and a
``/diagnostics`` entry (clamp count, quality, P/R if ``truth_csv`` is given,
rejected inputs); ``vision/diagnostics`` carries the scan quality report
(brush_sim.vision.quality: relief, coverage, dropouts, wobble, rejections by reason).
"""

from __future__ import annotations

import math
import sys
import threading
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from brush_msgs_py.contract import TOOL_FRAME, TOPICS, message_class, qos_profile_for_class
from brush_nodes.diagnostics import DiagnosticsPublisher, vision_report
from brush_nodes.lifecycle import AUTOSTART, ManagedNode
from brush_nodes.node_common import (RejectLog, make_publisher, make_subscription, node_kwargs,
                                     run_node, sim_seconds)
from brush_nodes.params import ParamSpec, declare

__all__ = ["VisionNode", "ProfileAccumulator", "SPECS", "main"]

_METHODS = ("relief", "phase", "seed", "opencv", "opencv-gradient")

SPECS = (
    ParamSpec(name="filament_diameter", default=0.0011, low=5e-5, high=0.01, unit="m",
              description="d_f of the scanned brush"),
    ParamSpec(name="body_radius", default=0.050, low=1e-3, high=1.0, unit="m",
              description="radius of the scanned body mantle"),
    ParamSpec(name="body_width", default=0.020, low=1e-3, high=1.0, unit="m",
              description="axial width of the body (b_b): clamps are placed at z = v + offset - width/2"),
    ParamSpec(name="axial_offset", default=0.006, low=-1.0, high=1.0, unit="m",
              description="axial position of the scan's column 0 on the body"),
    ParamSpec(name="angle_offset", default=0.0, low=-2 * math.pi, high=2 * math.pi, unit="rad",
              description="hub angle of the scan's first profile (u = 0) in brush_tool, from +x"),
    ParamSpec(name="rotation_source", default="stamps", choices=("stamps", "joint"),
              description="tangential position from profile stamps and rotation_speed, or joint state"),
    ParamSpec(name="rotation_speed", default=2.0 * 2.0 * math.pi / 60.0, low=1e-4, high=100.0,
              unit="rad/s", description="body rotation speed during the scan (stamps mode)"),
    ParamSpec(name="scan_rows", default=0, low=0, high=10_000_000,
              description="profiles per scan; 0 = one revolution (or idle_timeout)"),
    ParamSpec(name="idle_timeout", default=1.0, low=0.05, high=3600.0, unit="s",
              description="wall time without a profile after which a partial scan is processed"),
    ParamSpec(name="min_rows", default=20, low=2, high=10_000_000,
              description="fewest profiles that make a scan"),
    ParamSpec(name="max_points", default=20000, low=2, high=1_000_000,
              description="most points per profile accepted"),
    ParamSpec(name="heightmap_pitch", default=[1.0472e-5, 1e-5], element=float, length=2,
              low=1e-7, high=1e-3, unit="m", description="[dy, dx] of llts/heightmap images"),
    ParamSpec(name="max_pixels", default=100_000_000, low=4, high=2_000_000_000,
              description="largest heightmap accepted (rows x cols)"),
    ParamSpec(name="method", default="relief", choices=_METHODS,
              description="circle detector (brush_sim.vision.pipeline.METHODS)"),
    ParamSpec(name="sensitivity", default=0.0, low=0.0, high=0.999999,
              description="detector sensitivity; 0 = the method's default (0.995 for relief and phase)"),
    ParamSpec(name="truth_csv", default="",
              description="clamp CSV of the true pattern (synthetic scans): P/R in the diagnostics"),
    ParamSpec(name="debug_max_size", default=512, low=16, high=8192,
              description="longest side of vision/debug_image [px]"),
    AUTOSTART,
)


@dataclass(frozen=True, kw_only=True)
class _Profile:
    stamp: float
    z: np.ndarray


class ProfileAccumulator:
    """Collects line profiles (stamp [s], x (cols,) [m], z (cols,) [m]) into a heightmap.

    ``add`` refuses (with a reason) a profile whose point count or spacing differs from the
    first, a non-finite or non-increasing stamp, or more than ``max_points`` points.
    ``build(u_of_stamps)`` places each profile at its tangential position u [m], onto a
    regular grid of pitch median(du); rows no profile reached are NaN (dropped profiles).
    """

    def __init__(self, *, max_points: int = 20000):
        self.max_points = max_points
        self.profiles: list[_Profile] = []
        self.x0: float | None = None
        self.dx: float | None = None
        self.cols: int | None = None
        self.last_wall = 0.0

    def __len__(self) -> int:
        return len(self.profiles)

    def add(self, stamp: float, x: np.ndarray, z: np.ndarray) -> str | None:
        """Append one profile or return why not."""
        if not math.isfinite(stamp):
            return f"profile stamp {stamp!r} is not finite"
        if x.ndim != 1 or x.shape != z.shape:
            return f"profile x {x.shape} and z {z.shape} must be equal 1-D arrays"
        n = x.size
        if n < 2 or n > self.max_points:
            return f"profile has {n} points; expected 2..{self.max_points}"
        good = np.isfinite(x)
        if good.sum() < 2:
            return "profile has fewer than 2 finite x positions"
        dx = float(np.median(np.diff(x[good])))
        if not dx > 0:
            return f"profile x positions must increase (median spacing {dx!r} m)"
        if self.cols is None:
            self.cols, self.dx, self.x0 = n, dx, float(x[good][0] - np.argmax(good) * dx)
        elif n != self.cols:
            return f"profile has {n} points but this scan has {self.cols}"
        elif abs(dx - self.dx) > 1e-3 * self.dx:
            return f"profile point spacing {dx:.6g} m differs from the scan's {self.dx:.6g} m"
        if self.profiles and stamp <= self.profiles[-1].stamp:
            return (f"profile stamp {stamp:.9f} s is not after the previous one "
                    f"({self.profiles[-1].stamp:.9f} s)")
        self.profiles.append(_Profile(stamp=float(stamp), z=np.asarray(z, np.float32)))
        self.last_wall = time.monotonic()
        return None

    @property
    def stamps(self) -> np.ndarray:
        return np.array([p.stamp for p in self.profiles])

    def build(self, u: np.ndarray) -> tuple[np.ndarray, float, int]:
        """(height (rows, cols) float32 [m], dy [m], rows without a profile) for positions u [m]."""
        u = np.asarray(u, float) - float(u[0])
        du = np.diff(u)
        du = du[du > 0]
        if du.size == 0:
            raise ValueError("profiles do not advance (all at one tangential position)")
        dy = float(np.median(du))
        idx = np.rint(u / dy).astype(np.int64)
        rows = int(idx.max()) + 1
        height = np.full((rows, self.cols), np.nan, np.float32)
        for i, p in zip(idx, self.profiles):
            height[i] = p.z
        missing = rows - int(np.unique(idx).size)
        return height, dy, missing

    def clear(self) -> None:
        self.__init__(max_points=self.max_points)


class VisionNode(ManagedNode):
    """The vision node, a managed node (brush_nodes.lifecycle): configure builds the pipeline
    (detector modules, empty scan), activate processes input (inactive: input is ignored),
    cleanup frees scans and results. Keyword arguments as for ``rclpy.node.Node`` plus ``name``."""

    def __init__(self, *, name: str = "vision", **kwargs: Any):
        super().__init__(name, **node_kwargs(**kwargs))
        self.params = declare(self, SPECS)
        self.rejects = RejectLog(self.get_logger())
        self.acc = ProfileAccumulator(max_points=self.params.max_points)
        self._joint: list[tuple[float, float]] = []
        self._lock = threading.Lock()
        self._busy = threading.Event()
        self._worker: threading.Thread | None = None
        self.last_report: dict[str, Any] | None = None
        self.last_clamps = None
        self.scans_done = 0
        self._diag_rejects = 0
        self.clamps_pub = make_publisher(self, "clamps")
        self.cloud_pub = make_publisher(self, "clamp_cloud")
        self.debug_pub = make_publisher(self, "debug_image")
        self.quality_pub = make_publisher(self, "vision_diagnostics")
        self.last_error: str | None = None  # of the last detection (None: it succeeded or none ran)
        self.last_values: list[tuple[str, Any]] = []
        self.diag = DiagnosticsPublisher(self, what="clamp detection", hardware_id="llts",
                                         collect=lambda: vision_report(self))
        # The contract's sensor QoS (best effort) with a deeper local queue: a scan needs every row.
        key = "llts_profile"
        self.create_subscription(message_class(key), TOPICS[key].name, self._on_profile,
                                 qos_profile_for_class(TOPICS[key].qos, depth=2000))
        make_subscription(self, "llts_heightmap", self._on_heightmap)
        make_subscription(self, "llts_joint_state", self._on_joint)
        self.create_timer(0.1, self._on_timer)
        self.autostart()  # configure + activate unless autostart:=false

    # -- lifecycle (brush_nodes.lifecycle)
    def configure_node(self) -> str | None:
        """Build the pipeline: import the detector (OpenCV, scipy) and start an empty scan."""
        try:
            import brush_sim.vision.pipeline  # noqa: F401
        except ImportError as exc:
            return f"the detection pipeline cannot be loaded: {exc}"
        with self._lock:
            self.acc = ProfileAccumulator(max_points=self.params.max_points)
            self._joint.clear()
        return None

    def cleanup_node(self) -> str | None:
        """Wait for a running detection, then forget the scan, the results and the counters."""
        self.close()
        with self._lock:
            self.acc.clear()
            self._joint.clear()
        self.last_report, self.last_clamps, self.last_error, self.last_values = None, None, None, []
        self.scans_done, self._diag_rejects = 0, 0
        self.rejects.clear()
        return None

    # -- inputs
    def _on_profile(self, msg: Any) -> None:
        from brush_msgs_py.pointcloud import pointcloud_to_arrays

        if not self.active:
            return

        try:
            fields = pointcloud_to_arrays(msg)
        except Exception as exc:  # malformed cloud: the converter says what is wrong
            self.rejects.reject(TOPICS["llts_profile"].name, f"unreadable PointCloud2: {exc}")
            return
        if "x" not in fields or "z" not in fields:
            self.rejects.reject(TOPICS["llts_profile"].name, f"profile needs fields x and z, has {sorted(fields)}")
            return
        x = np.asarray(fields["x"], float).ravel()
        z = np.asarray(fields["z"], float).ravel()
        with self._lock:
            why = self.acc.add(sim_seconds(msg.header.stamp), x, z)
            if why is None and self._scan_complete():
                self._start_detection(self._take_scan())
        if why:
            self.rejects.reject(TOPICS["llts_profile"].name, why)

    def _on_joint(self, msg: Any) -> None:
        if not self.active or self.params.rotation_source != "joint" or not len(msg.position):
            return
        angle = float(msg.position[0])
        if not math.isfinite(angle):
            self.rejects.reject(TOPICS["llts_joint_state"].name, f"joint angle {angle!r} is not finite")
            return
        with self._lock:
            self._joint.append((sim_seconds(msg.header.stamp), angle))

    def _on_heightmap(self, msg: Any) -> None:
        from brush_msgs_py.image import image_to_array
        from brush_sim.vision.io import Scan

        if not self.active:
            return
        if msg.encoding != "32FC1":
            self.rejects.reject(TOPICS["llts_heightmap"].name, f"encoding {msg.encoding!r}; expected 32FC1 [m]")
            return
        rows, cols = int(msg.height), int(msg.width)
        if rows < 2 or cols < 2 or rows * cols > self.params.max_pixels:
            self.rejects.reject(TOPICS["llts_heightmap"].name, f"size {rows} x {cols}; expected at least 2 x 2 "
                                f"and at most {self.params.max_pixels} pixels")
            return
        try:
            height = image_to_array(msg)
        except ValueError as exc:
            self.rejects.reject(TOPICS["llts_heightmap"].name, str(exc))
            return
        p = self.params
        scan = Scan(height=height.astype(np.float32), pitch=tuple(p.heightmap_pitch),
                    body_radius=p.body_radius, filament_diameter=p.filament_diameter,
                    source=TOPICS["llts_heightmap"].name)
        self._start_detection((scan, 0))

    def _on_timer(self) -> None:
        if self.rejects.total != self._diag_rejects:  # a rejected input gets a diagnostic entry
            self._diag_rejects = self.rejects.total
            self.diag.publish()
        with self._lock:
            idle = time.monotonic() - self.acc.last_wall
            if self.active and len(self.acc) >= self.params.min_rows and idle > self.params.idle_timeout:
                self._start_detection(self._take_scan())

    # -- scans
    def _u_of(self, stamps: np.ndarray) -> np.ndarray:
        p = self.params
        if p.rotation_source == "joint":
            if len(self._joint) < 2:
                raise ValueError("rotation_source joint: fewer than 2 joint states received")
            t, a = np.array(self._joint).T
            return p.body_radius * np.interp(stamps, t, np.unwrap(a))
        return p.body_radius * p.rotation_speed * stamps

    def _scan_complete(self) -> bool:
        n = len(self.acc)
        p = self.params
        if p.scan_rows > 0:
            return n >= p.scan_rows
        if n < max(p.min_rows, 3) or p.rotation_source == "joint":
            return False
        span = p.body_radius * p.rotation_speed * (self.acc.profiles[-1].stamp - self.acc.profiles[0].stamp)
        return span >= 2.0 * math.pi * p.body_radius

    def _take_scan(self) -> tuple[Any, int] | None:
        """Build a Scan from the accumulated profiles and clear them (lock held)."""
        from brush_sim.vision.io import Scan

        acc, p = self.acc, self.params
        try:
            height, dy, missing = acc.build(self._u_of(acc.stamps))
            scan = Scan(height=height, pitch=(dy, acc.dx), body_radius=p.body_radius,
                        filament_diameter=p.filament_diameter, source=f"{TOPICS['llts_profile'].name} scan")
        except Exception as exc:
            self.rejects.reject(TOPICS["llts_profile"].name, f"cannot build a scan: {exc}")
            scan = None
        acc.clear()
        self._joint.clear()
        return None if scan is None else (scan, missing)

    def _start_detection(self, item: tuple[Any, int] | None) -> None:
        if item is None:
            return
        if self._busy.is_set():
            self.rejects.reject("scan", "a detection is still running; this scan is dropped")
            return
        self._busy.set()
        self._worker = threading.Thread(target=self._detect, args=item, daemon=True,
                                        name="vision-detect")
        self._worker.start()

    def _detect(self, scan: Any, missing: int) -> None:
        try:
            self._run_detection(scan, missing)
        except Exception as exc:
            self.rejects.reject("scan", f"detection failed: {exc}")
            self.last_error = str(exc)
            self.diag.publish()
        finally:
            self._busy.clear()

    def _run_detection(self, scan: Any, missing: int) -> None:
        import warnings

        from brush_sim.vision.pipeline import DetectConfig, detect_clamps

        p = self.params
        cfg = DetectConfig(filament_diameter=p.filament_diameter, method=p.method,
                           sensitivity=p.sensitivity or None,
                           expect_full_revolution=scan.shape[0] * scan.pitch[0]
                           >= 2 * math.pi * p.body_radius)
        t0 = time.perf_counter()
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            report = detect_clamps([scan], cfg)
        seconds = time.perf_counter() - t0
        clamps = report.clamps
        values: list[tuple[str, Any]] = [
            ("clamp_count", len(clamps)), ("rows", scan.shape[0]), ("cols", scan.shape[1]),
            ("pitch_dy_m", f"{scan.pitch[0]:.6g}"), ("pitch_dx_m", f"{scan.pitch[1]:.6g}"),
            ("missing_rows", missing),
            ("valid_fraction", f"{float(np.isfinite(scan.height).mean()):.4f}"),
            ("mean_metric", f"{float(np.mean(clamps.metric)) if len(clamps) else float('nan'):.4f}"),
            ("detect_seconds", f"{seconds:.3f}")]
        values += [(f"warning_{i}", str(w.message)) for i, w in enumerate(caught[:3])]
        quality = self._quality(clamps, report)
        values += [(k, f"{v:.6g}") for k, v in quality.items()]
        self.last_clamps, self.last_error, self.last_values = clamps, None, values
        self.last_report = {"clamps": clamps, "scan_shape": scan.shape, "seconds": seconds,
                            "missing_rows": missing, **quality}
        self._publish_clamps(clamps)
        self._publish_debug(report, clamps)
        self.diag.publish()  # level from brush_nodes.diagnostics.vision_report
        self._publish_quality(report, cfg)
        self.scans_done += 1
        self.get_logger().info(f"scan {scan.shape[0]} x {scan.shape[1]}: {len(clamps)} clamps in "
                               f"{seconds:.2f} s" + "".join(f", {k} {v:.3g}" for k, v in quality.items()))

    def _quality(self, clamps: Any, report: Any) -> dict[str, float]:
        if not self.params.truth_csv:
            return {}
        from brush_sim.vision.evaluate import match_clamps
        from brush_sim.vision.io import load_clamps

        truth = load_clamps(self.params.truth_csv)
        m = match_clamps(clamps, truth, tolerance=0.25 * self.params.filament_diameter,
                         circumference=report.circumference)
        return {"precision": m.precision, "recall": m.recall, "center_rms_m": m.center_rms,
                "truth_count": float(len(truth))}

    # -- outputs
    def _publish_clamps(self, clamps: Any) -> None:
        from brush_msgs_py.geometry import directions_to_quaternions, poses_to_pose_array
        from brush_msgs_py.pointcloud import arrays_to_pointcloud
        from brush_sim.vision.geometry import clamps_to_body

        p = self.params
        points, dirs = clamps_to_body(clamps, body_radius=p.body_radius, width=p.body_width,
                                      axial_offset=p.axial_offset, angle_offset=p.angle_offset)
        stamp = self.get_clock().now().to_msg()
        quats = directions_to_quaternions(dirs) if len(points) else np.zeros((0, 4))
        self.clamps_pub.publish(poses_to_pose_array(points, quats, stamp=stamp, frame_id=TOOL_FRAME))
        cloud = {"x": points[:, 0], "y": points[:, 1], "z": points[:, 2], "u": clamps.u,
                 "v": clamps.v, "radius": clamps.radius, "metric": clamps.metric}
        self.cloud_pub.publish(arrays_to_pointcloud(cloud, stamp=stamp, frame_id=TOOL_FRAME))

    def _publish_debug(self, report: Any, clamps: Any) -> None:
        import cv2

        from brush_msgs_py.image import array_to_image

        work = report.halves[0].working
        img = cv2.cvtColor(work.binary, cv2.COLOR_GRAY2RGB)
        py, px = work.pixel
        u0, v0 = work.origin
        for u, v, r in zip(clamps.u, clamps.v, clamps.radius):
            cv2.circle(img, (int(round((v - v0) / px)), int(round((u - u0) / py))),
                       max(int(round(r / px)), 1), (255, 0, 0), 1)
        scale = self.params.debug_max_size / max(img.shape[:2])
        if scale < 1.0:
            img = cv2.resize(img, (max(int(img.shape[1] * scale), 1), max(int(img.shape[0] * scale), 1)),
                             interpolation=cv2.INTER_AREA)
        self.debug_pub.publish(array_to_image(img, "rgb8", stamp=self.get_clock().now().to_msg()))

    def _publish_quality(self, report: Any, cfg: Any) -> None:
        """The scan quality report (brush_sim.vision.quality) on vision/diagnostics."""
        from diagnostic_msgs.msg import DiagnosticArray

        from brush_nodes.node_common import diagnostic_status
        from brush_sim.vision.quality import quality_report, quality_statuses

        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status = [diagnostic_status(name=f"{self.get_name()}: {name}", hardware_id="llts",
                                        level=level, message=msg, values=kv)
                      for name, level, msg, kv in quality_statuses(quality_report(report, cfg.preprocess))]
        self.quality_pub.publish(arr)

    def close(self) -> None:
        """Wait for a running detection (at most 30 s)."""
        if self._worker is not None:
            self._worker.join(timeout=30.0)


def main(args: list[str] | None = None) -> int:
    """Console script ``brush-vision [--ros-args ...]``."""
    return run_node(lambda: VisionNode(), args)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
