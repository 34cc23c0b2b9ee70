"""rosbag2 bag metadata (Jazzy, version 9): the ``rosbag2`` MCAP record and ``metadata.yaml``.

The same ``BagMetadata`` mapping is written twice, as rosbag2 does: as the
``serialized_metadata`` value of an MCAP metadata record named ``rosbag2`` in each
file, and wrapped in ``rosbag2_bagfile_information`` as the bag directory's
``metadata.yaml``. Times are integer ns.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import yaml

from brush_msgs_py.qos_yaml import profile_dict

__all__ = ["METADATA_VERSION", "ROS_DISTRO", "TopicRecord", "FileRecord", "bag_metadata",
           "dump_serialized_metadata", "dump_metadata_yaml"]

METADATA_VERSION = 9
ROS_DISTRO = "jazzy"


@dataclass
class TopicRecord:
    """What the metadata says about one topic: name, type, QoS offers, hash, count."""

    name: str
    type_name: str
    offered_qos: list[dict[str, Any]] = field(default_factory=list)
    type_hash: str = ""
    serialization_format: str = "cdr"
    message_count: int = 0


@dataclass
class FileRecord:
    """One storage file of a bag: relative path, first log time [ns], duration [ns], count."""

    path: str
    start_ns: int = 0
    duration_ns: int = 0
    message_count: int = 0


def bag_metadata(*, topics: list[TopicRecord], files: list[FileRecord],
                 custom_data: dict[str, str] | None = None) -> dict[str, Any]:
    """The BagMetadata mapping (keys in rosbag2's order) over all ``files``."""
    counted = [f for f in files if f.message_count]
    start = min((f.start_ns for f in counted), default=0)
    end = max((f.start_ns + f.duration_ns for f in counted), default=0)
    return {
        "version": METADATA_VERSION,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": max(0, end - start)},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": sum(f.message_count for f in files),
        "topics_with_message_count": [
            {"topic_metadata": {"name": t.name, "type": t.type_name,
                                "serialization_format": t.serialization_format,
                                "offered_qos_profiles": [profile_dict(p) for p in t.offered_qos],
                                "type_description_hash": t.type_hash},
             "message_count": t.message_count}
            for t in topics],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [f.path for f in files],
        "files": [{"path": f.path, "starting_time": {"nanoseconds_since_epoch": f.start_ns},
                   "duration": {"nanoseconds": f.duration_ns}, "message_count": f.message_count}
                  for f in files],
        "custom_data": dict(custom_data) if custom_data else None,
        "ros_distro": ROS_DISTRO,
    }


def dump_serialized_metadata(meta: dict[str, Any]) -> str:
    """YAML text for the ``rosbag2`` record's ``serialized_metadata`` key."""
    return yaml.safe_dump(meta, sort_keys=False, default_flow_style=False)


def dump_metadata_yaml(meta: dict[str, Any]) -> str:
    """Text of a bag directory's ``metadata.yaml``."""
    return yaml.safe_dump({"rosbag2_bagfile_information": meta}, sort_keys=False,
                          default_flow_style=False)
