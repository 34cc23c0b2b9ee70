"""The contract table: names, namespaces, QoS classes, importable types, frames."""

from __future__ import annotations

import pytest

from brush_msgs_py import contract as c

EXPECTED_KEYS = {"workpiece_pose", "workpiece_twist", "spindle_speed_cmd", "wrench", "contact_map",
                 "contact_map_info", "contact_map_preview", "contact_frequency",
                 "contact_frequency_info", "metrics", "filaments", "llts_profile",
                 "llts_heightmap", "clamps", "clamp_cloud", "debug_image", "clock",
                 "diagnostics", "llts_joint_state", "vision_diagnostics"}


def test_keys_and_names():
    assert set(c.TOPICS) == EXPECTED_KEYS
    assert c.topic_name("wrench") == "/brush_cell/dynamometer/wrench"
    assert c.topic_name("contact_map_info") == "/brush_cell/twin/contact_map/info"
    assert c.topic_name("clock") == "/clock" and c.topic_name("clock", "/other") == "/clock"
    assert c.topic_name("clamps", "/cell_2/left") == "/cell_2/left/vision/clamps"
    assert c.topic_name("clamps", "") == "/vision/clamps"
    with pytest.raises(ValueError, match="namespace"):
        c.topic_name("wrench", "brush_cell/")
    with pytest.raises(KeyError, match="unknown topic key"):
        c.topic_name("wrenches")
    names = [c.topic_name(k) for k in c.TOPICS]
    assert len(set(names)) == len(names)


def test_qos_and_types():
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

    assert c.qos_profile("clamps").durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert c.qos_profile("wrench").reliability == ReliabilityPolicy.BEST_EFFORT
    assert c.qos_profile("spindle_speed_cmd").reliability == ReliabilityPolicy.RELIABLE
    from geometry_msgs.msg import WrenchStamped
    assert c.message_class("wrench") is WrenchStamped
    for key, topic in c.TOPICS.items():
        cls = c.message_class(key)
        pkg, _, name = topic.type_name.split("/")
        assert cls.__name__ == name and cls.__module__.startswith(pkg)
    assert (c.TOOL_FRAME, c.WORKPIECE_FRAME, c.DYNAMOMETER_FRAME) == (
        "brush_tool", "workpiece", "dynamometer")
    with pytest.raises(ValueError, match="qos"):
        c.Topic(key="k", name="a", type_name="std_msgs/msg/Float64", qos="fast")
    with pytest.raises(ImportError, match="not installed"):
        c.import_message_type("no_such_msgs/msg/Thing")
