"""The recorder as a launcher node (RecorderNode): parameters, contract keys, finished bag."""

from __future__ import annotations

import os
import threading
import time

import pytest

pytestmark = pytest.mark.ros


def test_recorder_node_in_launcher(rclpy_context, tmp_path):
    import rclpy

    from brush_msgs_py.contract import message_class, qos_profile, topic_name
    from brush_msgs_py.geometry import wrench_to_msg
    from brush_msgs_py.bag.reader import BagReader
    from brush_nodes.launcher import build_nodes, close_nodes, load_launch_config, spin_until_signal

    ns = f"/rn{os.getpid()}"
    bag = tmp_path / "node_bag"
    kind = "brush_nodes.recorder:RecorderNode"  # the launcher's module:Class form
    cfg = load_launch_config({"namespace": ns, "nodes": {"rec": {"kind": kind, "parameters": {
        "output": str(bag), "topics": ["wrench"], "max_chunk_interval": 0.2}}}})
    nodes = build_nodes(cfg, context=rclpy_context)
    pub_node = rclpy.create_node("rn_pub", context=rclpy_context)
    pub = pub_node.create_publisher(message_class("wrench"), topic_name("wrench", ns),
                                    qos_profile("wrench"))
    rec = nodes[0].recorder
    name = topic_name("wrench", ns)
    sent = threading.Event()

    def publish():
        t_end = time.monotonic() + 60
        while pub.get_subscription_count() == 0 and time.monotonic() < t_end:
            time.sleep(0.05)
        for i in range(50):
            pub.publish(wrench_to_msg([float(i), 0, 0]))
            time.sleep(0.002)
        sent.set()

    def done() -> bool:
        st = rec.stats().get(name)
        return sent.is_set() and st is not None and st.written + st.dropped >= 50

    th = threading.Thread(target=publish, daemon=True)
    th.start()
    try:  # the launcher's spin loop installs signal handlers, so it runs in the main thread
        why = spin_until_signal(nodes, context=rclpy_context, until=done, duration=60.0)
        assert why == "until"
    finally:
        th.join(10)
        close_nodes(nodes)
        pub_node.destroy_node()
    st = rec.stats()[topic_name("wrench", ns)]
    assert st.written + st.dropped == 50 and st.written > 0
    s = BagReader(bag).summary()
    assert s.indexed and s.topics[topic_name("wrench", ns)].message_count == st.written
    assert (bag / "metadata.yaml").is_file()
