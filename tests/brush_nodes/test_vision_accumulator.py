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


@pytest.mark.ros
def test_joint_state_angles_place_the_rows(rclpy_context):
    """rotation_source joint: u = R * angle(stamp), interpolated from llts/joint_state."""
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import JointState

    from brush_msgs_py.pointcloud import arrays_to_pointcloud
    from brush_msgs_py.stamps import to_stamp
    from brush_nodes.vision_node import VisionNode

    node = VisionNode(context=rclpy_context, parameter_overrides=[
        Parameter("rotation_source", value="joint"), Parameter("body_radius", value=0.05),
        Parameter("min_rows", value=1000)])
    try:
        # the body turns at 0.2 rad/s for 20 ms, then at 0.4 rad/s (the speed wavered)
        for t in np.arange(0.0, 0.0301, 0.002):
            angle = 0.2 * min(t, 0.02) + 0.4 * max(t - 0.02, 0.0)
            js = JointState(name=["body"], position=[angle])
            js.header.stamp = to_stamp(float(t))
            node._on_joint(js)
        x = (np.arange(8) * 1e-5).astype(np.float32)
        for i in range(30):  # one profile per ms
            node._on_profile(arrays_to_pointcloud({"x": x, "y": x * 0, "z": x * 0 + i},
                                                  stamp=to_stamp(i * 1_000_000)))
        assert node.rejects.total == 0, node.rejects.last
        scan, missing = node._take_scan()
        # R * 0.2 rad/s * 1 ms = 10 um per profile for 20 ms (the median spacing), then 20 um:
        # profiles 21..29 land on rows 22, 24, ..., 38 and the odd rows between stay empty
        assert scan.pitch[0] == pytest.approx(1e-5, rel=1e-6)
        h = scan.height
        assert h.shape == (39, 8) and missing == 9
        assert np.all(h[:21, 0] == np.arange(21)) and np.all(h[22::2, 0] == np.arange(21, 30))
        assert np.all(np.isnan(h[21::2, 0]))
    finally:
        node.destroy_node()
