"""Sensors of a DEM run (docs/physics.md section 6), host side.

:class:`Sensors` owns the device arrays of :class:`brush_sim.dem.kernels_sensor.SensorArrays`,
is registered as the solver's sensor (its ``eval`` only launches the one-thread tick that closes
a step: wrench sums and samples, sim time; with ``drive(driver)`` the same thread also moves the
workpiece for the next step), and turns the raw accumulators into SI
results on the host between chunks: wrench series, node force map and pressures, contact area,
contact frequency (total and map), slipped length, total contact area, tip forces.

Only what :class:`SensorSpec` asks for is allocated and fed; the rest are 1-element dummies.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import warp as wp

from brush_sim.dem import kernels_sensor as ks

__all__ = ["SensorSpec", "Sensors", "MapGrid", "contact_metrics"]


@dataclass(frozen=True, kw_only=True)
class MapGrid:
    """Node grid on the workpiece plane: ``shape`` (rows along local z, cols along local x),
    ``pitch`` [m], ``origin`` local (x, z) of node (0, 0) [m]."""

    shape: tuple[int, int]
    pitch: float
    origin: tuple[float, float]

    @classmethod
    def covering(cls, *, x_range, z_range, pitch: float) -> "MapGrid":
        cols = int(math.ceil((x_range[1] - x_range[0]) / pitch)) + 1
        rows = int(math.ceil((z_range[1] - z_range[0]) / pitch)) + 1
        return cls(shape=(rows, cols), pitch=float(pitch), origin=(float(x_range[0]), float(z_range[0])))

    @property
    def node_area(self) -> float:
        return self.pitch**2

    def extent(self) -> tuple[float, float, float, float]:
        """(x0, x1, z0, z1) [m] of the node centres, for imshow."""
        r, c = self.shape
        return (self.origin[0], self.origin[0] + (c - 1) * self.pitch,
                self.origin[1], self.origin[1] + (r - 1) * self.pitch)


@dataclass(frozen=True, kw_only=True)
class SensorSpec:
    """What to measure. ``wrench_sample_rate`` [Hz] (sim time); ``grid`` for the maps."""

    wrench_sample_rate: float = 10_000.0
    force_map: bool = True
    contact_frequency: bool = True
    slipped_length: bool = False
    total_contact_area: bool = False
    tip_forces: bool = False
    grid: MapGrid | None = None
    dynamometer_origin: tuple[float, float, float] = (0.0, 0.0, 0.0)  #: in the workpiece frame [m]


class Sensors:
    """Device sensor state plus host read-out (module doc)."""

    name = "sensors"

    def __init__(self, spec: SensorSpec, *, dt: float, filament_count: int, series_capacity: int,
                 device="cpu"):
        self.spec = spec
        self.device = device
        self.dt = float(dt)
        self.steps_per_sample = max(1, int(round(1.0 / (spec.wrench_sample_rate * dt))))
        a = ks.SensorArrays()
        a.wrench = wp.zeros(ks.WRENCH_SLOTS, dtype=wp.vec3, device=device)
        a.dyn_origin_local = wp.vec3(*spec.dynamometer_origin)
        a.counters = wp.zeros(ks.COUNTER_COUNT, dtype=wp.int32, device=device)
        a.window_on = wp.zeros(1, dtype=wp.int32, device=device)
        a.sample_flag = wp.zeros(1, dtype=wp.int32, device=device)
        if self.steps_per_sample == 1:
            a.sample_flag.fill_(1)
        a.steps_per_sample = self.steps_per_sample
        self.series_capacity = int(series_capacity)
        a.series = wp.zeros((self.series_capacity, 2), dtype=wp.vec3, device=device)
        a.series_time = wp.zeros(self.series_capacity, dtype=wp.float64, device=device)
        a.time = wp.zeros(1, dtype=wp.float64, device=device)
        grid = spec.grid
        need_grid = spec.force_map or spec.contact_frequency
        if need_grid and grid is None:
            raise ValueError("SensorSpec: force_map/contact_frequency need a grid")
        a.map_pitch = float(grid.pitch) if grid else 1.0
        a.map_origin = wp.vec2(*(grid.origin if grid else (0.0, 0.0)))
        a.map_on = int(spec.force_map)
        a.force_map = wp.zeros(grid.shape if spec.force_map else (1, 1), dtype=float, device=device)
        a.cf_on = int(spec.contact_frequency)
        a.cf_map = wp.zeros(grid.shape if spec.contact_frequency else (1, 1), dtype=float, device=device)
        a.area_on = int(spec.total_contact_area)
        a.area_acc = wp.zeros(1, dtype=wp.float64, device=device)
        a.slip_on = int(spec.slipped_length)
        a.slip_acc = wp.zeros(1, dtype=wp.float64, device=device)
        a.tip_on = int(spec.tip_forces)
        a.tip_force = wp.zeros(filament_count if spec.tip_forces else 1, dtype=wp.vec2, device=device)
        a.work_speed = wp.zeros(1, dtype=float, device=device)
        a.work_acc = wp.zeros(1, dtype=wp.float64, device=device)
        self.arrays = a
        self.pose = None  # set by the pipeline: the workpiece pose array
        self.pose_velocity = None  # the workpiece velocity array [m/s] (the health guard's work estimate)
        self.launched: dict[str, int] = {}
        self._area_samples = 0
        self.driver = None  #: a WorkpieceDriver moved by the tick (drive)
        self.adds_forces = False  #: reads sums, adds no force (the solver's accumulator flag)

    # ------------------------------------------------------------ device side
    def drive(self, driver) -> None:
        """Move the workpiece of ``driver`` (a brush_sim.dem.workpieces.WorkpieceDriver on this
        sensors' pose) in the tick: one one-thread kernel at the end of a step instead of two
        (kernels_workpiece.step_end_kernel: the tick, then the pose for the next step)."""
        if driver.workpiece.pose is not self.pose or driver.time is not self.arrays.time:
            raise ValueError("Sensors.drive: the driver must move the sensors' pose on their sim time")
        self.pose_velocity = driver.workpiece.velocity
        self.driver = driver
        driver.at_step_end = True

    def eval(self, model, state, control, dt):
        if self.pose_velocity is None:
            self.pose_velocity = wp.zeros(1, dtype=wp.vec3, device=self.device)
        d = self.driver
        if d is None:
            wp.launch(ks.sensor_tick_kernel, dim=1, inputs=[self.arrays, self.pose, self.pose_velocity, float(dt)],
                      device=self.device)
        else:
            from brush_sim.dem import kernels_workpiece as kw

            wp.launch(kw.step_end_kernel, dim=1,
                      inputs=[self.arrays, self.pose, self.pose_velocity, float(dt), d.key_t, d.key_p, d.key_count,
                              d.rot], device=self.device)
        self.launched["sensor_tick"] = self.launched.get("sensor_tick", 0) + 1

    # ------------------------------------------------------------ host side
    @property
    def time(self) -> float:
        """Sim time [s] (host read)."""
        return float(self.arrays.time.numpy()[0])

    def set_time(self, t: float) -> None:
        self.arrays.time.fill_(float(t))

    def counters(self) -> dict[str, int]:
        c = self.arrays.counters.numpy()
        return {"steps": int(c[ks.C_STEP]), "samples_pending": int(c[ks.C_SAMPLE]),
                "workpiece_contact_steps": int(c[ks.C_WP_CONTACTS]), "onsets": int(c[ks.C_ONSETS]),
                "slot_overflow": int(c[ks.C_SLOT_OVERFLOW]), "neighbor_overflow": int(c[ks.C_NBR_OVERFLOW]),
                "neighbor_rebuilds": int(c[ks.C_REBUILDS]), "element_contact_steps": int(c[ks.C_EE_CONTACTS]),
                "window_steps": int(c[ks.C_WINDOW_STEPS]),
                "onsets_gap_only": int(c[ks.C_ONSETS_GAP]), "onsets_any_touch": int(c[ks.C_ONSETS_TOUCH]),
                "onsets_element_pairs": int(c[ks.C_ONSETS_ELEMENT]), "filament_pair_table_full": int(c[ks.C_FPAIR_FULL]),
                "pair_list_late": int(c[ks.C_LIST_LATE])}

    def read_series(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Samples since the last read: times (n,) [s], force (n, 3) [N], torque (n, 3) [N m]
        (dynamometer frame = workpiece axes, origin ``dynamometer_origin``), then clear them."""
        c = self.arrays.counters.numpy()
        n = int(c[ks.C_SAMPLE])
        if n >= self.series_capacity:
            raise RuntimeError(f"wrench series overflow: {n} samples in a buffer of {self.series_capacity}; "
                               "read more often (shorter chunks)")
        s = self.arrays.series.numpy()[:n].astype(np.float64)
        t = self.arrays.series_time.numpy()[:n].copy()
        c[ks.C_SAMPLE] = 0
        self.arrays.counters.assign(c)
        return t, s[:, 0, :], s[:, 1, :]

    def set_window(self, on: bool) -> None:
        """Start or stop accumulating the maps (and counting window steps)."""
        self.arrays.window_on.fill_(1 if on else 0)

    def reset_window(self) -> None:
        """Clear the maps and the window counters (onsets, window steps, slip, area)."""
        self.arrays.force_map.zero_()
        self.arrays.cf_map.zero_()
        c = self.arrays.counters.numpy()
        c[ks.C_ONSETS] = 0
        c[ks.C_ONSETS_GAP] = 0
        c[ks.C_ONSETS_TOUCH] = 0
        c[ks.C_ONSETS_ELEMENT] = 0
        c[ks.C_WINDOW_STEPS] = 0
        self.arrays.counters.assign(c)

    def window_time(self) -> float:
        return self.counters()["window_steps"] * self.dt

    def force_map_mean(self) -> np.ndarray | None:
        """Time-averaged normal force per node [N] over the window, (rows, cols); None if off."""
        if not self.spec.force_map:
            return None
        n = max(self.counters()["window_steps"], 1)
        return self.arrays.force_map.numpy().astype(np.float64) / n

    def contact_frequency_map(self) -> np.ndarray | None:
        """Filament-pair collisions per second per node [Hz] over the window (each projected
        radially from the contact point that started it); None if off."""
        if not self.spec.contact_frequency:
            return None
        w = self.window_time()
        return self.arrays.cf_map.numpy().astype(np.float64) / w if w > 0 else None

    def contact_frequency(self) -> float:
        """f_cp: filament-pair collisions per second over the whole tool [Hz] in the window (two
        filaments touching after no touch of the two for the separation time; docs/contacts.md)."""
        w = self.window_time()
        return self.counters()["onsets"] / w if w > 0 else 0.0

    def contact_frequency_rules(self) -> dict[str, float]:
        """Collision rates [Hz] in the window under four onset rules: ``filament_pairs`` (what
        `contact_frequency` reports), and per element pair ``element_pairs`` (gap and time apart),
        ``gap_only`` (beyond the gap once since the last touch) and ``any_touch`` (every touch
        after a step without overlap)."""
        w = self.window_time()
        c = self.counters()
        keys = {"filament_pairs": "onsets", "element_pairs": "onsets_element_pairs", "gap_only": "onsets_gap_only",
                "any_touch": "onsets_any_touch"}
        return {k: (c[v] / w if w > 0 else 0.0) for k, v in keys.items()}

    def slipped_length(self) -> float | None:
        return float(self.arrays.slip_acc.numpy()[0]) if self.spec.slipped_length else None

    def total_contact_area(self) -> float | None:
        """Cumulative sum over wrench samples of the patch areas pi (2 r delta - delta^2) [m^2]."""
        return float(self.arrays.area_acc.numpy()[0]) if self.spec.total_contact_area else None

    def tip_forces(self) -> np.ndarray | None:
        """(filament_count, 2): normal and tangential workpiece force on each tip element [N], now."""
        return self.arrays.tip_force.numpy().astype(np.float64) if self.spec.tip_forces else None


def contact_metrics(force_map: np.ndarray, node_area: float, *, threshold: float = 0.0) -> dict[str, float]:
    """Contact area A_c [m^2] = area of nodes with mean force above ``threshold`` [N]; pressures
    p = node force / node area [Pa]: max and mean over those nodes; sum of the map [N]."""
    m = np.asarray(force_map, dtype=np.float64)
    on = m > threshold
    count = int(on.sum())
    p = m / node_area
    return {"contact_area": count * node_area,
            "pressure_max": float(p[on].max()) if count else 0.0,
            "pressure_mean": float(p[on].mean()) if count else 0.0,
            "map_force_sum": float(m.sum()),
            "contact_nodes": count}
