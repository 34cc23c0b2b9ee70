"""numpy <-> geometry and map messages: WrenchStamped, PoseArray, MapMetaData.

Vectors are float64 arrays in SI units (m, N, N m); quaternions are (x, y, z, w)
as in ROS. Stamps are integer ns or ``builtin_interfaces/msg/Time``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from brush_msgs_py.contract import DYNAMOMETER_FRAME
from brush_msgs_py.stamps import stamp_to_ns, to_stamp

__all__ = [
    "wrench_to_msg", "msg_to_wrench",
    "poses_to_pose_array", "pose_array_to_numpy",
    "directions_to_quaternions", "quaternions_to_directions",
    "GridInfo", "map_metadata", "map_metadata_to_grid",
]


def _vec3(name: str, value: Any) -> np.ndarray:
    v = np.asarray(value, dtype=np.float64).reshape(-1)
    if v.shape != (3,):
        raise ValueError(f"{name}: expected 3 components, got shape {np.shape(value)}")
    return v


def wrench_to_msg(force: Any, torque: Any = (0.0, 0.0, 0.0), *, stamp: Any = None,
                  frame_id: str = DYNAMOMETER_FRAME, msg: Any = None) -> Any:
    """A ``geometry_msgs/msg/WrenchStamped``: ``force`` (3,) [N], ``torque`` (3,) [N m]."""
    from geometry_msgs.msg import WrenchStamped

    f, t = _vec3("force", force), _vec3("torque", torque)
    out = msg if msg is not None else WrenchStamped()
    out.header.stamp = to_stamp(stamp)
    out.header.frame_id = frame_id
    w = out.wrench
    w.force.x, w.force.y, w.force.z = float(f[0]), float(f[1]), float(f[2])
    w.torque.x, w.torque.y, w.torque.z = float(t[0]), float(t[1]), float(t[2])
    return out


def msg_to_wrench(msg: Any) -> tuple[np.ndarray, np.ndarray, int]:
    """(force (3,) [N], torque (3,) [N m], stamp [ns]) of a WrenchStamped (or Wrench: stamp 0)."""
    w = getattr(msg, "wrench", msg)
    f = np.array([w.force.x, w.force.y, w.force.z], dtype=np.float64)
    t = np.array([w.torque.x, w.torque.y, w.torque.z], dtype=np.float64)
    ns = stamp_to_ns(msg.header.stamp) if hasattr(msg, "header") else 0
    return f, t, ns


def _unit_quaternions(q: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(q, axis=1, keepdims=True)
    if np.any(n == 0) or not np.all(np.isfinite(n)):
        raise ValueError("quaternions: zero or non-finite quaternion")
    return q / n


def poses_to_pose_array(positions: Any, quaternions: Any = None, *, stamp: Any = None,
                        frame_id: str = "", msg: Any = None) -> Any:
    """A ``geometry_msgs/msg/PoseArray``: ``positions`` (N, 3) [m], ``quaternions`` (N, 4) xyzw.

    Quaternions are normalised; None means identity orientations.
    """
    from geometry_msgs.msg import Pose, PoseArray

    p = np.asarray(positions, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"positions: expected shape (N, 3), got {p.shape}")
    if quaternions is None:
        q = np.tile([0.0, 0.0, 0.0, 1.0], (len(p), 1))
    else:
        q = np.asarray(quaternions, dtype=np.float64)
        if q.shape != (len(p), 4):
            raise ValueError(f"quaternions: expected shape ({len(p)}, 4) (x, y, z, w), got {q.shape}")
        q = _unit_quaternions(q) if len(q) else q
    out = msg if msg is not None else PoseArray()
    out.header.stamp = to_stamp(stamp)
    out.header.frame_id = frame_id
    poses = []
    for (x, y, z), (qx, qy, qz, qw) in zip(p.tolist(), q.tolist()):
        pose = Pose()
        pose.position.x, pose.position.y, pose.position.z = x, y, z
        o = pose.orientation
        o.x, o.y, o.z, o.w = qx, qy, qz, qw
        poses.append(pose)
    out.poses = poses
    return out


def pose_array_to_numpy(msg: Any) -> tuple[np.ndarray, np.ndarray]:
    """(positions (N, 3) [m], quaternions (N, 4) xyzw) of a PoseArray."""
    p = np.array([[q.position.x, q.position.y, q.position.z] for q in msg.poses],
                 dtype=np.float64).reshape(-1, 3)
    o = np.array([[q.orientation.x, q.orientation.y, q.orientation.z, q.orientation.w]
                  for q in msg.poses], dtype=np.float64).reshape(-1, 4)
    return p, o


def directions_to_quaternions(directions: Any) -> np.ndarray:
    """(N, 4) xyzw quaternions rotating the +x axis onto each unit direction (N, 3).

    +x because RViz/Foxglove arrows point along a pose's x axis. For a direction
    opposite to +x the rotation is half a turn about +z.
    """
    d = np.asarray(directions, dtype=np.float64).reshape(-1, 3)
    n = np.linalg.norm(d, axis=1, keepdims=True)
    if np.any(n == 0):
        raise ValueError("directions: zero-length direction")
    d = d / n
    # q = (x cross d, 1 + x . d), normalised; x = (1, 0, 0)
    q = np.stack([np.zeros(len(d)), -d[:, 2], d[:, 1], 1.0 + d[:, 0]], axis=1)
    flip = q[:, 3] < 1e-12
    q[flip] = [0.0, 0.0, 1.0, 0.0]
    return _unit_quaternions(q) if len(q) else q


def quaternions_to_directions(quaternions: Any) -> np.ndarray:
    """(N, 3) unit vectors: the +x axis rotated by each xyzw quaternion (N, 4)."""
    q = _unit_quaternions(np.asarray(quaternions, dtype=np.float64).reshape(-1, 4))
    x, y, z, w = q.T
    return np.stack([1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y)], axis=1)


@dataclass(frozen=True, kw_only=True)
class GridInfo:
    """A regular map grid: ``resolution`` [m per cell], ``width`` x ``height`` cells,
    ``origin`` (x, y, z) [m] of cell (0, 0)'s corner and its xyzw ``orientation``."""

    resolution: float
    width: int
    height: int
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    orientation: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    load_time_ns: int = 0


def map_metadata(grid: GridInfo, *, msg: Any = None) -> Any:
    """A ``nav_msgs/msg/MapMetaData`` describing ``grid``."""
    from nav_msgs.msg import MapMetaData

    if not grid.resolution > 0 or grid.width < 0 or grid.height < 0:
        raise ValueError(f"map metadata: resolution must be > 0 m and sizes >= 0, got {grid}")
    out = msg if msg is not None else MapMetaData()
    out.map_load_time = to_stamp(grid.load_time_ns)
    out.resolution = float(grid.resolution)
    out.width, out.height = int(grid.width), int(grid.height)
    p = out.origin.position
    p.x, p.y, p.z = (float(v) for v in grid.origin)
    o = out.origin.orientation
    o.x, o.y, o.z, o.w = (float(v) for v in grid.orientation)
    return out


def map_metadata_to_grid(msg: Any) -> GridInfo:
    """The :class:`GridInfo` of a ``nav_msgs/msg/MapMetaData`` (resolution is float32 on the wire)."""
    p, o = msg.origin.position, msg.origin.orientation
    return GridInfo(resolution=float(msg.resolution), width=int(msg.width), height=int(msg.height),
                    origin=(p.x, p.y, p.z), orientation=(o.x, o.y, o.z, o.w),
                    load_time_ns=stamp_to_ns(msg.map_load_time))
