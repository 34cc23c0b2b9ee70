"""Recorder with real rclpy publishers: rosbags reads every message with the right type and
content; QoS offers and type hashes as discovery reports them; drops are accounted for."""

from __future__ import annotations

import os
import time

import numpy as np
import pytest
import yaml

pytestmark = pytest.mark.ros


def _wait(pred, timeout: float, step: float = 0.02) -> bool:
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        if pred():
            return True
        time.sleep(step)
    return pred()


def test_record_round_trip(rclpy_context, tmp_path):
    import rclpy
    from rosbags.highlevel import AnyReader
    from std_msgs.msg import Float64

    from brush_msgs_py.contract import message_class, qos_profile, topic_name
    from brush_msgs_py.geometry import poses_to_pose_array, wrench_to_msg
    from brush_nodes.recorder import Recorder, RecorderConfig

    ns = f"/rt{os.getpid()}"
    names = {k: topic_name(k, ns) for k in ("wrench", "spindle_speed_cmd", "clamps")}
    node = rclpy.create_node("test_record_pub", context=rclpy_context)
    pubs = {k: node.create_publisher(message_class(k), names[k], qos_profile(k)) for k in names}
    # latched before the recorder exists: transient local must still deliver it
    pubs["clamps"].publish(poses_to_pose_array(np.array([[0.01, 0.0, 0.0], [0.0, 0.02, 0.0]]),
                                               frame_id="brush_tool"))
    rec = Recorder(RecorderConfig(output=tmp_path / "rt", topics=tuple(names.values()),
                                  exclude=(names["spindle_speed_cmd"] + "_not",)),
                   context=rclpy_context).start()
    try:
        assert rec.wait_for_topics(list(names.values()), timeout=60), rec.stats()
        assert _wait(lambda: all(p.get_subscription_count() >= 1 for p in pubs.values()), 30)
        n = 300
        for i in range(n):
            pubs["wrench"].publish(wrench_to_msg([float(i), 0.5, -1.0], [0, 0, 1e-3 * i],
                                                 stamp=1_000_000 * i))
            if i % 30 == 0:
                pubs["spindle_speed_cmd"].publish(Float64(data=float(i)))
            if i % 20 == 0:
                time.sleep(0.002)  # a realistic burst, not one giant write
        assert _wait(lambda: rec.stats()[names["wrench"]].received
                     + rec.stats()[names["wrench"]].dropped >= n, 30)
        assert _wait(lambda: rec.stats()[names["spindle_speed_cmd"]].written >= 10, 30)
        infos = {k: node.get_publishers_info_by_topic(v)[0] for k, v in names.items()}
    finally:
        stats = rec.stop()
        node.destroy_node()
    w = stats[names["wrench"]]
    assert w.written + w.dropped == n and w.written == w.received - w.queue
    assert stats[names["spindle_speed_cmd"]].written == 10 and stats[names["clamps"]].written == 1

    got: dict[str, list] = {}
    with AnyReader([tmp_path / "rt"]) as r:
        conns = {c.topic: c for c in r.connections}
        for conn, _t, raw in r.messages():
            got.setdefault(conn.topic, []).append(r.deserialize(raw, conn.msgtype))
    assert conns[names["wrench"]].msgtype == "geometry_msgs/msg/WrenchStamped"
    assert conns[names["clamps"]].msgtype == "geometry_msgs/msg/PoseArray"
    wrenches = got[names["wrench"]]
    assert len(wrenches) == w.written
    for m in wrenches:  # content derived from the sequence number
        i = int(m.wrench.force.x)
        assert m.header.stamp.nanosec == (1_000_000 * i) % 1_000_000_000
        assert (m.wrench.force.y, m.wrench.torque.z) == (0.5, pytest.approx(1e-3 * i))
    assert [m.data for m in got[names["spindle_speed_cmd"]]] == [float(i) for i in range(0, n, 30)]
    assert got[names["clamps"]][0].poses[1].position.y == 0.02

    from mcap.reader import make_reader

    with open(tmp_path / "rt" / "rt_0.mcap", "rb") as fh:
        chans = {c.topic: c for c in make_reader(fh).get_summary().channels.values()}
    for key, expect in (("wrench", ("best_effort", "volatile")),
                        ("spindle_speed_cmd", ("reliable", "volatile")),
                        ("clamps", ("reliable", "transient_local"))):
        meta = chans[names[key]].metadata
        offers = yaml.safe_load(meta["offered_qos_profiles"])
        assert len(offers) == 1
        assert (offers[0]["reliability"], offers[0]["durability"]) == expect
        assert list(offers[0]) == ["history", "depth", "reliability", "durability", "deadline",
                                   "lifespan", "liveliness", "liveliness_lease_duration",
                                   "avoid_ros_namespace_conventions"]
        assert offers[0]["deadline"] == {"sec": 9223372036, "nsec": 854775807}  # infinite
        assert meta["topic_type_hash"] == str(infos[key].topic_type_hash)
        assert meta["topic_type_hash"].startswith("RIHS01_")


def test_selection_rules(tmp_path):
    from brush_nodes.recorder import RecorderConfig
    from brush_sim.errors import UserError

    c = RecorderConfig(output=tmp_path / "x", regex=r"/brush_cell/twin/.*",
                       exclude_regex=r".*/preview", topics=("/clock",))
    assert c.selects("/brush_cell/twin/contact_map") and c.selects("/clock")
    assert not c.selects("/brush_cell/twin/contact_map/preview")
    assert not c.selects("/brush_cell/dynamometer/wrench")
    a = RecorderConfig(output=tmp_path / "x", all_topics=True, exclude=("/rosout",))
    assert a.selects("/anything") and not a.selects("/rosout") and not a.selects("/x/_hidden")
    with pytest.raises(UserError, match="nothing selected"):
        RecorderConfig(output=tmp_path / "x")
    with pytest.raises(UserError, match="not a valid regex"):
        RecorderConfig(output=tmp_path / "x", regex="(")


def test_disk_full_stops_recording_with_counts(rclpy_context, tmp_path, monkeypatch):
    import errno
    import io

    import rclpy

    import brush_nodes.recorder as recorder_mod
    from brush_msgs_py.contract import qos_profile_for_class
    from brush_msgs_py.geometry import wrench_to_msg
    from brush_msgs_py.bag.reader import BagReader
    from brush_msgs_py.bag.writer import BagWriter
    from geometry_msgs.msg import WrenchStamped

    class Filling(io.FileIO):
        def write(self, b):
            if self.tell() + len(b) > 20_000:
                raise OSError(errno.ENOSPC, "No space left on device")
            return super().write(b)

    monkeypatch.setattr(recorder_mod, "BagWriter",
                        lambda *a, **k: BagWriter(*a, **k, opener=lambda p: Filling(p, "w")))
    topic = f"/full{os.getpid()}/w"
    node = rclpy.create_node("test_full_pub", context=rclpy_context)
    pub = node.create_publisher(WrenchStamped, topic, qos_profile_for_class("reliable"))
    from brush_msgs_py.bag.writer import WriterOptions
    from brush_nodes.recorder import Recorder, RecorderConfig

    rec = Recorder(RecorderConfig(output=tmp_path / "full", topics=(topic,),
                                  writer=WriterOptions(chunk_size=4096, compression="none")),
                   context=rclpy_context).start()
    try:
        assert rec.wait_for_topics([topic], timeout=60)
        assert _wait(lambda: pub.get_subscription_count() > 0, 30)
        sent = 0
        t_end = time.monotonic() + 30
        while rec.error is None and time.monotonic() < t_end:
            pub.publish(wrench_to_msg([float(sent), 0, 0]))
            sent += 1
            if sent % 50 == 0:
                time.sleep(0.01)
        assert rec.error and "No space left on device" in rec.error
    finally:
        stats = rec.stop()
        node.destroy_node()
    s = stats[topic]
    assert s.failed > 0
    readable = BagReader(tmp_path / "full").summary().topics[topic].message_count
    assert readable == s.written  # the counts say exactly what the file holds
    assert rec.report()["error"] == rec.error
