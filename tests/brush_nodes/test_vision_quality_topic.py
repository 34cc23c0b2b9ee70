"""vision/diagnostics: the scan quality report of each detection, over real rclpy topics."""

from __future__ import annotations

import numpy as np
import pytest

from tests.brush_nodes._ros_helpers import Collector, spin_until

pytestmark = pytest.mark.ros


def test_heightmap_scan_publishes_its_quality_report(rclpy_context):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from brush_msgs_py.contract import TOPICS, message_class, qos_profile
    from brush_msgs_py.image import array_to_image
    from brush_nodes.llts_emulator import synthetic_scan
    from brush_nodes.vision_node import VisionNode

    scan, _ = synthetic_scan(arc_length=0.004, line_length=0.005, seed=2)
    h = scan.height.copy()
    h[: h.shape[0] // 4, : h.shape[1] // 3] = np.nan  # a dropout the report must count
    vision = VisionNode(context=rclpy_context, parameter_overrides=[
        Parameter("heightmap_pitch", value=list(scan.pitch)), Parameter("method", value="relief")])
    probe = rclpy.create_node("probe", context=rclpy_context, namespace="/brush_cell")
    hm = probe.create_publisher(message_class("llts_heightmap"), TOPICS["llts_heightmap"].name,
                                qos_profile("llts_heightmap"))
    quality = Collector(probe, "vision_diagnostics")
    ex = SingleThreadedExecutor(context=rclpy_context)
    ex.add_node(vision)
    ex.add_node(probe)
    try:
        assert spin_until(ex, lambda: hm.get_subscription_count() > 0, 10.0)
        hm.publish(array_to_image(h.astype(np.float32), "32FC1"))
        assert spin_until(ex, lambda: bool(quality.msgs), 60.0), "no vision/diagnostics message"
        status = {st.name.split(": ", 1)[1]: st for st in quality.msgs[-1].status}
        assert set(status) == {"scan quality half 0", "scan quality"}
        vals = {kv.key: kv.value for kv in status["scan quality half 0"].values}
        assert int(vals["clamps"]) == len(vision.last_report["clamps"]) > 5
        assert 0.02 < float(vals["dropouts"]) < 0.15  # 1/12 of the samples are NaN
        assert 5e-6 < float(vals["relief_median_m"]) < 300e-6
        assert "rejected_suppressed" in vals and "wobble_estimate" in vals
    finally:
        ex.shutdown()
        vision.close()
        vision.destroy_node()
        probe.destroy_node()
