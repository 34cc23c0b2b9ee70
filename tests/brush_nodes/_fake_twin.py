"""A test double of a twin backend (brush_sim.twin.Backend) with a known force law, to test the
twin facade and the twin node's plumbing without the DEM or the realtime model.

The plate is a linear spring: F_y = -K * penetration (penetration from the program's tip
envelope along its surface normal), sampled at the scene's wrench rate at the sample times
k / rate, with the plate moving linearly over each segment set by ``set_segment``.
``compute_s`` [s] of wall time per ``advance`` call stands in for the model's cost.
"""

from __future__ import annotations

import time
from types import SimpleNamespace

import numpy as np

K = 1000.0  # N/m


class FakeBackend:
    instances: list["FakeBackend"] = []
    compute_s = 0.0

    def __init__(self, scene, *, clamps=None, hub_angle=0.0):
        from brush_sim.motion import program_from_scene

        self.scene = scene
        self.clamps = clamps
        self.program = program_from_scene(scene)
        self.rate = scene.outputs.wrench_sample_rate
        self.sim_time = 0.0
        self.dt = 1e-6
        self.omega = 0.0
        self.hub_angle = hub_angle
        self.grid = SimpleNamespace(pitch=2.5e-4, origin=(-1e-3, -7e-4), node_area=2.5e-4 ** 2)
        self.health = {"status": "ok", "bounds": {}, "maxima": {}, "warnings": []}
        self.segment = (0.0, 0.0, self.program.position(0.0), self.program.position(0.0))
        self.segments: list[tuple[float, float, np.ndarray, np.ndarray]] = []
        self.omegas: list[float] = []
        self._k = 0  # next sample index
        self.last_pen = 0.0
        FakeBackend.instances.append(self)

    def set_segment(self, t0, t1, p0, p1):
        self.segment = (float(t0), float(t1), np.asarray(p0, float).copy(), np.asarray(p1, float).copy())
        self.segments.append(self.segment)

    def set_spindle_speed(self, omega):
        self.omega = float(omega)
        self.omegas.append(self.omega)

    def penetration(self, p):
        return self.program.tip_envelope + float(np.dot(p, self.program.surface_normal))

    def _position(self, t):
        t0, t1, p0, p1 = self.segment
        if t1 <= t0 or t >= t1:
            return p1
        return p0 + (max(t, t0) - t0) / (t1 - t0) * (p1 - p0)

    def advance(self, duration):
        if self.compute_s:
            time.sleep(self.compute_s)
        t0, t1 = self.sim_time, self.sim_time + duration
        times = []
        while self._k / self.rate <= t1 + 1e-12:
            times.append(self._k / self.rate)
            self._k += 1
        times = np.array([t for t in times if t >= t0 - 1e-12])
        pen = np.array([max(self.penetration(self._position(t)), 0.0) for t in times])
        force = np.zeros((len(times), 3))
        force[:, 1] = -K * pen
        self.sim_time = t1
        self.last_pen = pen[-1] if len(pen) else self.last_pen
        return times, force, np.zeros_like(force)

    def force_map(self, reset=False):
        rows, cols = 6, 9
        return np.full((rows, cols), self.last_pen * K / (rows * cols))

    def contact_area(self):
        return 54 * self.grid.node_area if self.last_pen > 0 else 0.0
