"""The cell's transforms: written into a recorded bag (tf2_msgs is not installed here), read back
with rosbags; the torque reference point is the documented dynamometer origin."""

from __future__ import annotations

import os
import time

import numpy as np
import pytest

from brush_msgs_py.frames import CELL_FRAME, dynamometer_origin, static_transforms, workpiece_transform


def test_frames_and_cdr_round_trip():
    from brush_nodes.tf import deserialize_tf, serialize_tf

    tfs = static_transforms(thickness=0.02, stamp_ns=1_500_000_001) + [
        workpiece_transform((0.0, -0.07, 0.001), (0.5, 0.5, 0.5, 0.5), stamp_ns=7)]
    assert deserialize_tf(serialize_tf(tfs)) == tfs
    assert dynamometer_origin(0.02) == (0.0, -0.02, 0.0)
    with pytest.raises(ValueError, match="thickness"):
        dynamometer_origin(0.0)


@pytest.mark.ros
def test_recorder_writes_tf_and_rosbags_reads_it_back(rclpy_context, tmp_path):
    import rclpy
    import yaml
    from geometry_msgs.msg import PoseStamped
    from rosbags.highlevel import AnyReader

    from brush_msgs_py.contract import TOPICS, message_class, qos_profile
    from brush_msgs_py.geometry import wrench_to_msg
    from brush_msgs_py.stamps import to_stamp
    from brush_nodes.recorder import Recorder, RecorderConfig
    from brush_nodes.tf import BAG_NOTE_KEY, tf_available
    from brush_sim.scene import load_scene

    if tf_available():
        pytest.skip("tf2_msgs is installed: the twin publishes /tf itself and the recorder records it")
    ns = f"/tf{os.getpid()}"
    node = rclpy.create_node("tf_pub", context=rclpy_context, namespace=ns)
    pubs = {k: node.create_publisher(message_class(k), TOPICS[k].name, qos_profile(k))
            for k in ("wrench", "workpiece_pose")}
    names = [f"{ns}/{TOPICS[k].name}" for k in pubs]
    rec = Recorder(RecorderConfig(output=tmp_path / "b", topics=tuple(names)), context=rclpy_context).start()
    try:
        assert rec.wait_for_topics(names, timeout=60), rec.stats()
        t_end = time.monotonic() + 30
        while not all(p.get_subscription_count() for p in pubs.values()) and time.monotonic() < t_end:
            time.sleep(0.02)
        for i in range(20):
            pubs["wrench"].publish(wrench_to_msg([1.0, -2.0, 0.0], [0.0, 0.0, 0.1], stamp=i * 1_000_000))
            m = PoseStamped()
            m.header.stamp, m.header.frame_id = to_stamp(i * 20_000_000), "brush_tool"
            m.pose.position.y, m.pose.orientation.w = -0.0755 + 1e-5 * i, 1.0
            pubs["workpiece_pose"].publish(m)
            time.sleep(0.03)  # 30 ms apart in log time: every pose passes the 100 Hz limit
        t_end = time.monotonic() + 30
        while rec.stats()[names[1]].written < 20 and time.monotonic() < t_end:
            time.sleep(0.05)
    finally:
        rec.stop()
        node.destroy_node()
    meta = yaml.safe_load((tmp_path / "b" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert "written by the recorder from brush_msgs_py.frames" in meta["custom_data"][BAG_NOTE_KEY]
    static, moving = [], []
    with AnyReader([tmp_path / "b"]) as reader:
        conns = {c.topic: c for c in reader.connections}
        assert conns["/tf_static"].msgtype == conns["/tf"].msgtype == "tf2_msgs/msg/TFMessage"
        for conn, _t, raw in reader.messages(connections=[conns["/tf_static"], conns["/tf"]]):
            msg = reader.deserialize(raw, conn.msgtype)
            (static if conn.topic == "/tf_static" else moving).extend(msg.transforms)
    by_child = {t.child_frame_id: t for t in static}
    assert by_child["brush_tool"].header.frame_id == CELL_FRAME
    dyn = by_child["dynamometer"]
    assert dyn.header.frame_id == "workpiece"
    # the torque reference point: the plate's bottom centre (docs/contacts.md, Sensors), the
    # origin the DEM's dynamometer sensor uses for the same scene
    from brush_sim.twin import Twin

    scene = load_scene("seed1_round_brush", overrides=[
        "tool.filament_count=8", "model.elements_per_filament=3", "effects.inter_filament_contact=off"])
    sensor_origin = Twin(scene, device="cpu")._sim.sensors.spec.dynamometer_origin
    got = (dyn.transform.translation.x, dyn.transform.translation.y, dyn.transform.translation.z)
    np.testing.assert_allclose(got, (0.0, -scene.workpiece.thickness, 0.0), atol=0)
    np.testing.assert_allclose(got, sensor_origin, atol=0)
    assert (dyn.transform.rotation.x, dyn.transform.rotation.y, dyn.transform.rotation.z,
            dyn.transform.rotation.w) == (0.0, 0.0, 0.0, 1.0)
    # the moving workpiece frame follows the recorded poses
    assert len(moving) >= 15 and all(t.header.frame_id == "brush_tool" and t.child_frame_id == "workpiece"
                                     for t in moving)
    ys = [t.transform.translation.y for t in moving]
    stamps = [t.header.stamp.sec * 10**9 + t.header.stamp.nanosec for t in moving]
    np.testing.assert_allclose(ys, -0.0755 + 1e-5 * (np.array(stamps) / 20_000_000), atol=1e-12)
