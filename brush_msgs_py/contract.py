"""The ROS contract of the brush cell, defined once: topics, message types, QoS, frames.

Every node, the recorder, the player and the docs import names from here; nothing
else spells a topic name or a QoS. Topic names are relative to a namespace
(default ``/brush_cell``) except absolute ones (``/clock``), which are never
namespaced. QoS classes:

``sensor``
    best effort, keep last 5, volatile (``rclpy.qos.qos_profile_sensor_data``):
    high-rate streams where the newest sample matters (wrenches, maps, profiles).
``reliable``
    reliable, keep last 10, volatile: commands, metrics, low-rate data, and
    large messages (1 MB contact maps): with best effort one lost UDP fragment
    loses the whole map, and the benchmark lost most maps that way.
``latched``
    reliable, keep last 1, transient local: state a late subscriber must still
    get (clamp patterns, map metadata).
``clock``
    best effort, keep last 1, volatile: ``/clock``, as rclpy's and rclcpp's time
    sources subscribe to it (only the newest time matters; a reliable subscriber
    would not match it).

rclpy is imported only inside :func:`qos_profile` and :func:`message_class`, so
the table itself can be read without ROS.
"""

from __future__ import annotations

import importlib
import re
from dataclasses import dataclass
from typing import Any, Literal

__all__ = [
    "NAMESPACE",
    "TOOL_FRAME",
    "WORKPIECE_FRAME",
    "DYNAMOMETER_FRAME",
    "QosClass",
    "Topic",
    "TOPICS",
    "topic_name",
    "qos_profile",
    "qos_profile_for_class",
    "message_class",
    "import_message_type",
]

NAMESPACE = "/brush_cell"
"""Default namespace of every relative topic name."""

TOOL_FRAME = "brush_tool"
"""Origin on the spindle axis in the brush mid-plane, z along the axis."""
WORKPIECE_FRAME = "workpiece"
"""Plate surface, normal into the tool."""
DYNAMOMETER_FRAME = "dynamometer"
"""Frame of the measured (or simulated) wrench on the workpiece."""

QosClass = Literal["sensor", "reliable", "latched", "clock"]
_QOS_CLASSES = ("sensor", "reliable", "latched", "clock")
_TYPE_RE = re.compile(r"^[A-Za-z][A-Za-z0-9_]*/(msg|srv|action)/[A-Z][A-Za-z0-9]*$")


@dataclass(frozen=True, kw_only=True)
class Topic:
    """One entry of the contract.

    ``name`` is relative to the namespace unless it starts with ``/``;
    ``type_name`` is the full ROS 2 type (``geometry_msgs/msg/WrenchStamped``);
    ``qos`` is one of ``sensor`` | ``reliable`` | ``latched`` | ``clock``.
    """

    key: str
    name: str
    type_name: str
    qos: QosClass
    description: str = ""

    def __post_init__(self) -> None:
        if self.qos not in _QOS_CLASSES:
            raise ValueError(f"topic {self.key!r}: qos {self.qos!r} is not one of {_QOS_CLASSES}")
        if not _TYPE_RE.match(self.type_name):
            raise ValueError(f"topic {self.key!r}: type_name {self.type_name!r} is not 'pkg/msg/Name'")
        if not self.name or self.name.endswith("/"):
            raise ValueError(f"topic {self.key!r}: name {self.name!r} is empty or ends with '/'")

    @property
    def absolute(self) -> bool:
        """True when the name is never namespaced (``/clock``)."""
        return self.name.startswith("/")


def _t(key: str, name: str, type_name: str, qos: QosClass, description: str) -> tuple[str, Topic]:
    return key, Topic(key=key, name=name, type_name=type_name, qos=qos, description=description)


TOPICS: dict[str, Topic] = dict([
    _t("workpiece_pose", "robot/workpiece_pose", "geometry_msgs/msg/PoseStamped", "reliable",
       "workpiece frame in the tool frame, commanded or measured [m, quaternion]"),
    _t("workpiece_twist", "robot/workpiece_twist", "geometry_msgs/msg/TwistStamped", "reliable",
       "alternative velocity command of the workpiece in the tool frame [m/s, rad/s]"),
    _t("spindle_speed_cmd", "spindle/speed_cmd", "std_msgs/msg/Float64", "reliable",
       "spindle angular speed command [rad/s]"),
    _t("wrench", "dynamometer/wrench", "geometry_msgs/msg/WrenchStamped", "sensor",
       "force [N] and torque [N m] on the workpiece, frame 'dynamometer'"),
    _t("contact_map", "twin/contact_map", "sensor_msgs/msg/Image", "reliable",
       "time-averaged normal force per workpiece node, 32FC1 [N]"),
    _t("contact_map_info", "twin/contact_map/info", "nav_msgs/msg/MapMetaData", "latched",
       "grid of the contact map: node pitch [m], size, origin in the workpiece frame"),
    _t("contact_map_preview", "twin/contact_map/preview", "sensor_msgs/msg/Image", "reliable",
       "colour-mapped rgb8 preview of the contact map for people; scale in twin/metrics"),
    _t("contact_frequency", "twin/contact_frequency", "sensor_msgs/msg/Image", "reliable",
       "inter-filament contact onsets projected onto the workpiece, 32FC1 [Hz per node]"),
    _t("contact_frequency_info", "twin/contact_frequency/info", "nav_msgs/msg/MapMetaData",
       "latched", "grid of the contact-frequency map"),
    _t("metrics", "twin/metrics", "diagnostic_msgs/msg/DiagnosticArray", "reliable",
       "mean forces, contact area, pressures, real-time factor, time step, effects in use"),
    _t("filaments", "twin/filaments", "visualization_msgs/msg/MarkerArray", "reliable",
       "filament center lines (low rate) [m]"),
    _t("llts_profile", "llts/profile", "sensor_msgs/msg/PointCloud2", "sensor",
       "one LLTS line profile as a sensor driver sends it (float32 x, y, z [m])"),
    _t("llts_heightmap", "llts/heightmap", "sensor_msgs/msg/Image", "reliable",
       "a heightmap tile or whole scan, 32FC1 [m]"),
    _t("clamps", "vision/clamps", "geometry_msgs/msg/PoseArray", "latched",
       "clamp centers on the brush body [m], filament direction as orientation"),
    _t("clamp_cloud", "vision/clamp_cloud", "sensor_msgs/msg/PointCloud2", "latched",
       "clamp centers with the detection metric per clamp"),
    _t("debug_image", "vision/debug_image", "sensor_msgs/msg/Image", "sensor",
       "downscaled binarized scan with the detected circles drawn"),
    _t("clock", "/clock", "rosgraph_msgs/msg/Clock", "clock",
       "sim time, published by the twin (or the player with --clock)"),
    _t("vision_diagnostics", "vision/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", "reliable",
       "per-scan quality report of the clamp detection: relief, coverage, dropouts, wobble, rejections"),
    _t("diagnostics", "/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", "reliable",
       "node health (ROS convention): rejected inputs, vision clamp count and quality"),
    _t("llts_joint_state", "llts/joint_state", "sensor_msgs/msg/JointState", "sensor",
       "rotation angle of the scanned brush body [rad] (optional source of the scan's u axis)"),
])


def _check_namespace(namespace: str) -> str:
    if namespace in ("", "/"):
        return ""
    if not namespace.startswith("/") or namespace.endswith("/") or "//" in namespace:
        raise ValueError(f"namespace {namespace!r}: expected '' or '/name[/name...]' "
                         "(leading '/', no trailing '/')")
    return namespace


def _topic(key: str) -> Topic:
    try:
        return TOPICS[key]
    except KeyError:
        raise KeyError(f"unknown topic key {key!r}; known: {', '.join(TOPICS)}") from None


def topic_name(key: str, namespace: str = NAMESPACE) -> str:
    """Fully qualified topic name of ``key`` under ``namespace`` (absolute names unchanged)."""
    topic = _topic(key)
    if topic.absolute:
        return topic.name
    return f"{_check_namespace(namespace)}/{topic.name}"


def qos_profile_for_class(qos: QosClass, *, depth: int | None = None) -> Any:
    """The rclpy ``QoSProfile`` of a QoS class; ``depth`` overrides the history depth."""
    from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy)

    if qos == "sensor":
        rel, dur, d = ReliabilityPolicy.BEST_EFFORT, DurabilityPolicy.VOLATILE, 5
    elif qos == "reliable":
        rel, dur, d = ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE, 10
    elif qos == "latched":
        rel, dur, d = ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL, 1
    elif qos == "clock":
        rel, dur, d = ReliabilityPolicy.BEST_EFFORT, DurabilityPolicy.VOLATILE, 1
    else:
        raise ValueError(f"qos class {qos!r} is not one of {_QOS_CLASSES}")
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth or d,
                      reliability=rel, durability=dur)


def qos_profile(key: str) -> Any:
    """The rclpy ``QoSProfile`` for the topic ``key``."""
    return qos_profile_for_class(_topic(key).qos)


def import_message_type(type_name: str) -> type:
    """Import the rclpy message class of ``pkg/msg/Name`` (``pkg/Name`` accepted too)."""
    parts = type_name.split("/")
    if len(parts) == 2:
        parts = [parts[0], "msg", parts[1]]
    if len(parts) != 3 or not all(parts):
        raise ValueError(f"message type {type_name!r}: expected 'pkg/msg/Name'")
    pkg, kind, name = parts
    try:
        module = importlib.import_module(f"{pkg}.{kind}")
        return getattr(module, name)
    except (ImportError, AttributeError) as exc:
        raise ImportError(f"message type {type_name!r} is not installed ({exc})") from exc


def message_class(key: str) -> type:
    """The rclpy message class of the topic ``key``."""
    return import_message_type(_topic(key).type_name)
