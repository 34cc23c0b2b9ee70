"""LLTS emulator: publishes the profiles of a heightmap scan as a Keyence-style driver would.

Each row of a scan (docs/vision.md ``.npz``: ``height`` [m] rows = profiles, cols =
points along the line, ``pitch`` [dy, dx]) goes out as one ``llts/profile``
PointCloud2 (height 1, width = cols, float32 fields x = position along the line
[m], y = 0, z = height [m], NaN where the sensor saw nothing), stamped
``start + i / line_rate`` in wall (system) time: a sensor does not follow the
twin's sim time. The line rate follows from the
body's surface speed (``rotation_speed`` x body radius / dy) unless given.
Without a ``scan`` file it renders a small synthetic patch
(:mod:`brush_sim.vision.synth`) and can write the truth to ``truth_out`` (CSV).
"""

from __future__ import annotations

import math
import sys
from typing import Any

import numpy as np
from rclpy.node import Node

from brush_msgs_py.pointcloud import arrays_to_pointcloud
from brush_msgs_py.stamps import to_stamp
from brush_nodes.node_common import make_publisher, node_kwargs, run_node
from brush_nodes.params import ParamSpec, declare

__all__ = ["LltsEmulator", "SPECS", "synthetic_scan", "CLAMP_MARGIN_REL", "main"]

LLTS_FRAME = "llts"
"""Frame of the profiles: x along the laser line, z towards the sensor."""

SPECS = (
    ParamSpec(name="scan", default="", read_only=True,
              description="heightmap .npz to play; empty = render a synthetic patch"),
    ParamSpec(name="synthetic_preset", default="easy", read_only=True,
              description="brush_sim.vision.synth_presets preset of the synthetic patch"),
    ParamSpec(name="synthetic_seed", default=0, low=0, high=2**31 - 1, read_only=True,
              description="random seed of the synthetic patch"),
    ParamSpec(name="synthetic_arc_length", default=0.006, low=1e-4, high=1.0, unit="m",
              read_only=True, description="scanned arc of the synthetic patch"),
    ParamSpec(name="synthetic_line_length", default=0.008, low=1e-4, high=0.05, unit="m",
              read_only=True, description="laser line length of the synthetic patch"),
    ParamSpec(name="synthetic_dx", default=1e-5, low=1e-6, high=1e-4, unit="m", read_only=True,
              description="point spacing along the line of the synthetic patch"),
    ParamSpec(name="truth_out", default="", read_only=True,
              description="write the synthetic truth clamps here (CSV u_m,v_m,radius_m,metric)"),
    ParamSpec(name="rotation_speed", default=2.0 * 2.0 * math.pi / 60.0, low=1e-4, high=100.0,
              unit="rad/s", description="body rotation speed (2 rpm in the seed)"),
    ParamSpec(name="line_rate", default=0.0, low=0.0, high=1e5, unit="Hz",
              description="profiles per second; 0 = rotation_speed * body_radius / dy"),
    ParamSpec(name="rows_per_tick", default=10, low=1, high=10000,
              description="profiles published per timer tick (timer at line_rate / rows_per_tick)"),
    ParamSpec(name="start_delay", default=0.5, low=0.0, high=3600.0, unit="s",
              description="wait before the first profile (wall or sim time)"),
    ParamSpec(name="repeat", default=False, description="start over after the last profile"),
    ParamSpec(name="frame_id", default=LLTS_FRAME, description="frame of the profiles"),
)


CLAMP_MARGIN_REL = 0.55
"""Clamp centers of the synthetic patch keep this many d_f from the brush faces (v = 0 and
v = width): every clamp lies whole on the mantle's clamp area, as on a real body (a clamp's
radius is d_f / 2 within the presets' few % of spread)."""


def synthetic_scan(*, preset: str = "easy", seed: int = 0, arc_length: float = 0.006,
                   line_length: float = 0.008, dx: float = 1e-5) -> tuple[Any, Any]:
    """A synthetic patch of the seed-1 body: (Scan, truth Clamps in the scan's frame).

    The seed-1 count of clamps (N_f per mantle) lies on the clamp area: centers at least
    :data:`CLAMP_MARGIN_REL` d_f from both brush faces.
    """
    from brush_sim.vision.synth import random_pattern, reference_count, render_scans
    from brush_sim.vision.synth_presets import REFERENCE_HUB_RADIUS, ScanGeometry, get_preset

    pre = get_preset(preset)
    d_f = pre.filament_diameter
    r = REFERENCE_HUB_RADIUS
    circ = 2.0 * math.pi * r
    geom = ScanGeometry(arc_length=arc_length, dx=dx, line_length=line_length,
                        left_offset=0.5 * (0.020 - line_length))
    count = reference_count(filament_diameter=d_f, circumference=circ, width=geom.width)
    pattern = random_pattern(count=count, circumference=circ, width=geom.width,
                             min_distance=1.02 * d_f, seed=seed, margin=CLAMP_MARGIN_REL * d_f)
    scans, truth = render_scans(pattern, pre, geom, halves=("left",), seed=seed)
    return scans[0], truth


class LltsEmulator(Node):
    """The LLTS emulator node (keyword arguments as for ``rclpy.node.Node`` plus ``name``)."""

    def __init__(self, *, name: str = "llts_emulator", **kwargs: Any):
        super().__init__(name, **node_kwargs(**kwargs))
        self.params = declare(self, SPECS)
        p = self.params
        from brush_sim.vision.io import load_scan, save_clamps

        if p.scan:
            self.scan, self.truth = load_scan(p.scan), None
        else:
            self.scan, self.truth = synthetic_scan(
                preset=p.synthetic_preset, seed=p.synthetic_seed, arc_length=p.synthetic_arc_length,
                line_length=p.synthetic_line_length, dx=p.synthetic_dx)
            if p.truth_out:
                save_clamps(p.truth_out, self.truth)
        self.pub = make_publisher(self, "llts_profile")
        rows, cols = self.scan.shape
        dy, dx = self.scan.pitch
        self.x = (np.arange(cols) * dx).astype(np.float32)
        self.zeros = np.zeros(cols, np.float32)
        self.line_rate = self._line_rate()
        self._row = 0
        self.sent = 0
        self.finished = False
        self._t0: float | None = None
        period = p.rows_per_tick / self.line_rate
        # A sensor runs in wall time even when the cell follows the twin's (slow) sim time.
        from rclpy.clock import Clock, ClockType

        self._wall = Clock(clock_type=ClockType.SYSTEM_TIME)
        self._timer = self.create_timer(period, self._on_timer, clock=self._wall)
        self.get_logger().info(
            f"LLTS emulator: {rows} profiles x {cols} points ({self.scan.source}), "
            f"{self.line_rate:.1f} Hz, {p.rows_per_tick} per tick")

    def _line_rate(self) -> float:
        p = self.params
        if p.line_rate > 0:
            return float(p.line_rate)
        radius = self.scan.body_radius
        if radius is None:
            from brush_sim.errors import UserError

            raise UserError(f"{self.scan.source}: no body_radius in the scan; set line_rate [Hz]")
        return float(p.rotation_speed * radius / self.scan.pitch[0])

    def _now(self) -> float:
        return self._wall.now().nanoseconds * 1e-9

    def _on_timer(self) -> None:
        if self.finished:
            return
        now = self._now()
        if self._t0 is None:
            self._t0 = now + self.params.start_delay
        if now < self._t0:
            return
        rows = self.scan.shape[0]
        due = int(math.floor((now - self._t0) * self.line_rate)) + 1
        due = min(due, self._row + 4 * self.params.rows_per_tick)  # catch up, but never flood
        while self._row < min(due, rows):
            self.publish_row(self._row)
        if self._row >= rows:
            if self.params.repeat:
                self._row, self._t0 = 0, None
            else:
                self.finished = True
                self.get_logger().info(f"LLTS emulator: all {rows} profiles sent")

    def publish_row(self, i: int) -> None:
        """Publish profile ``i`` stamped ``t0 + i / line_rate``."""
        t0 = self._t0 if self._t0 is not None else self._now()
        z = np.asarray(self.scan.height[i], dtype=np.float32)
        # integer nanoseconds: float seconds near 1.8e9 s resolve only ~0.2 us
        ns = int(round(t0 * 1e9)) + int(round(i * 1e9 / self.line_rate))
        msg = arrays_to_pointcloud({"x": self.x, "y": self.zeros, "z": z}, stamp=to_stamp(ns),
                                   frame_id=self.params.frame_id)
        self.pub.publish(msg)
        self._row = i + 1
        self.sent += 1

    def close(self) -> None:
        """Nothing to stop (no threads)."""


def main(args: list[str] | None = None) -> int:
    """Console script ``brush-llts-emulator [--ros-args ...]``."""
    return run_node(lambda: LltsEmulator(), args)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
