"""What a process run of either level returns and how a reduced-tool pass is timed.

Shared by the DEM (:func:`brush_sim.dem.run.run_process`) and the realtime level
(:func:`brush_sim.realtime.run_realtime`), which run_process calls for a scene at
``model.fidelity: realtime``; brush_sim.dem.run re-exports these names.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from brush_sim.errors import ParameterError

__all__ = ["RunResult", "SectorPlan", "sector_plan", "check_max_time"]


@dataclass(frozen=True, kw_only=True)
class SectorPlan:
    sector: object  #: brush.Sector
    window: tuple[float, float]  #: [s] averaging window
    end_time: float  #: [s]
    contact_half_angle: float  #: [rad]


def sector_plan(scene, sector_deg: float, *, entry_margin_deg: float = 3.0, exit_margin_deg: float = 12.0) -> SectorPlan:
    """Sector and timing of a reduced round-brush run (brush_sim.dem.run module doc). The sector's leading edge is at
    the contact-zone entry at t = 0; the window runs from its leaving the zone (plus a margin for the
    trailing deflected tips) until the trailing edge reaches the entry."""
    from brush_sim.dem.brush import Sector

    tool, proc = scene.tool, scene.process
    if tool.kind != "round":
        raise ParameterError("sector_deg", "applies to round brushes only")
    omega = proc.omega(tool.tip_radius)
    if omega <= 0:
        raise ParameterError("sector_deg", "needs a positive spindle speed")
    r = tool.tip_radius
    phi_c = math.acos(max(-1.0, (r - proc.infeed) / r))
    theta = math.radians(sector_deg)
    entry = -math.pi / 2 - phi_c - math.radians(entry_margin_deg)
    t1 = (2 * phi_c + math.radians(entry_margin_deg + exit_margin_deg)) / omega
    t2 = theta / omega
    if t2 <= t1 * 1.1:
        need = math.degrees(2 * phi_c) + entry_margin_deg + exit_margin_deg
        raise ParameterError("sector_deg", f"{sector_deg:g} deg is too small for infeed {proc.infeed * 1e3:g} mm: the "
                        f"contact zone and margins span {need:.1f} deg; use at least {1.2 * need:.0f} deg")
    return SectorPlan(sector=Sector(start=entry - theta, angle=theta), window=(t1, t2), end_time=t2,
                      contact_half_angle=phi_c)


def check_max_time(max_time: float | None) -> None:
    """`ParameterError` unless ``max_time`` [s] is None or a positive finite sim time."""
    if max_time is not None and not (math.isfinite(max_time) and max_time > 0):
        raise ParameterError("max_time", f"{max_time:g}: expected a positive sim time in seconds")


@dataclass(kw_only=True)
class RunResult:
    """A process run: its summary (the DEM's :class:`brush_sim.dem.run.RunSummary`, or the realtime
    level's dict with the same keys), the wrench series and the maps."""

    summary: object
    times: np.ndarray  #: (n,) [s]
    force: np.ndarray  #: (n, 3) [N], dynamometer frame
    torque: np.ndarray  #: (n, 3) [N m]
    force_map: np.ndarray | None = None  #: (rows, cols) [N] mean normal force per node
    contact_frequency_map: np.ndarray | None = None  #: (rows, cols) [Hz]
    grid: object = None
    extra: dict = field(default_factory=dict)
