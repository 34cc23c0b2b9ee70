"""A stand-in for brush_sim.twin.Twin with a known force law, to test the twin node's plumbing.

The plate is a linear spring: F_y = -K * penetration (penetration from the program's tip
envelope along its surface normal), sampled at the scene's wrench rate at the sample times
k / rate of each chunk, with the plate moving linearly at the commanded velocity.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass

import numpy as np

K = 1000.0  # N/m


@dataclass
class Chunk:
    times: np.ndarray
    force: np.ndarray
    torque: np.ndarray


class FakeTwin:
    instances: list["FakeTwin"] = []

    def __init__(self, scene, *, device="cpu", clamps=None, **kw):
        from brush_sim.process import program_from_scene

        self.scene = scene
        self.device = device
        self.kw = kw
        self.program = program_from_scene(scene)
        self.rate = scene.outputs.wrench_sample_rate
        self.sim_time = 0.0
        self.time_step = 1e-6
        self.omega = 0.0
        self.p = self.program.position(0.0)
        self.v = np.zeros(3)
        self.rebuilt: list[int] = []
        self.targets: list[tuple[float, np.ndarray, np.ndarray]] = []
        self._k = 0  # next sample index
        self.lock = threading.Lock()
        FakeTwin.instances.append(self)

    def set_spindle_speed(self, omega):
        self.omega = float(omega)

    def set_workpiece_target(self, position, velocity=None):
        self.p = np.asarray(position, float)
        self.v = np.zeros(3) if velocity is None else np.asarray(velocity, float)
        self.targets.append((self.sim_time, self.p.copy(), self.v.copy()))

    def penetration(self, p):
        return self.program.tip_envelope + float(np.dot(p, self.program.surface_normal))

    def advance(self, duration):
        t0, t1 = self.sim_time, self.sim_time + duration
        times = []
        while self._k / self.rate <= t1 + 1e-12:
            times.append(self._k / self.rate)
            self._k += 1
        times = np.array([t for t in times if t >= t0 - 1e-12])
        pos = self.p[None, :] + (times - t0)[:, None] * self.v[None, :]
        pen = np.array([max(self.penetration(q), 0.0) for q in pos])
        force = np.zeros((len(times), 3))
        force[:, 1] = -K * pen
        self.sim_time = t1
        self.last_pen = pen[-1] if len(pen) else 0.0
        return Chunk(times=times, force=force, torque=np.zeros_like(force))

    def contact_map(self):
        rows, cols = 6, 9
        return np.full((rows, cols), getattr(self, "last_pen", 0.0) * K / (rows * cols)), 2.5e-4, (-1e-3, -7e-4)

    def contact_frequency_map(self):
        return None

    def metrics(self):
        return {"mean_normal_force": 0.0, "time_step": self.time_step, "effects": "fake"}  # brush_msgs_py.metrics keys

    def filament_centerlines(self):
        return np.zeros((20, 5, 3))

    def rebuild(self, clamps):
        self.rebuilt.append(len(clamps[0]))
