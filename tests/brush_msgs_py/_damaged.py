"""Damaged bags for the bag tests, written without ROS: a sound multi-chunk bag and its wrecks."""

from __future__ import annotations

import os
import shutil
import struct
from pathlib import Path

MESSAGES = 600


def sound_bag(path: Path) -> Path:
    """``MESSAGES`` std_msgs/Float64 on /x at 1 kHz, 1 KiB chunks (many chunks)."""
    from brush_msgs_py.bag.writer import BagWriter, WriterOptions

    with BagWriter(path, WriterOptions(chunk_size=1024)) as w:
        h = w.add_topic("/x", "std_msgs/msg/Float64")
        for i in range(MESSAGES):
            w.write(h, 10**9 + i * 10**6, b"\x00\x01\x00\x00" + struct.pack("<d", float(i)))
    return path


def _copy(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    (dst / f"{src.name}_0.mcap").rename(dst / f"{dst.name}_0.mcap")
    meta = dst / "metadata.yaml"
    meta.write_text(meta.read_text().replace(f"{src.name}_0", f"{dst.name}_0"))
    return dst


def corrupt_chunk(src: Path, dst: Path) -> tuple[Path, int]:
    """A copy of ``src`` with one middle chunk's compressed bytes overwritten; (bag, messages in it)."""
    from mcap.reader import make_reader

    bag = _copy(src, dst)
    f = bag / f"{bag.name}_0.mcap"
    with open(f, "rb") as fh:
        summary = make_reader(fh).get_summary()
    ci = summary.chunk_indexes[len(summary.chunk_indexes) // 2]
    data = bytearray(f.read_bytes())
    at = ci.chunk_start_offset + ci.chunk_length - 40
    data[at:at + 8] = b"\xff" * 8
    f.write_bytes(bytes(data))
    lost = (ci.message_end_time - ci.message_start_time) // 10**6 + 1
    return bag, int(lost)


def broken_metadata(src: Path, dst: Path) -> Path:
    bag = _copy(src, dst)
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information: [unclosed\n  : :")
    return bag


def random_bytes(path: Path) -> Path:
    path.write_bytes(os.urandom(5000))
    return path
