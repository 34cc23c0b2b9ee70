"""Live Foxglove view: a real WebSocket client connects, subscribes, and receives a wrench and a
contact map; the server is read-only; the shipped layouts are the generated ones."""

from __future__ import annotations

import json
import struct
import threading
import time

import numpy as np
import pytest

from tests.brush_nodes._ros_helpers import spin_until

PROTOCOL = "foxglove.sdk.v1"  # the foxglove-sdk server's subprotocol


def test_map_with_colour_bar_scale():
    from brush_nodes.view import map_with_colour_bar

    values = np.zeros((6, 9))
    values[2, 3] = 4.0
    img, vmax = map_with_colour_bar(values, unit="N")
    assert vmax == 4.0 and img.dtype == np.uint8 and img.shape[0] >= 240
    assert img.shape[1] > 9 * (img.shape[0] // 6)  # the bar and its labels are to the right


def test_shipped_layouts_are_the_generated_ones(tmp_path):
    from brush_nodes.commands.view import LAYOUT_DIR, write_layouts

    for path in write_layouts(tmp_path):
        shipped = LAYOUT_DIR / path.name
        assert shipped.read_text() == path.read_text(), f"regenerate: brush-cell view --write-layouts {LAYOUT_DIR}"
        doc = json.loads(path.read_text())
        text = json.dumps(doc)
        assert "/brush_cell/dynamometer/wrench.wrench.force.y" in text and '"Image"' in text
        assert '"ThreeDee"' in text


@pytest.mark.ros
def test_websocket_client_receives_wrench_and_map(rclpy_context):
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from rclpy.executors import MultiThreadedExecutor
    from websockets.sync.client import connect

    from brush_msgs_py.contract import TOPICS, message_class, qos_profile
    from brush_msgs_py.geometry import GridInfo, map_metadata
    from brush_msgs_py.image import array_to_image
    from brush_nodes.view import CHANNELS, ViewNode, decode_message, serve

    view = ViewNode(plate=(0.1, 0.04, 0.02), context=rclpy_context)
    probe = rclpy.create_node("probe", context=rclpy_context, namespace="/brush_cell")
    pubs = {k: probe.create_publisher(message_class(k), TOPICS[k].name, qos_profile(k))
            for k in ("wrench", "contact_map", "contact_map_info")}
    ex = MultiThreadedExecutor(num_threads=2, context=rclpy_context)
    ex.add_node(view)
    ex.add_node(probe)
    stop = threading.Event()
    spinner = threading.Thread(target=lambda: [ex.spin_once(timeout_sec=0.05) for _ in iter(stop.is_set, True)],
                               daemon=True)
    server = serve(port=0)
    spinner.start()
    try:
        assert spin_until(_Null(), lambda: all(p.get_subscription_count() > 0 for p in pubs.values()), 20.0)
        with connect(f"ws://127.0.0.1:{server.port}", subprotocols=[PROTOCOL], open_timeout=20) as ws:
            info = json.loads(ws.recv(timeout=10))
            assert info["op"] == "serverInfo"
            assert not {"clientPublish", "services", "parameters", "parametersSubscribe"} & set(
                info.get("capabilities", [])), info  # read-only
            channels = {}
            t_end = time.monotonic() + 20
            while not {CHANNELS["wrench"], CHANNELS["contact_map"]} <= set(channels) and time.monotonic() < t_end:
                msg = ws.recv(timeout=10)
                if isinstance(msg, str) and json.loads(msg)["op"] == "advertise":
                    channels.update({c["topic"]: c for c in json.loads(msg)["channels"]})
            wrench_ch, map_ch = channels[CHANNELS["wrench"]], channels[CHANNELS["contact_map"]]
            assert map_ch["schemaName"] == "foxglove.RawImage" and wrench_ch["encoding"] == "json"
            ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                {"id": 1, "channelId": wrench_ch["id"]}, {"id": 2, "channelId": map_ch["id"]}]}))
            grid = np.zeros((6, 9), np.float32)
            grid[2, 3] = 0.5
            pubs["contact_map_info"].publish(map_metadata(GridInfo(resolution=2.5e-4, width=9, height=6,
                                                                   origin=(0.0, 0.0, 0.0), load_time_ns=0)))
            got: dict[int, bytes] = {}
            t_end = time.monotonic() + 30
            while len(got) < 2 and time.monotonic() < t_end:
                w = WrenchStamped()
                w.header.frame_id = "dynamometer"
                w.header.stamp.sec = 1
                w.wrench.force.y = -12.5
                pubs["wrench"].publish(w)
                pubs["contact_map"].publish(array_to_image(grid, "32FC1", frame_id="workpiece"))
                try:
                    msg = ws.recv(timeout=0.5)
                except TimeoutError:
                    continue
                if isinstance(msg, bytes) and msg[0] == 1:
                    sub, = struct.unpack_from("<I", msg, 1)
                    got.setdefault(sub, msg[13:])
        assert set(got) == {1, 2}, f"received subscriptions {sorted(got)}"
        wrench = decode_message(wrench_ch, got[1])
        assert wrench["wrench"]["force"]["y"] == -12.5 and wrench["header"]["frame_id"] == "dynamometer"
        image = decode_message(map_ch, got[2])  # foxglove.RawImage from the advertised schema
        width, height = image.width, image.height
        assert image.encoding == "rgb8" and image.frame_id == "workpiece"
        assert height >= 240 and width > 9 * (height // 6) and len(image.data) == image.step * height
        pixels = np.frombuffer(image.data, np.uint8).reshape(height, image.step // 3, 3)
        k = height // 6
        assert not np.array_equal(pixels[2 * k + 1, 3 * k + 1], pixels[0, 0])  # the loaded node stands out
    finally:
        server.stop()
        stop.set()
        spinner.join(timeout=5)
        ex.shutdown()
        view.destroy_node()
        probe.destroy_node()


class _Null:
    """spin_until's executor when another thread spins."""

    def spin_once(self, timeout_sec: float) -> None:
        time.sleep(timeout_sec)
