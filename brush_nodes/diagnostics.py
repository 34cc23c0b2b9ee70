"""Node health on ``/diagnostics`` (diagnostic_msgs levels) that recovers once the cause is gone.

The level of a node is computed each time from its *current* causes (:class:`Cause`), never
latched: a refused input is a WARN for ``REJECT_HOLD_S`` wall seconds after the last refusal of
that source, then the level is OK again; a stopped worker or a failed detection is an ERROR until
the node is cleaned up and reconfigured (or the next detection succeeds). The causes are
gathered by :func:`twin_causes` and :func:`vision_causes` from the node's state, so the logic
is testable without ROS; :class:`DiagnosticsPublisher` puts them on ``/diagnostics`` once per
wall second (a steady-clock timer: sim time may crawl) and whenever asked.

Levels (``diagnostic_msgs/msg/DiagnosticStatus``): OK 0, WARN 1, ERROR 2, STALE 3.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any

__all__ = ["OK", "WARN", "ERROR", "STALE", "REJECT_HOLD_S", "Cause", "summarize", "reject_causes",
           "health_causes", "twin_causes", "vision_causes", "health_values", "DiagnosticsPublisher",
           "diagnostic_array", "simulation_health", "twin_report", "vision_report"]

OK, WARN, ERROR, STALE = 0, 1, 2, 3
LEVEL_NAMES = {OK: "OK", WARN: "WARN", ERROR: "ERROR", STALE: "STALE"}
REJECT_HOLD_S = 5.0
"""A refused input keeps its source at WARN this many wall seconds after the last refusal."""


@dataclass(frozen=True)
class Cause:
    """One reason for a level above OK (``level`` 1..3, ``message`` one line)."""

    level: int
    message: str


def summarize(causes: Iterable[Cause], *, ok_message: str = "ok") -> tuple[int, str]:
    """(highest level, messages of the causes at that level joined by '; ') or (OK, ok_message)."""
    causes = [c for c in causes if c.level > OK]
    if not causes:
        return OK, ok_message
    top = max(c.level for c in causes)
    return top, "; ".join(c.message for c in causes if c.level == top)


def reject_causes(recent: Mapping[str, str]) -> list[Cause]:
    """WARN causes for the sources refused within the hold time (``RejectLog.recent()``)."""
    return [Cause(WARN, f"rejected {src}: {why}") for src, why in sorted(recent.items())]


def health_causes(health: Mapping[str, Any] | None) -> list[Cause]:
    """Causes from a simulation health dict ``{status: ok|warn|stopped, warnings: [...], ...}``."""
    if not health:
        return []
    status = str(health.get("status", "ok"))
    warnings = [str(w) for w in health.get("warnings", ()) or ()]
    text = "; ".join(warnings) if warnings else f"health {status}"
    if status == "stopped":
        return [Cause(ERROR, f"simulation stopped by its health guard: {text}")]
    if status == "warn":
        return [Cause(WARN, text)]
    if status != "ok":
        return [Cause(WARN, f"health status {status!r} (expected ok, warn or stopped)")]
    return []


def health_values(health: Mapping[str, Any] | None) -> list[tuple[str, str]]:
    """Key/values of a health dict: ``health_status`` and ``health/<name>`` entries."""
    if not health:
        return []
    from brush_msgs_py.metrics import format_value

    out = [("health_status", str(health.get("status", "ok")))]
    for group in ("bounds", "maxima"):
        for k, v in sorted((health.get(group) or {}).items()):
            out.append((f"health/{group}/{k}", format_value(v)))
    for i, w in enumerate(health.get("warnings", ()) or ()):
        out.append((f"health/warning_{i}", str(w)))
    return out


def twin_causes(*, error: str | None, health: Mapping[str, Any] | None,
                recent_rejects: Mapping[str, str], rtf: float = math.nan,
                rtf_min: float = 0.0) -> list[Cause]:
    """The twin node's causes: a stopped worker (ERROR), the health guard, recent refusals, and a
    real-time factor below ``rtf_min`` (WARN; 0 = no check)."""
    causes = [Cause(ERROR, error)] if error else []
    causes += health_causes(health)
    causes += reject_causes(recent_rejects)
    if rtf_min > 0 and math.isfinite(rtf) and rtf < rtf_min:
        causes.append(Cause(WARN, f"real-time factor {rtf:.3g} below {rtf_min:g}"))
    return causes


def vision_causes(*, last_error: str | None, last_clamps: int | None, missing_rows: int = 0,
                  rows: int = 0, recent_rejects: Mapping[str, str]) -> list[Cause]:
    """The vision node's causes: the last detection failed (ERROR) or found nothing, or its scan
    missed more than 5 % of the rows (WARN); recent refusals (WARN). None = no scan yet."""
    causes = [Cause(ERROR, f"detection failed: {last_error}")] if last_error else []
    if last_error is None and last_clamps is not None:
        if last_clamps == 0:
            causes.append(Cause(WARN, "the last scan gave no clamps"))
        if rows and missing_rows > 0.05 * rows:
            causes.append(Cause(WARN, f"the last scan missed {missing_rows} of {rows} rows"))
    causes += reject_causes(recent_rejects)
    return causes


def diagnostic_array(statuses: list[Any], stamp: Any = None) -> Any:
    """A ``diagnostic_msgs/DiagnosticArray`` of ``statuses`` (stamp: builtin_interfaces/Time)."""
    from diagnostic_msgs.msg import DiagnosticArray

    arr = DiagnosticArray()
    if stamp is not None:
        arr.header.stamp = stamp
    arr.status = list(statuses)
    return arr


class DiagnosticsPublisher:
    """Publishes one node's status on ``/diagnostics`` every ``period`` wall seconds.

    ``collect()`` returns ``(level, message, values)``; the status is named
    ``<node name>: <what>`` with ``hardware_id``. ``publish()`` sends one now (thread-safe
    in rclpy). The timer runs on the steady clock so the rate holds under sim time.
    """

    def __init__(self, node: Any, *, what: str, hardware_id: str,
                 collect: Callable[[], tuple[int, str, list[tuple[str, Any]]]],
                 period: float = 1.0):
        from rclpy.clock import Clock, ClockType

        from brush_nodes.node_common import make_publisher

        self.node, self.what, self.hardware_id, self.collect = node, what, hardware_id, collect
        self.pub = make_publisher(node, "diagnostics")
        self.last: tuple[int, str] | None = None
        self.timer = node.create_timer(period, self.publish, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def status(self) -> Any:
        from brush_nodes.node_common import diagnostic_status

        level, message, values = self.collect()
        self.last = (level, message)
        return diagnostic_status(name=f"{self.node.get_name()}: {self.what}", hardware_id=self.hardware_id,
                                 level=level, message=message, values=values)

    def publish(self) -> None:
        self.pub.publish(diagnostic_array([self.status()], self.node.get_clock().now().to_msg()))


def simulation_health(twin: Any) -> Mapping[str, Any] | None:
    """The health dict of a twin's simulation (``twin.simulation.health`` or ``twin.health``), if any."""
    if twin is None:
        return None
    for owner in (getattr(twin, "simulation", None), twin):
        health = getattr(owner, "health", None) if owner is not None else None
        if isinstance(health, Mapping):
            return health
    return None


def twin_report(node: Any) -> tuple[int, str, list[tuple[str, Any]]]:
    """(level, message, values) of a twin node (``brush_nodes.twin_node.TwinNode``) now."""
    twin = getattr(node, "twin", None)
    health = simulation_health(twin)
    causes = twin_causes(error=node.error, health=health,
                         recent_rejects=node.rejects.recent(REJECT_HOLD_S))
    if twin is None:
        idle = "loading"
    elif getattr(node, "paused_now", lambda: node.params.paused)():
        idle = "paused"
    else:
        idle = "running"
    level, message = summarize(causes, ok_message=idle)
    return level, message, node.metric_values() + health_values(health)


def vision_report(node: Any) -> tuple[int, str, list[tuple[str, Any]]]:
    """(level, message, values) of a vision node (``brush_nodes.vision_node.VisionNode``) now."""
    rep = getattr(node, "last_report", None) or {}
    shape = rep.get("scan_shape") or (0, 0)
    causes = vision_causes(last_error=getattr(node, "last_error", None),
                           last_clamps=len(rep["clamps"]) if "clamps" in rep else None,
                           missing_rows=int(rep.get("missing_rows", 0)), rows=int(shape[0]),
                           recent_rejects=node.rejects.recent(REJECT_HOLD_S))
    idle = f"{len(rep['clamps'])} clamps" if "clamps" in rep else "waiting for a scan"
    level, message = summarize(causes, ok_message=idle)
    values = [("scans_done", node.scans_done)] + list(getattr(node, "last_values", []) or [])
    return level, message, values + node.rejects.values()
