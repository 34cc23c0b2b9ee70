"""Sample bags made by the project's own code (the bags/ directory; see bags/README.md).

``llts_scan``: the profiles of a synthetic LLTS scan of a seed-1 brush body patch
(:func:`brush_nodes.llts_emulator.synthetic_scan`), one ``llts/profile``
PointCloud2 per heightmap row, timed as the emulator sends them (line rate =
rotation speed x body radius / dy), written offline with the bag writer. The
truth clamps go to a CSV beside the bag; pitches and the body radius are in the
bag's ``custom_data``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

__all__ = ["make_llts_sample"]

T_START_NS = 1_800_000_000_000_000_000  # [ns] fixed first log time, so remade bags are identical


def make_llts_sample(out: Path, *, seed: int = 0, preset: str = "easy",
                     arc_length: float = 0.006, line_length: float = 0.008, dx: float = 1e-5,
                     rotation_speed: float = 2.0 * 2.0 * math.pi / 60.0,
                     overwrite: bool = False) -> dict:
    """Write the LLTS sample bag at ``out`` and ``out``_truth.csv; returns a description.

    ``arc_length`` / ``line_length`` [m]: scanned patch; ``dx`` [m]: point spacing;
    ``rotation_speed`` [rad/s]: body speed (2 rpm in the seed).
    """
    from rclpy.serialization import serialize_message

    from brush_msgs_py.contract import NAMESPACE, qos_profile, topic_name
    from brush_msgs_py.pointcloud import arrays_to_pointcloud
    from brush_msgs_py.bag.writer import BagWriter, WriterOptions
    from brush_nodes.llts_emulator import LLTS_FRAME, synthetic_scan
    from brush_sim.vision.io import save_clamps

    scan, truth = synthetic_scan(preset=preset, seed=seed, arc_length=arc_length,
                                 line_length=line_length, dx=dx)
    rows, cols = scan.shape
    dy, px = scan.pitch
    line_rate = rotation_speed * scan.body_radius / dy
    x = (np.arange(cols) * px).astype(np.float32)
    y = np.zeros(cols, np.float32)
    custom = {"content": "synthetic LLTS scan (brush_nodes.bag_samples.make_llts_sample)",
              "preset": preset, "seed": str(seed), "pitch_dy_m": repr(dy), "pitch_dx_m": repr(px),
              "body_radius_m": repr(scan.body_radius), "line_rate_hz": repr(line_rate)}
    name = topic_name("llts_profile", NAMESPACE)
    # chunks by size only (no wall-clock rule): a remade bag has the same messages and chunks
    # (not byte-identical: rclpy leaves CDR alignment padding bytes uninitialised)
    with BagWriter(out, WriterOptions(max_chunk_interval=1e9), overwrite=overwrite,
                   custom_data=custom) as w:
        h = w.add_topic(name, "sensor_msgs/msg/PointCloud2",
                        offered_qos=[qos_profile("llts_profile")])
        for i in range(rows):
            t = T_START_NS + round(i / line_rate * 1e9)
            msg = arrays_to_pointcloud({"x": x, "y": y, "z": scan.height[i].astype(np.float32)},
                                       stamp=t, frame_id=LLTS_FRAME)
            w.write(h, t, serialize_message(msg), publish_time_ns=t)
    truth_csv = out.parent / f"{out.name}_truth.csv"
    save_clamps(truth_csv, truth)
    size = sum(p.stat().st_size for p in out.glob("*.mcap"))
    return {"bag": str(out), "truth": str(truth_csv), "profiles": rows, "points": cols,
            "line_rate_hz": line_rate, "clamps": len(truth), "bytes": size}
