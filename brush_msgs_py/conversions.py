"""All numpy <-> message conversions in one import (they live in one module per message kind).

``from brush_msgs_py.conversions import array_to_image, wrench_to_msg, ...``
"""

from __future__ import annotations

from brush_msgs_py.geometry import (GridInfo, directions_to_quaternions, map_metadata,
                                    map_metadata_to_grid, msg_to_wrench, pose_array_to_numpy,
                                    poses_to_pose_array, quaternions_to_directions, wrench_to_msg)
from brush_msgs_py.image import ENCODINGS, array_to_image, colormap_rgb8, image_to_array
from brush_msgs_py.pointcloud import (arrays_to_pointcloud, pointcloud_to_arrays,
                                      pointcloud_to_xyz, xyz_to_pointcloud)
from brush_msgs_py.stamps import stamp_to_ns, to_stamp

__all__ = [
    "ENCODINGS", "array_to_image", "image_to_array", "colormap_rgb8",
    "arrays_to_pointcloud", "pointcloud_to_arrays", "xyz_to_pointcloud", "pointcloud_to_xyz",
    "wrench_to_msg", "msg_to_wrench", "poses_to_pose_array", "pose_array_to_numpy",
    "directions_to_quaternions", "quaternions_to_directions",
    "GridInfo", "map_metadata", "map_metadata_to_grid", "to_stamp", "stamp_to_ns",
]
