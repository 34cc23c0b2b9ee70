"""Helper process for test_ros_roundtrip: publishes WrenchStamped until killed (or 60 s).

Usage: python _wrench_publisher.py NAMESPACE
"""

import sys
import time

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor

from brush_msgs_py.contract import message_class, qos_profile_for_class, topic_name
from brush_msgs_py.geometry import wrench_to_msg


def main() -> int:
    ns = sys.argv[1]
    ctx = Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node("test_wrench_publisher", context=ctx)
    pub = node.create_publisher(message_class("wrench"), topic_name("wrench", ns),
                                qos_profile_for_class("reliable"))
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    print("ready", flush=True)
    seq = 0
    deadline = time.monotonic() + 60.0
    while time.monotonic() < deadline:
        pub.publish(wrench_to_msg([1.25, -2.5, 100.0 + seq], [0.0, 0.5, -0.75],
                                  stamp=1_000_000_000 * seq + 123))
        seq += 1
        executor.spin_once(timeout_sec=0.05)
    rclpy.shutdown(context=ctx)
    return 0


if __name__ == "__main__":
    sys.exit(main())
