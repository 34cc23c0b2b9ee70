"""`brush-cell record` as a process: SIGTERM finishes the file; SIGKILL leaves a file that the
reader recovers up to the last complete chunk (at most --max-chunk-interval of data lost)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest

pytestmark = pytest.mark.ros

CHUNK_INTERVAL = 0.25  # [s]
RATE = 200.0  # [Hz]


def _record_and_signal(ctx, tmp_path, sig):
    """Start the recorder, publish numbered wrenches, send ``sig``; return (proc, kill time [ns],
    published count, topic)."""
    import rclpy

    from brush_msgs_py.contract import qos_profile_for_class
    from brush_msgs_py.geometry import wrench_to_msg
    from geometry_msgs.msg import WrenchStamped

    topic = f"/sig{os.getpid()}/wrench"
    node = rclpy.create_node("test_sig_pub", context=ctx)
    pub = node.create_publisher(WrenchStamped, topic, qos_profile_for_class("reliable"))
    cmd = [sys.executable, "-m", "brush_nodes.cli", "record", topic, "-o", str(tmp_path / "b"),
           "--max-chunk-interval", str(CHUNK_INTERVAL), "--stats-json", str(tmp_path / "s.json")]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        t_end = time.monotonic() + 60  # interpreter start + discovery on a loaded machine
        while pub.get_subscription_count() == 0 and time.monotonic() < t_end:
            assert proc.poll() is None, proc.stdout.read()
            time.sleep(0.05)
        assert pub.get_subscription_count() > 0, "recorder never subscribed"
        i = 0
        t0 = time.monotonic()
        while time.monotonic() - t0 < 1.5:
            pub.publish(wrench_to_msg([float(i), 0.0, 0.0], stamp=time.time_ns()))
            i += 1
            time.sleep(1.0 / RATE)
        kill_ns = time.time_ns()
        proc.send_signal(sig)
        proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
        node.destroy_node()
    return proc, kill_ns, i, topic


def _forces(path):
    from rclpy.serialization import deserialize_message

    from brush_msgs_py.bag.reader import BagReader
    from geometry_msgs.msg import WrenchStamped

    out = []
    for m in BagReader(path).messages():
        if m.topic.type_name != "geometry_msgs/msg/WrenchStamped":
            continue  # the recorder's /tf_static (brush_nodes.tf)
        w = deserialize_message(m.data, WrenchStamped)
        out.append((int(w.wrench.force.x), w.header.stamp.sec * 10**9 + w.header.stamp.nanosec))
    return out


def test_sigterm_finishes_the_file(rclpy_context, tmp_path):
    from brush_msgs_py.bag.inspect import check_bag
    from brush_msgs_py.bag.reader import BagReader

    proc, _kill_ns, published, _topic = _record_and_signal(rclpy_context, tmp_path,
                                                           signal.SIGTERM)
    out = proc.stdout.read()
    assert proc.returncode == 0, out
    assert "stopped (SIGTERM)" in out
    bag = tmp_path / "b"
    assert (bag / "metadata.yaml").is_file()
    s = BagReader(bag).summary()
    assert s.indexed and not s.problems
    got = _forces(bag)
    ids = [i for i, _ in got]
    assert ids == list(range(ids[0], ids[0] + len(ids)))  # no holes
    assert published - 10 <= len(ids) <= published  # reliable: all but the last few in flight
    stats = json.loads((tmp_path / "s.json").read_text())
    assert next(iter(stats["topics"].values()))["dropped"] == 0
    res = check_bag(bag)
    assert res.ok, res.problems


def test_sigkill_leaves_recoverable_file(rclpy_context, tmp_path):
    from brush_msgs_py.bag.inspect import recover_bag
    from brush_msgs_py.bag.reader import BagReader
    from rosbags.highlevel import AnyReader

    proc, kill_ns, published, _topic = _record_and_signal(rclpy_context, tmp_path,
                                                          signal.SIGKILL)
    assert proc.returncode == -signal.SIGKILL
    bag = tmp_path / "b"
    assert not (bag / "metadata.yaml").exists()
    s = BagReader(bag).summary()
    assert not s.indexed and s.problems
    got = _forces(bag)
    ids = [i for i, _ in got]
    assert len(ids) > 0 and ids == list(range(ids[0], ids[0] + len(ids)))
    lost_s = (kill_ns - got[-1][1]) * 1e-9
    # one chunk interval, plus slack for a loaded machine (the writer thread may lag)
    assert lost_s <= CHUNK_INTERVAL + 0.75, f"lost {lost_s:.3f} s of data"
    n, _ = recover_bag(bag, tmp_path / "fixed")
    assert n == len(ids) + 1  # and the recorder's /tf_static (brush_nodes.tf)
    with AnyReader([tmp_path / "fixed"]) as r:
        assert sum(1 for _ in r.messages()) == n
