"""The keys of ``twin/metrics`` (and the twin's ``/diagnostics`` entry), defined once, and the
one real-time factor of the project.

Every key the twin node publishes is in :data:`METRICS` with its unit; per-source rejection
counters are ``rejected/<topic>`` and ``rejected/<topic>/last_reason`` (:data:`PREFIXES`).
Keys follow :meth:`brush_sim.twin.Twin.metrics` (``sim_time``, ``time_step``, ...) so an
offline twin and the node report the same names; the node adds its own (follower state,
rejections) and publishes no second name for the same quantity.

Real-time factor (:class:`RealTimeFactor`)::

    real_time_factor = (sim time advanced) / (wall time elapsed while advancing)

counted from the moment the node starts advancing (lifecycle ``activate``), with paused and
inactive intervals left out, and everything the node does per chunk included (DEM compute,
publishing, waiting for commands, the ``real_time_factor_max`` throttle). 1 means the twin keeps
pace with the robot; 0.01 means a second of brushing takes 100 s. ``brush-sim run`` reports the
same ratio over its whole run (``summary.json``: steps x dt / wall time).

Pure Python: no rclpy import.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

__all__ = ["Metric", "METRICS", "PREFIXES", "REAL_TIME_FACTOR", "RealTimeFactor", "is_metric_key",
           "format_value"]


@dataclass(frozen=True)
class Metric:
    """One key of ``twin/metrics``: unit (SI, '' for counts and text) and meaning."""

    unit: str
    description: str


REAL_TIME_FACTOR = "real_time_factor"

METRICS: dict[str, Metric] = {
    "sim_time": Metric("s", "sim time of the twin"),
    "time_step": Metric("s", "DEM time step dt"),
    "device": Metric("", "Warp device of the DEM"),
    "filament_count": Metric("", "filaments of the tool"),
    "element_count": Metric("", "rigid elements of all filaments"),
    "mean_normal_force": Metric("N", "mean normal force F_n of the last chunk (-F_y, dynamometer frame)"),
    "mean_tangential_force": Metric("N", "mean tangential force F_t of the last chunk (F_x)"),
    REAL_TIME_FACTOR: Metric("", "sim time advanced / wall time elapsed while advancing "
                                 "(module doc of brush_msgs_py.metrics)"),
    "contact_area": Metric("m^2", "contact area A_c of the map window"),
    "pressure_max": Metric("Pa", "largest node pressure of the map window"),
    "pressure_mean": Metric("Pa", "mean pressure over the contact area"),
    "contact_frequency": Metric("Hz", "inter-filament contact onsets per second"),
    "contact_slot_overflow": Metric("", "contacts dropped because a contact slot list was full"),
    "effects": Metric("", "effects in use (name: on/off)"),
    "chunks": Metric("", "chunks advanced since the twin was built"),
    "workpiece_position_m": Metric("m", "followed workpiece position x y z in brush_tool"),
    "workpiece_velocity_m_s": Metric("m/s", "followed workpiece velocity x y z"),
    "spindle_speed_rad_s": Metric("rad/s", "followed spindle speed"),
    "input_mode": Metric("", "pose | twist | program"),
    "contact_map_preview_vmax_N": Metric("N", "force of the top colour of twin/contact_map/preview"),
    "lifecycle_state": Metric("", "unconfigured | inactive | active | finalized"),
    "health_status": Metric("", "ok | warn | stopped: the simulation's health guard"),
    "error": Metric("", "why the worker stopped"),
    "rejected_total": Metric("", "inputs refused since start"),
}
"""Every key of ``twin/metrics`` (units in :class:`Metric`)."""

PREFIXES = ("rejected/", "health/")
"""Key families: ``rejected/<topic>`` (count), ``rejected/<topic>/last_reason``,
``health/<name>`` (the health guard's bounds, maxima and warnings)."""


def is_metric_key(key: str) -> bool:
    """True for a key of :data:`METRICS` or of one of the :data:`PREFIXES` families."""
    return key in METRICS or key.startswith(PREFIXES)


def format_value(value: object) -> str:
    """The string of a metric value: floats with 6 significant digits, dicts as ``k: v, ...``."""
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, dict):
        return ", ".join(f"{k}: {format_value(v)}" for k, v in sorted(value.items()))
    if isinstance(value, (list, tuple)):
        return " ".join(format_value(v) for v in value)
    return str(value)


class RealTimeFactor:
    """Sim seconds advanced over wall seconds elapsed while running (the module doc's definition).

    ``start(sim_time)`` begins (or resumes) a running interval; ``update(sim_time)`` after each
    chunk; ``pause()`` ends the interval (paused time is not counted). ``value`` is NaN until some
    wall time has elapsed. ``clock`` returns wall seconds (default ``time.monotonic``).
    """

    def __init__(self, clock: Callable[[], float] = time.monotonic):
        self._clock = clock
        self._sim = 0.0  # sim seconds of closed intervals
        self._wall = 0.0  # wall seconds of closed intervals
        self._t0: float | None = None  # wall start of the open interval
        self._s0 = 0.0  # sim start of the open interval
        self._s1 = 0.0  # last sim time of the open interval

    @property
    def running(self) -> bool:
        return self._t0 is not None

    def start(self, sim_time: float) -> None:
        if self._t0 is None:
            self._t0, self._s0, self._s1 = self._clock(), float(sim_time), float(sim_time)

    def update(self, sim_time: float) -> None:
        if self._t0 is None:
            self.start(sim_time)
        self._s1 = float(sim_time)

    def pause(self) -> None:
        if self._t0 is not None:
            self._sim += self._s1 - self._s0
            self._wall += self._clock() - self._t0
            self._t0 = None

    @property
    def sim_seconds(self) -> float:
        return self._sim + (self._s1 - self._s0 if self._t0 is not None else 0.0)

    @property
    def wall_seconds(self) -> float:
        return self._wall + (self._clock() - self._t0 if self._t0 is not None else 0.0)

    @property
    def value(self) -> float:
        wall = self.wall_seconds
        return self.sim_seconds / wall if wall > 0 else math.nan
