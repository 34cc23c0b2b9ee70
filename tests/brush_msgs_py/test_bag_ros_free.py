"""brush_msgs_py.bag (writer, reader, inspect, metadata) works without a ROS installation."""

from tests.brush_sim.test_no_ros import _probe


def test_bag_io_imports_no_rclpy():
    out = _probe(["brush_msgs_py.bag"], walk=True)
    for expected in ("brush_msgs_py.bag.writer", "brush_msgs_py.bag.reader", "brush_msgs_py.bag.inspect"):
        assert expected in out["imported"]
    assert not out["rclpy"], "a brush_msgs_py.bag module imports rclpy"
