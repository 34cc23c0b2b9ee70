"""The twin's time base: sim time or the wall clock, and the stamps of commands on it (ROS-free).

The twin keeps its own time ``t`` [s] from 0 (the DEM and the realtime model run on it, so
float32 device times never carry 1.8e9 s). A :class:`TimeBase` maps stamps to that time and back:

* ``sim``: the twin is the clock (``/clock``); a stamp is the twin time itself.
* ``wall``: the twin runs paced by the wall clock from ``origin_ns`` (ROS/system time of the
  twin's t = 0, integer nanoseconds since 1970); a stamp ``s`` is ``t = s - origin``.

A command stamped on the other base (a wall-clock stamp near 1.8e9 s sent to a sim-time twin, a
sim-time stamp of a few seconds sent to a wall-clock twin), or further than ``tolerance`` [s] from
the twin's clock now, is refused by :meth:`TimeBase.check` with one line naming both clocks; it
never reaches the follower, so it cannot block later commands.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

__all__ = ["TimeBase", "WALL_STAMP_MIN_S", "clock_of_stamp"]

WALL_STAMP_MIN_S = 1.0e9
"""[s] stamps from here on are taken as wall-clock (since 1970: September 2001); below, sim time."""


def clock_of_stamp(stamp_s: float) -> str:
    """``'wall'`` or ``'sim'``: the clock a stamp [s] looks like it comes from."""
    return "wall" if stamp_s >= WALL_STAMP_MIN_S else "sim"


@dataclass(frozen=True, kw_only=True)
class TimeBase:
    """How the twin's time relates to message stamps (module doc).

    ``kind``: ``'sim'`` or ``'wall'``; ``origin_ns``: wall stamp of twin time 0 [ns] (0 for sim);
    ``tolerance`` [s]: largest distance of a command stamp from the twin's clock now.
    """

    kind: Literal["sim", "wall"]
    origin_ns: int = 0
    tolerance: float = 1.0

    def __post_init__(self) -> None:
        if self.kind not in ("sim", "wall"):
            raise ValueError(f"time base {self.kind!r}: expected 'sim' or 'wall'")
        if not (math.isfinite(self.tolerance) and self.tolerance > 0):
            raise ValueError(f"stamp tolerance {self.tolerance!r} s: expected a finite value > 0")
        if self.kind == "sim" and self.origin_ns != 0:
            raise ValueError("a sim time base has origin 0")

    @property
    def label(self) -> str:
        """``'sim time'`` or ``'wall clock'`` (for messages)."""
        return "sim time" if self.kind == "sim" else "wall clock"

    def to_twin(self, stamp_ns: int) -> float:
        """Twin time [s] of a stamp [ns]."""
        return (int(stamp_ns) - self.origin_ns) * 1e-9

    def to_stamp_ns(self, t: float) -> int:
        """Stamp [ns] of twin time ``t`` [s]."""
        return self.origin_ns + int(round(float(t) * 1e9))

    def check(self, stamp_ns: int, now_s: float) -> str | None:
        """None if a command stamped ``stamp_ns`` [ns] is on this time base, within ``tolerance``
        of the twin's clock ``now_s`` [s, twin time]; else the reason, naming both clocks."""
        stamp_s = int(stamp_ns) * 1e-9
        now_stamp = self.to_stamp_ns(now_s) * 1e-9
        mine = self.kind
        theirs = clock_of_stamp(stamp_s)
        if theirs != mine:
            return (f"stamp {stamp_s:.6f} s is {'wall-clock' if theirs == 'wall' else 'sim'} time, but "
                    f"the twin runs on {self.label} (now {now_stamp:.6f} s; use_sim_time "
                    f"{'true' if mine == 'sim' else 'false'}): command refused")
        off = stamp_s - now_stamp
        if abs(off) > self.tolerance:
            return (f"stamp {stamp_s:.6f} s is {abs(off):.6g} s {'ahead of' if off > 0 else 'behind'} the "
                    f"twin's {self.label} (now {now_stamp:.6f} s), more than stamp_tolerance "
                    f"{self.tolerance:g} s: command refused")
        return None
