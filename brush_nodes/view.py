"""Live Foxglove view of the cell: ``brush-cell view`` (a Foxglove WebSocket server, foxglove-sdk).

A separate node (its own process with ``brush-cell view``, so the twin's worker never waits for
it) subscribes to the contract topics and logs to Foxglove channels:

=====================================  ======================================  ====================
channel                                from                                    shown as
=====================================  ======================================  ====================
``/brush_cell/dynamometer/wrench``     ``dynamometer/wrench``                  Plot (JSON, the
                                                                               WrenchStamped paths)
``/brush_cell/view/contact_map``       ``twin/contact_map`` [N per node]       Image (rgb8, colour
                                                                               bar with its scale)
``/brush_cell/view/pressure_map``      same / node area [Pa]                   Image (rgb8, bar)
``/brush_cell/view/scene``             ``twin/filaments``, the plate           3D (SceneUpdate:
                                                                               lines in brush_tool,
                                                                               a cube in workpiece)
``/tf``                                brush_msgs_py.frames + workpiece pose   3D (FrameTransforms)
``/brush_cell/twin/metrics``           ``twin/metrics``                        Raw Messages / Plot
=====================================  ======================================  ====================

The server listens on 127.0.0.1 unless a host is given, and is read-only: it advertises no
capability (clients cannot publish, call services, or read or set parameters) unless
``--allow-client-publish`` is given, which lets a client publish ``std_msgs/Float64``-shaped
JSON (``{"data": x}``) on ``spindle/speed_cmd`` only: anyone who can reach the port can then
change the spindle speed command (the twin still refuses values above ``max_spindle_speed``).
Layouts for the live view and for bags: :func:`layout` (shipped as
``brush_nodes/layouts/*.json``, ``brush-cell view --write-layouts DIR``).
"""

from __future__ import annotations

import json
import math
import threading
from typing import Any

import numpy as np

from brush_msgs_py.frames import (CELL_FRAME, TF_TOPIC, static_transforms, workpiece_transform)
from brush_msgs_py.contract import TOOL_FRAME, WORKPIECE_FRAME, topic_name

__all__ = ["CHANNELS", "map_with_colour_bar", "wrench_json", "metrics_json", "ViewNode", "layout",
           "serve"]

CHANNELS = {
    "wrench": "/brush_cell/dynamometer/wrench",
    "contact_map": "/brush_cell/view/contact_map",
    "pressure_map": "/brush_cell/view/pressure_map",
    "scene": "/brush_cell/view/scene",
    "tf": TF_TOPIC,
    "metrics": "/brush_cell/twin/metrics",
}
"""Foxglove channel topics of the live view."""

_WRENCH_SCHEMA = {
    "type": "object", "title": "brush_cell.Wrench",
    "properties": {
        "header": {"type": "object", "properties": {"frame_id": {"type": "string"},
                                                    "stamp": {"type": "object"}}},
        "wrench": {"type": "object", "properties": {
            "force": {"type": "object", "description": "[N]"},
            "torque": {"type": "object", "description": "[N m] about the dynamometer origin"}}}}}


def _stamp_ns(stamp: Any) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def wrench_json(msg: Any) -> dict:
    """A WrenchStamped as the JSON the view logs (same field paths as the ROS message)."""
    f, m = msg.wrench.force, msg.wrench.torque
    return {"header": {"frame_id": msg.header.frame_id,
                       "stamp": {"sec": int(msg.header.stamp.sec), "nanosec": int(msg.header.stamp.nanosec)}},
            "wrench": {"force": {"x": f.x, "y": f.y, "z": f.z}, "torque": {"x": m.x, "y": m.y, "z": m.z}}}


def metrics_json(msg: Any) -> dict:
    """twin/metrics (DiagnosticArray) as ``{level, message, values: {key: float or str}}``."""
    if not msg.status:
        return {}
    st = msg.status[0]
    values: dict[str, Any] = {}
    for kv in st.values:
        try:
            v: Any = float(kv.value)
            values[kv.key] = v if math.isfinite(v) else kv.value
        except ValueError:
            values[kv.key] = kv.value
    level = st.level[0] if isinstance(st.level, bytes) else int(st.level)
    return {"name": st.name, "level": level, "message": st.message, "values": values}


def map_with_colour_bar(values: np.ndarray, *, unit: str, min_height: int = 240) -> tuple[np.ndarray, float]:
    """An rgb8 image of a scalar map (viridis, 0 .. max) with a colour bar and its scale on the right.

    The map is enlarged by whole pixels to at least ``min_height`` rows (nearest neighbour, so
    node cells stay sharp). Returns (image (H, W, 3) uint8, vmax [unit]).
    """
    import cv2

    from brush_msgs_py.image import colormap_rgb8

    rgb, _, vmax = colormap_rgb8(np.asarray(values, float), vmin=0.0)
    k = max(1, int(math.ceil(min_height / max(rgb.shape[0], 1))))
    img = np.repeat(np.repeat(rgb, k, axis=0), k, axis=1)
    h = img.shape[0]
    bar_w, label_w = 16, 96
    ramp = np.linspace(vmax, 0.0, h)[:, None] * np.ones((1, bar_w))
    bar, _, _ = colormap_rgb8(ramp, vmin=0.0, vmax=vmax)
    labels = np.full((h, label_w, 3), 255, np.uint8)
    for frac in (0.0, 0.5, 1.0):
        y = int(round((1.0 - frac) * (h - 1)))
        y_text = min(max(y + 4, 12), h - 3)
        cv2.putText(labels, f"{frac * vmax:.3g}", (4, y_text), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1,
                    cv2.LINE_AA)
    cv2.putText(labels, f"[{unit}]", (4, h // 2 + 18 if h > 60 else h - 3), cv2.FONT_HERSHEY_SIMPLEX, 0.4,
                (0, 0, 0), 1, cv2.LINE_AA)
    gap = np.full((h, 4, 3), 255, np.uint8)
    return np.ascontiguousarray(np.concatenate([img, gap, bar, labels], axis=1)), float(vmax)


def _ts(ns: int) -> Any:
    from foxglove.messages import Timestamp

    return Timestamp(sec=int(ns // 1_000_000_000), nsec=int(ns % 1_000_000_000))


def _frame_transforms(transforms: list) -> Any:
    from foxglove.messages import FrameTransform, FrameTransforms, Quaternion, Vector3

    return FrameTransforms(transforms=[FrameTransform(
        timestamp=_ts(t.stamp_ns), parent_frame_id=t.parent, child_frame_id=t.child,
        translation=Vector3(x=t.translation[0], y=t.translation[1], z=t.translation[2]),
        rotation=Quaternion(x=t.rotation[0], y=t.rotation[1], z=t.rotation[2], w=t.rotation[3]))
        for t in transforms])


class _Foxglove:
    """The view's Foxglove channels (created once the server runs)."""

    def __init__(self) -> None:
        import foxglove
        from foxglove.channels import FrameTransformsChannel, RawImageChannel, SceneUpdateChannel

        self.wrench = foxglove.Channel(CHANNELS["wrench"], schema=_WRENCH_SCHEMA, message_encoding="json")
        self.metrics = foxglove.Channel(CHANNELS["metrics"], schema={"type": "object"}, message_encoding="json")
        self.contact_map = RawImageChannel(CHANNELS["contact_map"])
        self.pressure_map = RawImageChannel(CHANNELS["pressure_map"])
        self.scene = SceneUpdateChannel(CHANNELS["scene"])
        self.tf = FrameTransformsChannel(CHANNELS["tf"])

    def close(self) -> None:
        for ch in (self.wrench, self.metrics, self.contact_map, self.pressure_map, self.scene, self.tf):
            ch.close()


def _node_base() -> type:
    from rclpy.node import Node

    return Node


class ViewNode(_node_base()):  # type: ignore[misc]
    """Subscribes to the cell's topics and logs them to the Foxglove channels (module doc).

    ``plate``: (size x [m], size z [m], thickness [m]) of the workpiece cube; ``orientation``
    (x, y, z, w) of the workpiece in brush_tool (the scene's program). ``max_wrench_rate`` [Hz wall]
    limits the wrench plot (the twin samples at 10 kHz of sim time: every sample while the twin is
    slower than real time /10); ``max_map_rate`` [Hz wall] limits the map images (each is a
    colour-mapped copy of the map)."""

    def __init__(self, *, plate: tuple[float, float, float], orientation=(0.0, 0.0, 0.0, 1.0),
                 name: str = "view", namespace: str = "/brush_cell", context: Any = None,
                 max_wrench_rate: float = 1000.0, max_map_rate: float = 5.0):
        super().__init__(name, namespace=namespace, context=context)
        from brush_nodes.node_common import make_subscription

        self.plate = tuple(float(v) for v in plate)
        self.orientation = tuple(float(v) for v in orientation)
        self.fg = _Foxglove()
        self.counts = {k: 0 for k in CHANNELS}
        self._node_area: float | None = None
        self._lock = threading.Lock()
        self._lines: np.ndarray | None = None
        self._lines_frame = TOOL_FRAME
        make_subscription(self, "wrench", self._on_wrench, depth=1000)
        make_subscription(self, "contact_map", self._on_map)
        make_subscription(self, "contact_map_info", self._on_info)
        make_subscription(self, "metrics", self._on_metrics)
        make_subscription(self, "filaments", self._on_filaments)
        make_subscription(self, "workpiece_pose", self._on_pose, depth=1000)
        self._tf_next = 0
        self._wrench_period = 1.0 / max_wrench_rate if max_wrench_rate > 0 else 0.0
        self._wrench_next = 0.0
        self._map_period = 1.0 / max_map_rate if max_map_rate > 0 else 0.0
        self._map_next = 0.0
        self._send_static()
        from rclpy.clock import Clock, ClockType

        self.create_timer(1.0, self._send_static, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _send_static(self) -> None:
        self.fg.tf.log(_frame_transforms(static_transforms(thickness=self.plate[2])))
        self._send_scene(0)

    def _on_wrench(self, msg: Any) -> None:
        import time

        now = time.monotonic()
        if now < self._wrench_next:
            return
        self._wrench_next = now + self._wrench_period
        self.fg.wrench.log(json.dumps(wrench_json(msg)), log_time=_stamp_ns(msg.header.stamp) or None)
        self.counts["wrench"] += 1

    def _on_metrics(self, msg: Any) -> None:
        self.fg.metrics.log(json.dumps(metrics_json(msg)))
        self.counts["metrics"] += 1

    def _on_info(self, msg: Any) -> None:
        self._node_area = float(msg.resolution) ** 2

    def _on_map(self, msg: Any) -> None:
        from foxglove.messages import RawImage

        from brush_msgs_py.image import image_to_array

        import time

        now = time.monotonic()
        if now < self._map_next:
            return
        self._map_next = now + self._map_period
        arr = image_to_array(msg)
        ns = _stamp_ns(msg.header.stamp)
        for key, values, unit in (("contact_map", arr, "N"),
                                  ("pressure_map", arr / self._node_area if self._node_area else None, "Pa")):
            if values is None:
                continue
            img, _ = map_with_colour_bar(values, unit=unit)
            getattr(self.fg, key).log(RawImage(timestamp=_ts(ns), frame_id=WORKPIECE_FRAME, width=img.shape[1],
                                               height=img.shape[0], encoding="rgb8", step=img.shape[1] * 3,
                                               data=img.tobytes()))
            self.counts[key] += 1

    def _on_filaments(self, msg: Any) -> None:
        pts = [p for m in msg.markers for p in m.points]
        if not pts:
            return
        with self._lock:
            self._lines = np.array([[p.x, p.y, p.z] for p in pts])
            self._lines_frame = msg.markers[0].header.frame_id or TOOL_FRAME
        self._send_scene(_stamp_ns(msg.markers[0].header.stamp))

    def _send_scene(self, ns: int) -> None:
        from foxglove.messages import (Color, CubePrimitive, LinePrimitive, LinePrimitiveLineType, Point3,
                                       Pose, Quaternion, SceneEntity, SceneUpdate, Vector3)

        sx, sz, th = self.plate
        ident = Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)
        plate = SceneEntity(timestamp=_ts(ns), frame_id=WORKPIECE_FRAME, id="workpiece", cubes=[CubePrimitive(
            pose=Pose(position=Vector3(x=0.0, y=-th / 2, z=0.0), orientation=ident),
            size=Vector3(x=sx, y=th, z=sz), color=Color(r=0.6, g=0.65, b=0.7, a=0.6))])
        entities = [plate]
        with self._lock:
            lines, frame = self._lines, self._lines_frame
        if lines is not None:
            entities.append(SceneEntity(timestamp=_ts(ns), frame_id=frame, id="filaments", lines=[LinePrimitive(
                type=LinePrimitiveLineType.LineList, pose=Pose(position=Vector3(x=0.0, y=0.0, z=0.0),
                                                               orientation=ident),
                thickness=2.0, scale_invariant=True,
                points=[Point3(x=float(x), y=float(y), z=float(z)) for x, y, z in lines],
                color=Color(r=0.9, g=0.6, b=0.1, a=1.0))]))
        self.fg.scene.log(SceneUpdate(entities=entities))
        self.counts["scene"] += 1

    def _on_pose(self, msg: Any) -> None:
        ns = _stamp_ns(msg.header.stamp)
        if ns < self._tf_next:  # at most 50 transforms per second of stamps
            return
        self._tf_next = ns + 20_000_000
        p, q = msg.pose.position, msg.pose.orientation
        tf = workpiece_transform((p.x, p.y, p.z), (q.x, q.y, q.z, q.w), stamp_ns=ns)
        self.fg.tf.log(_frame_transforms([tf]))
        self.counts["tf"] += 1

    def destroy_node(self) -> None:
        self.fg.close()
        super().destroy_node()


def layout(kind: str = "live", namespace: str = "/brush_cell") -> Any:
    """The Foxglove layout of the live view (``live``) or of a recorded bag (``bag``)."""
    from foxglove.layouts import (DiagnosticsSummaryPanel, ImageConfig, ImageModeConfig, ImagePanel, Layout,
                                  PlotConfig, PlotPanel, PlotSeries, RawMessagesConfig, RawMessagesPanel,
                                  SplitContainer, SplitItem, ThreeDeeConfig, ThreeDeePanel)

    if kind not in ("live", "bag"):
        raise ValueError(f"layout kind {kind!r}: expected live or bag")
    wrench = topic_name("wrench", namespace)
    plot = PlotPanel(title="wrench [N] (dynamometer frame)", config=PlotConfig(
        y_axis_label="N", paths=[PlotSeries(value=f"{wrench}.wrench.force.{a}", label=f"F_{a} [N]",
                                            timestamp_method="headerStamp") for a in "xyz"]))
    if kind == "live":
        maps = [ImagePanel(title="contact map [N] (colour bar)", config=ImageConfig(
                    image_mode=ImageModeConfig(image_topic=CHANNELS["contact_map"]))),
                ImagePanel(title="pressure map [Pa] (colour bar)", config=ImageConfig(
                    image_mode=ImageModeConfig(image_topic=CHANNELS["pressure_map"])))]
        scene_topics = {CHANNELS["scene"]: {"visible": True}}
        metrics_topic = CHANNELS["metrics"]
        rtf_path = f"{CHANNELS['metrics']}.values.real_time_factor"
    else:
        cmap = topic_name("contact_map", namespace)
        maps = [ImagePanel(title="contact map [N] (32FC1, turbo 0..max)", config=ImageConfig(
                    image_mode=ImageModeConfig(image_topic=cmap, color_mode="colormap", color_map="turbo"))),
                ImagePanel(title="contact map preview (rgb8; scale: metrics contact_map_preview_vmax_N)",
                           config=ImageConfig(image_mode=ImageModeConfig(
                               image_topic=topic_name("contact_map_preview", namespace))))]
        scene_topics = {topic_name("filaments", namespace): {"visible": True}}
        metrics_topic = topic_name("metrics", namespace)
        rtf_path = f"{metrics_topic}.status[0].values[:]{{key==\"real_time_factor\"}}.value"
    three = ThreeDeePanel(title="filaments and workpiece", config=ThreeDeeConfig(
        follow_tf=CELL_FRAME, topics={k: _topic_settings(v) for k, v in scene_topics.items()}))
    rtf = PlotPanel(title="real-time factor", config=PlotConfig(paths=[PlotSeries(value=rtf_path, label="RTF")]))
    raw = RawMessagesPanel(title="twin metrics", config=RawMessagesConfig(topic_path=metrics_topic))
    left = SplitContainer(direction="column", items=[SplitItem(content=plot, proportion=1),
                                                     SplitItem(content=rtf, proportion=0.5)])
    middle = SplitContainer(direction="column", items=[SplitItem(content=m) for m in maps])
    right = SplitContainer(direction="column", items=[SplitItem(content=three, proportion=2),
                                                      SplitItem(content=raw, proportion=1),
                                                      SplitItem(content=DiagnosticsSummaryPanel(title="/diagnostics"),
                                                                proportion=1)])
    return Layout(content=SplitContainer(direction="row", items=[
        SplitItem(content=left), SplitItem(content=middle), SplitItem(content=right)]))


def _topic_settings(v: dict) -> Any:
    from foxglove.layouts import BaseRendererSceneUpdateTopicSettings

    return BaseRendererSceneUpdateTopicSettings(**v)


class SpindleCommandListener:
    """With ``--allow-client-publish``: forwards client JSON ``{"data": rad/s}`` published on the
    ``spindle/speed_cmd`` topic to ROS; every other client channel is ignored (and counted)."""

    def __init__(self, node: Any):
        from brush_nodes.node_common import make_publisher

        self.node = node
        self.topic = topic_name("spindle_speed_cmd", node.get_namespace())
        self.pub = make_publisher(node, "spindle_speed_cmd")
        self.channels: dict[tuple[int, int], str] = {}
        self.forwarded = 0
        self.ignored = 0

    def on_client_advertise(self, client: Any, channel: Any) -> None:
        self.channels[(client.id, channel.id)] = channel.topic

    def on_client_unadvertise(self, client: Any, client_channel_id: int) -> None:
        self.channels.pop((client.id, client_channel_id), None)

    def on_message_data(self, client: Any, client_channel_id: int, data: bytes) -> None:
        from std_msgs.msg import Float64

        if self.channels.get((client.id, client_channel_id)) != self.topic:
            self.ignored += 1
            return
        try:
            value = float(json.loads(data)["data"])
        except (ValueError, KeyError, TypeError):
            self.ignored += 1
            return
        self.pub.publish(Float64(data=value))
        self.forwarded += 1


def serve(*, host: str = "127.0.0.1", port: int = 8765, listener: Any = None,
          name: str = "brush_cell") -> Any:
    """Start the Foxglove WebSocket server: read-only (no capability advertised) unless a
    ``listener`` (:class:`SpindleCommandListener`) is given, which turns on client publishing."""
    import foxglove
    from foxglove import Capability

    caps = [Capability.ClientPublish] if listener is not None else []
    return foxglove.start_server(name=name, host=host, port=port, capabilities=caps,
                                 server_listener=listener,
                                 supported_encodings=["json"] if listener is not None else None)


def decode_message(channel: dict, payload: bytes) -> Any:
    """Decode a message a WebSocket client received on an advertised ``channel`` (the advertise
    entry: ``encoding``, ``schemaName``, ``schema``, ``schemaEncoding``): JSON -> dict, protobuf ->
    a protobuf message built from the advertised FileDescriptorSet (google.protobuf)."""
    if channel["encoding"] == "json":
        return json.loads(payload)
    if channel["encoding"] != "protobuf":
        raise ValueError(f"channel {channel.get('topic')!r}: encoding {channel['encoding']!r} not decoded here")
    import base64

    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    key = (channel["schemaName"], channel["schema"])
    cls = _PROTO_CLASSES.get(key)
    if cls is None:
        fds = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(channel["schema"]))
        pool = descriptor_pool.DescriptorPool()
        for f in fds.file:
            pool.Add(f)
        cls = message_factory.GetMessageClass(pool.FindMessageTypeByName(channel["schemaName"]))
        _PROTO_CLASSES[key] = cls
    return cls.FromString(payload)


_PROTO_CLASSES: dict[tuple[str, str], Any] = {}
