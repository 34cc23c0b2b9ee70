"""The cell's transforms (brush_msgs_py.frames) as ``tf2_msgs/msg/TFMessage``: live on ``/tf`` and
``/tf_static`` where the tf2_msgs package is installed, and written into bags by the recorder.

Live (:class:`TfPublisher`): ``/tf_static`` (reliable, transient local, keep last 1, as tf2's
static broadcaster) once, and the moving ``workpiece`` frame on ``/tf`` (reliable, keep last
100). Where tf2_msgs is not installed (the ROS PyPI wheels have none), :func:`tf_available` is
False and the publisher does nothing.

Bags (:class:`BagTf`): the recorder registers ``/tf_static`` and ``/tf`` with the TFMessage
schema text and type hash, writes the static transforms at the start, and a ``/tf`` message for
recorded ``robot/workpiece_pose`` commands, in any namespace (at most ``rate`` per second of log
time). Messages
are CDR from the rosbags serializer, so any ROS 2 tool reads them; the bag's ``custom_data``
says where they came from (:data:`BAG_NOTE_KEY`).
"""

from __future__ import annotations

import importlib.util
from collections.abc import Iterable
from typing import Any

from brush_msgs_py.frames import (TF_STATIC_TOPIC, TF_TOPIC, TF_TYPE, Transform, static_transforms,
                                  workpiece_transform)

__all__ = ["tf_available", "TfPublisher", "BagTf", "BAG_NOTE_KEY", "tf_schema", "serialize_tf",
           "deserialize_tf", "transforms_from_message"]

BAG_NOTE_KEY = "brush_cell.tf"


def tf_available() -> bool:
    """True where the tf2_msgs message package is installed (rclpy can publish TFMessage)."""
    return importlib.util.find_spec("tf2_msgs") is not None


def _stamp(ns: int) -> dict[str, int]:
    return {"sec": int(ns // 1_000_000_000), "nanosec": int(ns % 1_000_000_000)}


def to_tf_message(transforms: Iterable[Transform]) -> Any:
    """An rclpy ``tf2_msgs/msg/TFMessage`` (tf2_msgs must be installed)."""
    from geometry_msgs.msg import TransformStamped
    from tf2_msgs.msg import TFMessage

    from brush_msgs_py.stamps import to_stamp

    out = []
    for t in transforms:
        m = TransformStamped()
        m.header.stamp = to_stamp(int(t.stamp_ns))
        m.header.frame_id, m.child_frame_id = t.parent, t.child
        tr, ro = m.transform.translation, m.transform.rotation
        tr.x, tr.y, tr.z = t.translation
        ro.x, ro.y, ro.z, ro.w = t.rotation
        out.append(m)
    return TFMessage(transforms=out)


class TfPublisher:
    """Publishes the cell's transforms from a node where tf2_msgs exists (else does nothing)."""

    def __init__(self, node: Any):
        self.enabled = tf_available()
        self.node = node
        if not self.enabled:
            return
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
        from tf2_msgs.msg import TFMessage

        static_qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                                reliability=ReliabilityPolicy.RELIABLE,
                                durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.static_pub = node.create_publisher(TFMessage, TF_STATIC_TOPIC, static_qos)
        self.pub = node.create_publisher(TFMessage, TF_TOPIC, 100)

    def send_static(self, *, thickness: float, stamp_ns: int = 0) -> None:
        if self.enabled:
            self.static_pub.publish(to_tf_message(static_transforms(thickness=thickness, stamp_ns=stamp_ns)))

    def send_workpiece(self, position, orientation, *, stamp_ns: int) -> None:
        if self.enabled:
            self.pub.publish(to_tf_message([workpiece_transform(position, orientation, stamp_ns=stamp_ns)]))


# ---------------------------------------------------------------- bags (rosbags CDR serializer)
def _typestore() -> Any:
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


def tf_schema() -> tuple[str, str, str]:
    """(encoding, schema text, RIHS01 type hash) of ``tf2_msgs/msg/TFMessage`` (rosbags' Jazzy store)."""
    ts = _typestore()
    text = ts.generate_msgdef(TF_TYPE, ros_version=2)[0] if _takes_version(ts) else ts.generate_msgdef(TF_TYPE)[0]
    return "ros2msg", text, ts.hash_rihs01(TF_TYPE)


def _takes_version(ts: Any) -> bool:
    import inspect

    return "ros_version" in inspect.signature(ts.generate_msgdef).parameters


def serialize_tf(transforms: Iterable[Transform]) -> bytes:
    """CDR bytes of a TFMessage holding ``transforms`` (rosbags serializer)."""
    ts = _typestore()
    T = ts.types
    msgs = []
    for t in transforms:
        header = T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](**_stamp(t.stamp_ns)),
                                          frame_id=t.parent)
        tf = T["geometry_msgs/msg/Transform"](
            translation=T["geometry_msgs/msg/Vector3"](*map(float, t.translation)),
            rotation=T["geometry_msgs/msg/Quaternion"](*map(float, t.rotation)))
        msgs.append(T["geometry_msgs/msg/TransformStamped"](header=header, child_frame_id=t.child, transform=tf))
    return bytes(ts.serialize_cdr(T[TF_TYPE](transforms=msgs), TF_TYPE))


def deserialize_tf(data: bytes) -> list[Transform]:
    """Transforms of a CDR TFMessage (rosbags)."""
    return transforms_from_message(_typestore().deserialize_cdr(data, TF_TYPE))


def transforms_from_message(msg: Any) -> list[Transform]:
    """Transforms of a TFMessage object (rosbags or rclpy)."""
    out = []
    for m in msg.transforms:
        tr, ro = m.transform.translation, m.transform.rotation
        out.append(Transform(m.header.frame_id, m.child_frame_id, (tr.x, tr.y, tr.z), (ro.x, ro.y, ro.z, ro.w),
                             stamp_ns=int(m.header.stamp.sec) * 1_000_000_000 + int(m.header.stamp.nanosec)))
    return out


class BagTf:
    """Writes the cell's transforms into a bag (module doc). ``writer``: a BagWriter.

    The recorder calls :meth:`plan` (None where tf2_msgs is installed: then the live /tf and
    /tf_static are recorded like any topic), gives :meth:`custom_data` to its writer, and calls
    :meth:`on_message` after every message it wrote.
    """

    def __init__(self, writer: Any, *, thickness: float, rate: float = 100.0):
        from brush_msgs_py.contract import TOPICS

        self.writer, self.thickness, self.rate = writer, float(thickness), float(rate)
        self.pose_suffix = "/" + TOPICS["workpiece_pose"].name  # robot/workpiece_pose in any namespace
        self.static = self.dynamic = None  # registered with their first message
        self._next_ns = -1
        self._ts = _typestore()
        self.written = 0
        self.unreadable = 0

    @staticmethod
    def plan(tf_scene: str) -> float | None:
        """The plate thickness [m] of ``tf_scene`` when the recorder must write transforms itself,
        else None (no scene given, or tf2_msgs installed)."""
        if not tf_scene or tf_available():
            return None
        from brush_sim.scene import load_scene

        return float(load_scene(tf_scene).workpiece.thickness)

    @staticmethod
    def custom_data(thickness: float | None, rate: float = 100.0) -> dict[str, str] | None:
        """The bag's ``custom_data`` entry saying where its transforms come from."""
        if thickness is None:
            return None
        return {BAG_NOTE_KEY: (
            f"/tf_static and /tf written by the recorder from brush_msgs_py.frames (tf2_msgs is not "
            f"installed where it ran): static cell->brush_tool and workpiece->dynamometer (plate "
            f"thickness {thickness:g} m), workpiece in brush_tool from robot/workpiece_pose, at most "
            f"{rate:g} per s of log time")}

    def _topic(self, name: str, qos: Any) -> Any:
        enc, text, hsh = tf_schema()
        return self.writer.add_topic(name, TF_TYPE, schema=(enc, text), type_hash=hsh, offered_qos=[qos])

    def write_static(self, log_time_ns: int) -> None:
        """/tf_static once (stamped at the first message's log time)."""
        if self.static is None:
            from brush_msgs_py.contract import qos_profile_for_class

            self.static = self._topic(TF_STATIC_TOPIC, qos_profile_for_class("latched"))
            self.writer.write(self.static, log_time_ns,
                              serialize_tf(static_transforms(thickness=self.thickness, stamp_ns=log_time_ns)))
            self.written += 1

    def on_message(self, topic: str, log_time_ns: int, raw: bytes) -> None:
        """Call for every message written: the first one brings /tf_static, workpiece poses /tf."""
        self.write_static(log_time_ns)
        if not topic.endswith(self.pose_suffix) or log_time_ns < self._next_ns:
            return
        try:
            msg = self._ts.deserialize_cdr(raw, "geometry_msgs/msg/PoseStamped")
        except Exception:  # a malformed message: recorded as it came, no transform from it
            self.unreadable += 1
            return
        if self.dynamic is None:
            from brush_msgs_py.contract import qos_profile_for_class

            self.dynamic = self._topic(TF_TOPIC, qos_profile_for_class("reliable", depth=100))
        p, q = msg.pose.position, msg.pose.orientation
        stamp = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
        tf = workpiece_transform((p.x, p.y, p.z), (q.x, q.y, q.z, q.w), stamp_ns=stamp)
        self.writer.write(self.dynamic, log_time_ns, serialize_tf([tf]))
        self.written += 1
        self._next_ns = log_time_ns + (int(1e9 / self.rate) if self.rate > 0 else 0)
