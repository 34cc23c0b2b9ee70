"""Bag writer: rosbags reads every message with the right type and content; rosbag2 form of
schemas, channel metadata and the metadata record; splits; disk full; damaged files."""

from __future__ import annotations

import errno
import io
from pathlib import Path

import numpy as np
import pytest
import yaml

from tests.brush_nodes._bagdata import T0, sample_messages, write_sample_bag

SENSOR_QOS_YAML = """\
- history: keep_last
  depth: 5
  reliability: best_effort
  durability: volatile
  deadline:
    sec: 0
    nsec: 0
  lifespan:
    sec: 0
    nsec: 0
  liveliness: system_default
  liveliness_lease_duration:
    sec: 0
    nsec: 0
  avoid_ros_namespace_conventions: false"""


def _rosbags_read(path: Path):
    from rosbags.highlevel import AnyReader

    out = []
    with AnyReader([path]) as r:
        for conn, t, raw in r.messages():
            out.append((conn.topic, conn.msgtype, t, r.deserialize(raw, conn.msgtype)))
    return out


def test_rosbags_reads_every_message(tmp_path):
    bag = tmp_path / "sample"
    msgs = write_sample_bag(bag, chunk_size=4096)
    assert sorted(p.name for p in bag.iterdir()) == ["metadata.yaml", "sample_0.mcap"]
    got = _rosbags_read(bag)
    assert len(got) == len(msgs)
    by_topic: dict[str, list] = {}
    for topic, msgtype, t, m in got:
        by_topic.setdefault(topic, []).append((msgtype, t, m))
    ref: dict[str, list] = {}
    for topic, type_name, _q, t, m in msgs:
        ref.setdefault(topic, []).append((type_name, t, m))
    assert by_topic.keys() == ref.keys()
    for topic in ref:
        assert [x[:2] for x in by_topic[topic]] == [x[:2] for x in ref[topic]]
    w = by_topic["/c/dynamometer/wrench"][57][2]
    assert (w.wrench.force.x, w.wrench.torque.z) == (57 * 0.5, 57e-3)
    assert w.header.frame_id == "dynamometer"
    img = by_topic["/c/twin/contact_map"][2][2]
    np.testing.assert_array_equal(np.frombuffer(bytes(img.data), "<f4").reshape(3, 4),
                                  np.arange(12, dtype=np.float32).reshape(3, 4) + 40)
    pc = by_topic["/c/llts/profile"][1][2]
    assert [f.name for f in pc.fields] == ["x", "y", "z"] and pc.width == 8
    assert by_topic["/c/spindle/speed_cmd"][3][2].data == 250.0
    assert len(by_topic["/c/vision/clamps"][0][2].poses) == 2


def test_rosbag2_form_of_schemas_channels_and_metadata(tmp_path):
    from mcap.reader import make_reader

    from brush_msgs_py.schema import ros2msg_schema

    bag = tmp_path / "form"
    write_sample_bag(bag)
    with open(bag / "form_0.mcap", "rb") as fh:
        reader = make_reader(fh)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        schemas = {s.name: s for s in summary.schemas.values()}
        assert all(s.encoding == "ros2msg" for s in schemas.values())
        assert schemas["sensor_msgs/msg/Image"].data.decode() == ros2msg_schema(
            "sensor_msgs/msg/Image")
        chans = {c.topic: c for c in summary.channels.values()}
        wrench = chans["/c/dynamometer/wrench"]
        assert wrench.message_encoding == "cdr"
        assert wrench.metadata["offered_qos_profiles"] == SENSOR_QOS_YAML
        # the hash discovery reports for WrenchStamped in Jazzy (from the installed type description)
        assert wrench.metadata["topic_type_hash"] == (
            "RIHS01_8dc3deaf06b2ab281f9f9a742a8961c328ca7cec16e3fd6586d3a5c83fa78f77")
        latched = yaml.safe_load(chans["/c/vision/clamps"].metadata["offered_qos_profiles"])
        assert latched[0]["durability"] == "transient_local" and latched[0]["depth"] == 1
        records = [m for m in reader.iter_metadata() if m.name == "rosbag2"]
        assert len(records) == 1
        meta = yaml.safe_load(records[0].metadata["serialized_metadata"])
        assert summary.chunk_indexes and all(c.compression == "zstd" for c in summary.chunk_indexes)
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    assert meta["message_count"] == len(sample_messages())
    assert meta["starting_time"]["nanoseconds_since_epoch"] == T0
    topics = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    assert topics["/c/dynamometer/wrench"]["message_count"] == 200
    assert topics["/c/dynamometer/wrench"]["topic_metadata"]["offered_qos_profiles"] == \
        yaml.safe_load(SENSOR_QOS_YAML)
    on_disk = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert on_disk == meta


def test_split_by_size(tmp_path):
    from rclpy.serialization import serialize_message

    from brush_msgs_py.geometry import wrench_to_msg
    from brush_msgs_py.bag.writer import BagWriter, WriterOptions

    bag = tmp_path / "split"
    data = serialize_message(wrench_to_msg([1.0, 2.0, 3.0], frame_id="x" * 100))  # ~180 B
    n = 2000  # ~420 kB with record overhead and indexes
    with BagWriter(bag, WriterOptions(chunk_size=8192, compression="none",
                                      split_size=128 * 1024)) as w:
        h = w.add_topic("/w", "geometry_msgs/msg/WrenchStamped")
        for i in range(n):
            w.write(h, T0 + i * 1000, data)
    sizes = [p.stat().st_size for p in sorted(bag.glob("*.mcap"))]
    assert len(sizes) >= 3
    assert all(sz < 128 * 1024 + 8192 + 4096 for sz in sizes)  # split + at most one chunk over
    assert len(_rosbags_read(bag)) == n


def test_split_by_duration(tmp_path):
    bag = tmp_path / "dsplit"
    msgs = write_sample_bag(bag, split_duration=0.05)
    files = sorted(bag.glob("*.mcap"))
    assert len(files) == 4  # 200 ms of log time in 50 ms files
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert [f["path"] for f in meta["files"]] == [f"dsplit_{i}.mcap" for i in range(4)]
    assert sum(f["message_count"] for f in meta["files"]) == len(msgs)
    assert len(_rosbags_read(bag)) == len(msgs)


class _FillingFile(io.FileIO):
    """A file that fails with ENOSPC once ``limit`` bytes were written."""

    limit = 30_000

    def write(self, b):
        if self.tell() + len(b) > self.limit:
            raise OSError(errno.ENOSPC, "No space left on device")
        return super().write(b)


def test_disk_full_gives_clear_error_and_readable_file(tmp_path):
    from rclpy.serialization import serialize_message

    from brush_msgs_py.geometry import wrench_to_msg
    from brush_msgs_py.bag.reader import BagReader
    from brush_msgs_py.bag.writer import BagWriteError, BagWriter, WriterOptions

    bag = tmp_path / "full"
    w = BagWriter(bag, WriterOptions(chunk_size=4096, compression="none"),
                  opener=lambda p: _FillingFile(p, "w"))
    h = w.add_topic("/w", "geometry_msgs/msg/WrenchStamped")
    written = 0
    with pytest.raises(BagWriteError, match="No space left on device") as err:
        for i in range(10_000):
            w.write(h, T0 + i, serialize_message(wrench_to_msg([i, 0, 0])))
            written += 1
    assert "last complete chunk" in str(err.value) and "bag recover" in str(err.value)
    with pytest.raises(BagWriteError):
        w.finish()
    size = (bag / "full_0.mcap").stat().st_size
    assert 0 < size <= _FillingFile.limit
    summary = BagReader(bag).summary()
    n = summary.topics["/w"].message_count
    assert 0 < n <= written and n > written - 4096 // 40  # at most one chunk of ~40 B messages lost
    assert n == w.message_count and n + h.lost == written  # the counts say what the file holds
    forces = [m.data for m in BagReader(bag).messages()]
    assert len(forces) == n


def _chunk_ends(file: Path):
    """(end offset, message count) of each chunk, read with mcap's own stream reader."""
    from mcap.records import Chunk, Message
    from mcap.stream_reader import StreamReader, breakup_chunk

    out = []
    with open(file, "rb") as fh:
        for rec in StreamReader(fh, emit_chunks=True).records:
            if isinstance(rec, Chunk):
                n = sum(isinstance(r, Message) for r in breakup_chunk(rec))
                out.append((fh.tell(), n))
    return out


def test_truncated_file_recovers_complete_chunks(tmp_path):
    from brush_msgs_py.bag.inspect import check_bag, recover_bag
    from brush_msgs_py.bag.reader import BagReader

    bag = tmp_path / "trunc"
    msgs = write_sample_bag(bag, chunk_size=4096)
    f = bag / "trunc_0.mcap"
    ends = _chunk_ends(f)
    assert len(ends) >= 5
    cut = (ends[3][0] + ends[4][0]) // 2  # inside the fifth chunk
    data = f.read_bytes()[:cut]
    damaged = tmp_path / "damaged.mcap"
    damaged.write_bytes(data)
    expected = sum(n for end, n in ends if end <= cut)
    s = BagReader(damaged).summary()
    assert not s.indexed and s.message_count == expected
    assert any("truncated" in p.message for p in s.problems)
    res = check_bag(damaged)
    assert not res.ok and any("rosbags" in p or "file problem" in p for p in res.problems)
    n, problems = recover_bag(damaged, tmp_path / "fixed")
    assert n == expected and problems
    assert len(_rosbags_read(tmp_path / "fixed")) == expected
    assert expected < len(msgs)


def test_corrupt_chunk_is_reported_and_skipped(tmp_path):
    from brush_msgs_py.bag.reader import BagReader

    bag = tmp_path / "corrupt"
    msgs = write_sample_bag(bag, chunk_size=4096, compression="none")
    f = bag / "corrupt_0.mcap"
    from mcap.reader import make_reader

    ends = _chunk_ends(f)
    with open(f, "rb") as fh:
        starts = sorted(c.chunk_start_offset for c in make_reader(fh).get_summary().chunk_indexes)
    raw = bytearray(f.read_bytes())
    pos = starts[2] + 200  # inside the third chunk's records (CRC no longer matches)
    raw[pos] ^= 0xFF
    f.write_bytes(bytes(raw))
    problems = []
    got = list(BagReader(bag).messages(problems=problems))
    assert any("chunk unreadable" in p.message for p in problems)
    assert len(got) == len(msgs) - ends[2][1]
    assert [m.log_time for m in got] == sorted(m.log_time for m in got)


def test_every_contract_type_reads_back_with_its_schema(tmp_path):
    """rosbags builds each type from the schema text in the bag (not from its own store)."""
    from rclpy.serialization import serialize_message
    from rosbags.highlevel import AnyReader

    from brush_msgs_py.contract import TOPICS, message_class, qos_profile, topic_name
    from brush_msgs_py.bag.writer import BagWriter

    bag = tmp_path / "all"
    with BagWriter(bag) as w:
        for i, key in enumerate(TOPICS):
            h = w.add_topic(topic_name(key), TOPICS[key].type_name, offered_qos=[qos_profile(key)])
            w.write(h, T0 + i, serialize_message(message_class(key)()))
    with AnyReader([bag]) as r:
        got = {c.topic: c.msgtype for c in r.connections}
    assert got == {topic_name(k): t.type_name for k, t in TOPICS.items()}
    from brush_msgs_py.bag.inspect import check_bag

    res = check_bag(bag)
    assert res.ok, res.problems
    assert sum(res.read.values()) == len(TOPICS)
    # rclpy (rmw_fastrtps) serializes an empty JointState to 44 B; rosbags reads 36 and allows 3 more
    assert res.padded == {topic_name("llts_joint_state"): 1}


def test_compression_choices_use_the_mcap_library_as_is(tmp_path):
    import mcap.writer as mw
    import zstandard

    from brush_msgs_py.bag.reader import BagReader

    sizes = {}
    for comp in ("zstd", "lz4", "none"):
        bag = tmp_path / comp
        msgs = write_sample_bag(bag, compression=comp)
        sizes[comp] = (bag / f"{comp}_0.mcap").stat().st_size
        got = [m.log_time for m in BagReader(bag).messages()]
        assert got == [m[3] for m in msgs]
    assert sizes["zstd"] < sizes["none"] and sizes["lz4"] < sizes["none"]
    assert mw.zstandard is zstandard  # no stand-in module patched into mcap
    from brush_msgs_py.bag.writer import WriterOptions
    from brush_sim.errors import UserError

    with pytest.raises(UserError, match="compression"):
        WriterOptions(compression="gzip")



def test_type_without_installed_msg_gets_its_schema_from_the_rosbags_typestore(tmp_path):
    from rosbags.highlevel import AnyReader

    from brush_msgs_py.bag.writer import BagWriter
    from brush_msgs_py.schema import SchemaNotFoundError, message_definition

    try:
        message_definition("tf2_msgs/msg/TFMessage")
        pytest.skip("tf2_msgs is installed here; the fallback is not exercised")
    except SchemaNotFoundError:
        pass
    bag = tmp_path / "tf"
    with BagWriter(bag) as w:
        h = w.add_topic("/tf", "tf2_msgs/msg/TFMessage")
    assert w.warnings == []
    assert h.schema_encoding == "ros2msg" and "MSG: geometry_msgs/TransformStamped" in h.schema_text
    with AnyReader([bag]) as r:
        assert [c.msgtype for c in r.connections] == ["tf2_msgs/msg/TFMessage"]
