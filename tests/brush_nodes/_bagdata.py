"""Shared helpers for the bag tests: a small multi-type bag written without a ROS graph."""

from __future__ import annotations

from pathlib import Path

import numpy as np

T0 = 1_700_000_000_000_000_000  # [ns] log time of the first message


def sample_messages():
    """(topic, type, qos class, log_time_ns, message) for a few types, 1 kHz wrenches."""
    from std_msgs.msg import Float64

    from brush_msgs_py.geometry import poses_to_pose_array, wrench_to_msg
    from brush_msgs_py.image import array_to_image
    from brush_msgs_py.pointcloud import xyz_to_pointcloud

    out = []
    for i in range(200):
        t = T0 + i * 1_000_000
        out.append(("/c/dynamometer/wrench", "geometry_msgs/msg/WrenchStamped", "sensor", t,
                    wrench_to_msg([i * 0.5, -1.0, 2.0], [0.0, 0.0, i * 1e-3], stamp=t)))
        if i % 20 == 0:
            img = (np.arange(12, dtype=np.float32).reshape(3, 4) + i)
            out.append(("/c/twin/contact_map", "sensor_msgs/msg/Image", "sensor", t,
                        array_to_image(img, "32FC1", stamp=t, frame_id="workpiece")))
            xyz = np.column_stack([np.linspace(0, 1, 8), np.zeros(8), np.full(8, i * 1e-3)])
            out.append(("/c/llts/profile", "sensor_msgs/msg/PointCloud2", "sensor", t,
                        xyz_to_pointcloud(xyz, stamp=t)))
        if i % 50 == 0:
            out.append(("/c/spindle/speed_cmd", "std_msgs/msg/Float64", "reliable", t,
                        Float64(data=100.0 + i)))
    out.append(("/c/vision/clamps", "geometry_msgs/msg/PoseArray", "latched", T0 + 5,
                poses_to_pose_array(np.array([[0.01, 0.02, 0.0], [0.03, 0.0, 0.0]]))))
    out.sort(key=lambda m: m[3])
    return out


def write_sample_bag(path: Path, **options):
    """Write :func:`sample_messages` into a bag at ``path``; returns the message list."""
    from rclpy.serialization import serialize_message

    from brush_msgs_py.contract import qos_profile_for_class
    from brush_msgs_py.bag.writer import BagWriter, WriterOptions

    msgs = sample_messages()
    with BagWriter(path, WriterOptions(**options)) as w:
        handles = {}
        for topic, type_name, qos, t, msg in msgs:
            if topic not in handles:
                handles[topic] = w.add_topic(topic, type_name,
                                             offered_qos=[qos_profile_for_class(qos)])
            w.write(handles[topic], t, serialize_message(msg), publish_time_ns=t - 1000)
    return msgs
