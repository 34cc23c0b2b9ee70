"""ros2msg schema text in rosbag2's exact form.

Expected strings are assembled here by hand from the installed .msg files and the
rosbag2 rule (root text; then per dependency, depth first, sorted, once:
"\n" + 80 '=' + "\nMSG: <type as spelled in the field>\n" + its text),
without using the builder's dependency parsing.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from brush_msgs_py.schema import SchemaNotFoundError, message_definition, ros2msg_schema

SHARE = Path(sys.prefix) / "share"
SEP = "\n" + "=" * 80 + "\n"


def msg_file(pkg: str, name: str) -> str:
    return (SHARE / pkg / "msg" / f"{name}.msg").read_text()


def test_wrench_stamped_exact():
    expect = (
        msg_file("geometry_msgs", "WrenchStamped")
        + SEP + "MSG: geometry_msgs/Wrench\n" + msg_file("geometry_msgs", "Wrench")
        + SEP + "MSG: geometry_msgs/Vector3\n" + msg_file("geometry_msgs", "Vector3")
        + SEP + "MSG: std_msgs/Header\n" + msg_file("std_msgs", "Header")
        + SEP + "MSG: builtin_interfaces/Time\n" + msg_file("builtin_interfaces", "Time")
    )
    text = ros2msg_schema("geometry_msgs/msg/WrenchStamped")
    assert text == expect
    # spot check of the literal form: the root ends, a blank line, the delimiter, the name
    assert "Wrench wrench\n\n" + "=" * 80 + "\nMSG: geometry_msgs/Wrench\n#" in text
    assert text.count("MSG: geometry_msgs/Vector3\n") == 1  # force and torque share one definition
    assert ros2msg_schema("geometry_msgs/WrenchStamped") == expect


def test_image_exact():
    expect = (msg_file("sensor_msgs", "Image")
              + SEP + "MSG: std_msgs/Header\n" + msg_file("std_msgs", "Header")
              + SEP + "MSG: builtin_interfaces/Time\n" + msg_file("builtin_interfaces", "Time"))
    assert ros2msg_schema("sensor_msgs/msg/Image") == expect
    assert message_definition("sensor_msgs/msg/Image")[0] == "ros2msg"


def test_same_package_dependency_and_sorted_order():
    expect = (msg_file("sensor_msgs", "PointCloud2")
              + SEP + "MSG: sensor_msgs/PointField\n" + msg_file("sensor_msgs", "PointField")
              + SEP + "MSG: std_msgs/Header\n" + msg_file("std_msgs", "Header")
              + SEP + "MSG: builtin_interfaces/Time\n" + msg_file("builtin_interfaces", "Time"))
    assert ros2msg_schema("sensor_msgs/msg/PointCloud2") == expect


def test_primitive_only_type_has_no_delimiter():
    assert ros2msg_schema("std_msgs/msg/Float64") == msg_file("std_msgs", "Float64")


def test_schema_decodes_rclpy_bytes_with_mcap_ros2():
    """The text is usable: mcap_ros2's dynamic decoder reads rclpy-serialized bytes with it."""
    from mcap_ros2._dynamic import generate_dynamic
    from rclpy.serialization import serialize_message

    from brush_msgs_py.geometry import wrench_to_msg

    raw = serialize_message(wrench_to_msg([1.0, 2.0, 3.0], [4.0, 5.0, 6.0], stamp=7_000_000_008))
    decoders = generate_dynamic("geometry_msgs/msg/WrenchStamped",
                                ros2msg_schema("geometry_msgs/msg/WrenchStamped"))
    m = decoders["geometry_msgs/msg/WrenchStamped"](raw)
    assert (m.header.stamp.sec, m.header.stamp.nanosec) == (7, 8)
    assert (m.wrench.force.z, m.wrench.torque.x) == (3.0, 4.0)


def test_unknown_type():
    with pytest.raises(SchemaNotFoundError, match="no_such_msgs"):
        ros2msg_schema("no_such_msgs/msg/Thing")
    with pytest.raises(ValueError, match="expected"):
        ros2msg_schema("not a type")
