"""Vision node end to end on a small synthetic scan (LLTS emulator -> vision -> clamps), bad inputs."""

from __future__ import annotations

import numpy as np
import pytest

from tests.brush_nodes._ros_helpers import Collector, spin_until

pytestmark = pytest.mark.ros

R_BODY = 0.050  # the synthetic patch lies on the seed-1 body (brush_sim.vision.synth_presets)


def _diag_values(msgs):
    out = {}
    for arr in msgs:
        for st in arr.status:
            out.update({kv.key: kv.value for kv in st.values})
    return out


def test_llts_emulator_to_vision_node_end_to_end(rclpy_context, tmp_path):
    import rclpy
    from rclpy.executors import MultiThreadedExecutor
    from rclpy.parameter import Parameter

    from brush_msgs_py.geometry import pose_array_to_numpy
    from brush_nodes.llts_emulator import LltsEmulator
    from brush_nodes.vision_node import VisionNode

    truth = tmp_path / "truth.csv"
    llts = LltsEmulator(context=rclpy_context, parameter_overrides=[
        Parameter("synthetic_arc_length", value=0.004), Parameter("synthetic_line_length", value=0.006),
        Parameter("synthetic_seed", value=3), Parameter("truth_out", value=str(truth)),
        Parameter("line_rate", value=2000.0), Parameter("rows_per_tick", value=20),
        Parameter("start_delay", value=0.3)])
    vision = VisionNode(context=rclpy_context, parameter_overrides=[
        Parameter("truth_csv", value=str(truth)), Parameter("idle_timeout", value=3.0),  # a loaded CI core can stall the emulator for >0.5 s
        Parameter("axial_offset", value=0.007),
        # the emulator's rows are dy apart at 2 kHz: the matching surface speed
        Parameter("rotation_speed", value=llts.scan.pitch[0] * 2000.0 / R_BODY)])
    probe = rclpy.create_node("probe", context=rclpy_context, namespace="/brush_cell")
    clamps = Collector(probe, "clamps")
    diags = Collector(probe, "diagnostics")
    debug = Collector(probe, "debug_image")
    ex = MultiThreadedExecutor(num_threads=3, context=rclpy_context)
    for n in (llts, vision, probe):
        ex.add_node(n)
    try:
        assert spin_until(ex, lambda: (vision.scans_done >= 1 and clamps.msgs
                                            and "clamp_count" in _diag_values(diags.msgs))
                          or "scan" in vision.rejects.counts, 90.0), \
            f"no scan processed (sent {llts.sent} profiles, rejected {vision.rejects.counts})"
        assert "scan" not in vision.rejects.counts, vision.rejects.last
        rep = vision.last_report
        print(f"vision node: {len(rep['clamps'])} clamps, P {rep['precision']:.3f} "
              f"R {rep['recall']:.3f} (truth {rep['truth_count']:.0f}), "
              f"center RMS {rep['center_rms_m'] * 1e6:.1f} um, missing rows {rep['missing_rows']}")
        assert rep["scan_shape"] == llts.scan.shape
        assert rep["missing_rows"] == 0
        assert rep["precision"] >= 0.8 and rep["recall"] >= 0.8
        pos, quat = pose_array_to_numpy(clamps.msgs[-1])
        assert len(pos) == len(rep["clamps"]) > 10
        np.testing.assert_allclose(np.hypot(pos[:, 0], pos[:, 1]), R_BODY, rtol=1e-9)
        # filament direction (+x of each pose) is radial
        from brush_msgs_py.geometry import quaternions_to_directions
        d = quaternions_to_directions(quat)
        np.testing.assert_allclose(d[:, :2], pos[:, :2] / R_BODY, atol=1e-9)
        vals = _diag_values(diags.msgs)
        assert int(vals["clamp_count"]) == len(pos)
        assert spin_until(ex, lambda: bool(debug.msgs), 5.0)
        img = debug.msgs[-1]
        assert img.encoding == "rgb8" and max(img.height, img.width) <= 512
    finally:
        ex.shutdown()
        for n in (llts, vision, probe):
            getattr(n, "close", lambda: None)()
            n.destroy_node()


def test_vision_node_rejects_bad_inputs_and_keeps_running(rclpy_context):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from brush_msgs_py.contract import TOPICS, message_class, qos_profile
    from brush_msgs_py.image import array_to_image
    from brush_msgs_py.pointcloud import arrays_to_pointcloud
    from brush_nodes.llts_emulator import synthetic_scan
    from brush_nodes.vision_node import VisionNode

    scan, _ = synthetic_scan(arc_length=0.003, line_length=0.004, seed=1)
    vision = VisionNode(context=rclpy_context, parameter_overrides=[
        Parameter("heightmap_pitch", value=list(scan.pitch)), Parameter("max_pixels", value=10**6)])
    probe = rclpy.create_node("probe", context=rclpy_context, namespace="/brush_cell")
    hm = probe.create_publisher(message_class("llts_heightmap"), TOPICS["llts_heightmap"].name,
                                qos_profile("llts_heightmap"))
    prof = probe.create_publisher(message_class("llts_profile"), TOPICS["llts_profile"].name,
                                  qos_profile("llts_profile"))
    diags = Collector(probe, "diagnostics")
    clamps = Collector(probe, "clamps")
    ex = SingleThreadedExecutor(context=rclpy_context)
    ex.add_node(vision)
    ex.add_node(probe)
    try:
        assert spin_until(ex, lambda: hm.get_subscription_count() > 0, 10.0)
        hm.publish(array_to_image((scan.height * 1e6).astype(np.uint16), "mono16"))  # wrong encoding
        hm.publish(array_to_image(np.zeros((1, 5), np.float32), "32FC1"))  # wrong size
        hm.publish(array_to_image(np.zeros((2000, 600), np.float32), "32FC1"))  # > max_pixels
        x = np.arange(100, dtype=np.float32) * 1e-5
        prof.publish(arrays_to_pointcloud({"x": x, "y": x * 0, "z": x * 0}, stamp=1.0))
        prof.publish(arrays_to_pointcloud({"x": x[:50], "y": x[:50] * 0, "z": x[:50] * 0},
                                          stamp=1.001))  # width changed within a scan
        prof.publish(arrays_to_pointcloud({"x": x, "y": x * 0, "z": x * 0}, stamp=0.5))  # older
        prof.publish(arrays_to_pointcloud({"x": x, "y": x * 0}, stamp=2.0))  # no z field
        assert spin_until(ex, lambda: vision.rejects.counts.get("llts/heightmap", 0) >= 3
                          and vision.rejects.counts.get("llts/profile", 0) >= 3, 10.0), \
            vision.rejects.counts
        last = vision.rejects.last
        assert "32FC1" in last["llts/heightmap"] or "pixels" in last["llts/heightmap"]
        # /diagnostics also goes out once a second: wait for a status that already counts them all
        counted = lambda: min(int(_diag_values(diags.msgs).get(k, 0))  # noqa: E731
                              for k in ("rejected/llts/heightmap", "rejected/llts/profile"))
        assert spin_until(ex, lambda: counted() >= 3, 5.0), _diag_values(diags.msgs)
        vals = _diag_values(diags.msgs)
        assert int(vals["rejected/llts/heightmap"]) >= 3 and int(vals["rejected/llts/profile"]) >= 3
        # still alive: a good heightmap gives clamps
        hm.publish(array_to_image(scan.height.astype(np.float32), "32FC1"))
        assert spin_until(ex, lambda: bool(clamps.msgs), 30.0)
        assert len(clamps.msgs[-1].poses) > 3  # a 3 x 4 mm scan: most clamps are cut by its border
    finally:
        ex.shutdown()
        vision.close()
        vision.destroy_node()
        probe.destroy_node()
