"""A real WrenchStamped round trip between two processes (isolated ROS_DOMAIN_ID, localhost)."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.ros


def test_wrench_between_processes(rclpy_context, ros_domain_id):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from brush_msgs_py.contract import message_class, qos_profile_for_class, topic_name
    from brush_msgs_py.geometry import msg_to_wrench

    assert os.environ["ROS_DOMAIN_ID"] == str(ros_domain_id)
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    ns = f"/test_rt_{os.getpid()}"
    got = []
    node = rclpy.create_node("test_wrench_subscriber", context=rclpy_context)
    node.create_subscription(message_class("wrench"), topic_name("wrench", ns), got.append,
                             qos_profile_for_class("reliable"))
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(node)
    helper = Path(__file__).with_name("_wrench_publisher.py")
    proc = subprocess.Popen([sys.executable, str(helper), ns], stdout=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 45.0  # discovery on a loaded 2-core machine can be slow
        while len(got) < 3 and time.monotonic() < deadline and proc.poll() is None:
            executor.spin_once(timeout_sec=0.1)
    finally:
        proc.terminate()
        proc.wait(timeout=20)
        node.destroy_node()
    assert len(got) >= 3, "no WrenchStamped arrived from the publisher process within 45 s"
    for m in got:
        f, t, ns_stamp = msg_to_wrench(m)
        seq = (ns_stamp - 123) // 1_000_000_000
        assert ns_stamp == seq * 1_000_000_000 + 123
        np.testing.assert_array_equal(f, [1.25, -2.5, 100.0 + seq])
        np.testing.assert_array_equal(t, [0.0, 0.5, -0.75])
        assert m.header.frame_id == "dynamometer"
