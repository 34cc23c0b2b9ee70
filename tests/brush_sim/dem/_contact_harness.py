"""A few free rigid elements (no joints) for testing the contact kernels on their own.

``Bodies`` mimics the parts of `Model`/`State` the contact evaluators read; ``integrate`` is an
independent semi-implicit Euler in numpy (translation only; orientations stay fixed), so a test
measures the contact law against its analytic reference, not against the DEM's integrator.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import warp as wp

wp.config.quiet = True


def quat_from_z(direction) -> np.ndarray:
    """Quaternion (x, y, z, w) turning +z onto ``direction``."""
    d = np.asarray(direction, float) / np.linalg.norm(direction)
    z = np.array([0.0, 0.0, 1.0])
    c = np.dot(z, d)
    if c < -0.999999:
        return np.array([1.0, 0.0, 0.0, 0.0])
    axis = np.cross(z, d)
    q = np.array([axis[0], axis[1], axis[2], 1.0 + c])
    return q / np.linalg.norm(q)


class Bodies:
    """``n`` free capsules: radius r [m], half length h [m], mass m [kg], one per filament."""

    def __init__(self, *, x, directions, radius=0.55e-3, half_length=1.25e-3, mass=3.0e-6, device="cpu",
                 tips=False):
        """``tips``: every body is a filament's tip element (its distal cap ends at the segment end)."""
        x = np.asarray(x, float).reshape(-1, 3)
        n = len(x)
        self.n = n
        self.mass = mass
        dev = device
        self.model = SimpleNamespace(
            element_count=n, filament_count=n, device=dev,
            element_radius=wp.array(np.full(n, radius, np.float32), dtype=float, device=dev),
            element_half_length=wp.array(np.full(n, half_length, np.float32), dtype=float, device=dev),
            element_mass=wp.array(np.full(n, mass, np.float32), dtype=float, device=dev),
            element_filament=wp.array(np.arange(n, dtype=np.int32), dtype=wp.int32, device=dev),
            element_index=wp.zeros(n, dtype=wp.int32, device=dev),
            element_kinematic=wp.zeros(n, dtype=wp.int32, device=dev),
            # two elements per 'filament' so that no body is a tip element (tips end their cap at l_f)
            filament_element_count=wp.array(np.full(n, 1 if tips else 2, np.int32), dtype=wp.int32, device=dev),
        )
        q = np.array([quat_from_z(d) for d in np.asarray(directions, float).reshape(-1, 3)])
        self.state = SimpleNamespace(
            x=wp.array(x.astype(np.float32), dtype=wp.vec3, device=dev),
            q=wp.array(q.astype(np.float32), dtype=wp.quat, device=dev),
            v=wp.zeros(n, dtype=wp.vec3, device=dev), w=wp.zeros(n, dtype=wp.vec3, device=dev),
            f=wp.zeros(n, dtype=wp.vec3, device=dev), t=wp.zeros(n, dtype=wp.vec3, device=dev),
            hub_angle=wp.zeros(1, dtype=wp.float64, device=dev))
        self.xh = x.copy()  # float64 host copies for the integrator
        self.vh = np.zeros_like(x)

    def forces(self, evaluators, dt) -> np.ndarray:
        """Clear f/t, run the evaluators, return f (n, 3) [N]."""
        self.state.f.zero_()
        self.state.t.zero_()
        for ev in evaluators:
            ev.eval(self.model, self.state, None, dt)
        return self.state.f.numpy().astype(np.float64)

    def integrate(self, evaluators, dt, *, external=None, fixed=None) -> np.ndarray:
        """One semi-implicit Euler step (translation) with contact + ``external`` forces (n, 3) [N].
        ``fixed`` (n, 3) bool: components held (velocity kept at its current value)."""
        f = self.forces(evaluators, dt)
        if external is not None:
            f = f + external
        a = f / self.mass
        if fixed is not None:
            a = np.where(fixed, 0.0, a)
        self.vh = self.vh + a * dt
        self.xh = self.xh + self.vh * dt
        self.state.x.assign(self.xh.astype(np.float32))
        self.state.v.assign(self.vh.astype(np.float32))
        return f

    def set(self, *, x=None, v=None):
        if x is not None:
            self.xh = np.asarray(x, float).reshape(-1, 3).copy()
            self.state.x.assign(self.xh.astype(np.float32))
        if v is not None:
            self.vh = np.asarray(v, float).reshape(-1, 3).copy()
            self.state.v.assign(self.vh.astype(np.float32))


def sensors(filament_count=1, *, dt=1e-8, grid=None, **flags):
    from brush_sim.dem.sensors import Sensors, SensorSpec

    spec = SensorSpec(grid=grid, force_map=grid is not None and flags.get("force_map", True),
                      contact_frequency=grid is not None and flags.get("contact_frequency", False),
                      slipped_length=flags.get("slipped_length", False),
                      total_contact_area=flags.get("total_contact_area", False),
                      tip_forces=flags.get("tip_forces", False), wrench_sample_rate=flags.get("rate", 1e4))
    return Sensors(spec, dt=dt, filament_count=filament_count, series_capacity=64)


def settings(**kw):
    from brush_sim.dem.contacts import ContactSettings

    base = dict(k_workpiece=4.0e6, k_filament=2.0e6, restitution=0.5, tangential_ratio=0.5,
                mu_workpiece=0.3, mu_filament=0.3)
    base.update(kw)
    return ContactSettings(**base)
