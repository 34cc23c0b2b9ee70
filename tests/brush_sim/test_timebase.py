"""brush_sim.timebase: stamps on the twin's time base, refusals naming both clocks."""

from __future__ import annotations

import pytest

from brush_sim.timebase import TimeBase, clock_of_stamp

WALL_NS = 1_765_790_000_123_456_789  # a wall-clock stamp in December 2025 [ns]


def test_sim_twin_refuses_a_wall_stamp_and_keeps_sim_stamps():
    tb = TimeBase(kind="sim", tolerance=1.0)
    why = tb.check(WALL_NS, now_s=0.012)
    assert why is not None and "wall-clock" in why and "sim time" in why and "0.012000" in why
    assert "use_sim_time true" in why and "\n" not in why
    assert tb.check(int(0.014 * 1e9), now_s=0.012) is None  # 2 ms ahead: a robot streaming ahead
    far = tb.check(int(5.0 * 1e9), now_s=0.012)
    assert far is not None and "ahead of" in far and "stamp_tolerance 1 s" in far
    assert tb.to_twin(int(0.25e9)) == 0.25 and tb.to_stamp_ns(0.25) == 250_000_000


def test_wall_twin_refuses_a_sim_stamp_and_maps_wall_stamps_to_twin_time():
    tb = TimeBase(kind="wall", origin_ns=WALL_NS, tolerance=0.5)
    why = tb.check(int(0.003 * 1e9), now_s=2.0)
    assert why is not None and "is sim time" in why and "wall clock" in why and "use_sim_time false" in why
    stamp = WALL_NS + 2_000_000_000 + 1
    assert tb.check(stamp, now_s=2.0) is None
    assert tb.to_twin(stamp) == pytest.approx(2.0 + 1e-9, abs=1e-15)  # ns kept: no 1.8e9 s float
    assert tb.to_stamp_ns(2.0) == WALL_NS + 2_000_000_000
    late = tb.check(WALL_NS + 1_000_000_000, now_s=2.0)
    assert late is not None and "1 s behind" in late and "stamp_tolerance 0.5 s" in late


def test_clock_of_stamp_and_bad_time_bases():
    assert clock_of_stamp(WALL_NS * 1e-9) == "wall" and clock_of_stamp(3600.0) == "sim"
    with pytest.raises(ValueError, match="expected 'sim' or 'wall'"):
        TimeBase(kind="gps")
    with pytest.raises(ValueError, match="tolerance"):
        TimeBase(kind="sim", tolerance=0.0)
