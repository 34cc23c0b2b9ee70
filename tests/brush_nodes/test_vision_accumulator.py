"""Profile accumulation (ROS-free part of the vision node): rows placed by stamp, gaps as NaN."""

from __future__ import annotations

import numpy as np
import pytest

from brush_nodes.vision_node import ProfileAccumulator


def test_rows_by_stamp_with_a_dropped_profile():
    acc = ProfileAccumulator(max_points=100)
    x = np.arange(10) * 5e-6
    rate, speed = 1000.0, 0.0105  # profiles/s, surface speed [m/s] -> dy = 10.5 um
    kept = [i for i in range(12) if i != 7]  # profile 7 lost on the best-effort topic
    for i in kept:
        assert acc.add(100.0 + i / rate, x, np.full(10, float(i))) is None
    assert acc.add(100.0 + 5 / rate, x, np.zeros(10)) is not None  # not after the previous one
    assert "points" in acc.add(101.0, x[:5], np.zeros(5))  # point count changed
    assert "spacing" in acc.add(101.0, x * 2, np.zeros(10))  # point spacing changed
    height, dy, missing = acc.build(speed * acc.stamps)
    assert dy == pytest.approx(speed / rate, rel=1e-9)
    assert height.shape == (12, 10) and missing == 1
    assert np.all(np.isnan(height[7]))
    for i in kept:
        assert np.all(height[i] == i)
