"""The demo chain (scan -> vision -> clamps -> twin <- robot, recorded) with the stand-in twin.

The real DEM is exercised by `brush-cell demo` itself; this checks the wiring: the detected
clamps become the twin's tool, commands drive it, every topic lands in the bag, and the summary
numbers come from what was published.
"""

from __future__ import annotations

import json

import pytest

from tests.brush_nodes._fake_twin import K, FakeBackend

pytestmark = pytest.mark.ros


def test_demo_chain_with_stand_in_twin(tmp_path):
    from brush_nodes.demo import DemoConfig, demo_timing, run_demo

    FakeBackend.instances.clear()
    cfg = DemoConfig(out=tmp_path / "demo", backend_factory=FakeBackend, patch_arc=0.004, timeout=120.0,
                     wall_dwell=1.0)
    s = run_demo(cfg)
    twin = FakeBackend.instances[0]  # the sim-time twin (the wall-time phase builds the next)
    tm = demo_timing(cfg)
    assert s["clamps_found"] > 10 and s["precision"] >= 0.7 and s["recall"] >= 0.7
    assert twin.clamps is not None and len(twin.clamps[0]) == s["clamps_found"]  # the detected tool
    assert s["sim_time_s"] == pytest.approx(tm["retract"], abs=1e-9)
    # the fake's force law: F_n = K a_e at full infeed; the demo's follower (1e5 m/s^2) stops the
    # 2 m/s approach with an overshoot of at most v^2 / (2 a) = 20 um, which decays in the dwell
    over = cfg.feed_rate ** 2 / (2 * 1e5)
    assert K * cfg.infeed <= s["F_n_mu_N"] <= K * (cfg.infeed + over)
    # wrench is best effort (sensor QoS): a loaded machine may drop a few samples, never reorder
    n = int(tm["retract"] * cfg.wrench_sample_rate) + 1
    assert 0.8 * n <= s["wrench_samples"] <= n
    assert json.loads((tmp_path / "demo" / "summary.json").read_text())["clamps_found"] == s["clamps_found"]
    assert (tmp_path / "demo" / "demo.png").stat().st_size > 10_000
    from rosbags.highlevel import AnyReader  # an independent reader

    with AnyReader([tmp_path / "demo" / "bag"]) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
    assert 0.8 * n <= counts["/brush_cell/dynamometer/wrench"] <= n
    assert counts["/brush_cell/vision/clamps"] == 1 and counts["/clock"] >= 2
    assert counts["/brush_cell/robot/workpiece_pose"] > 0
    assert not any(t.startswith("/brush_cell_wall") for t in counts)  # the bag is the sim-time chain
    assert s["latency_ms"]["commands"] > 0 and s["latency_ms"]["p50"] > 0
    # the wall-time phase: the robot emulator and the twin on the wall clock, the stand-in's law in
    # the dwell (1 mm infeed), keeping up with the wall clock
    w = s["wall_phase"]
    assert 0.9 <= w["real_time_factor"] <= 1.1, w  # a twin behind at the start catches up
    # a loaded machine may stall the delivery of a few commands beyond stamp_tolerance: those, and only
    # those, are refused
    assert w["rejected_inputs"] == 0 or "behind the twin's wall clock" in w["rejected_last"]["robot/workpiece_pose"]
    # the stand-in's law K * infeed in the second half of the dwell; on the wall clock a loaded machine
    # delivers some poses late, so the plate may still be short of full infeed (3 % in one CI run)
    assert w["F_n_mu_dwell_N"] == pytest.approx(K * cfg.infeed, rel=0.1)
    # commands flow at the emulator's 1 kHz over the program; how many a loaded 2-core machine delivers in
    # time is a figure of `brush-cell bench live`, not of this test (a fresh-clone CI run delivered 65 %)
    assert w["latency_ms"]["commands"] >= 0.3 * 1000 * w["program_s"]  # (the last ones
    assert 0 < w["latency_ms"]["p50"] <= w["latency_ms"]["max"]      # may have no wrench yet at the summary)
    assert w["wrench_samples_in_dwell"] >= 0.5 * 1000 * cfg.wall_dwell  # best effort on a loaded machine


def test_demo_refuses_a_bad_device_or_out_before_starting(tmp_path):
    from brush_nodes.demo import DemoConfig, run_demo
    from brush_sim.errors import UserError

    with pytest.raises(UserError, match="device tpu: .*devices here: cpu"):  # the CLI shows it as --device
        run_demo(DemoConfig(out=tmp_path / "d", device="tpu"))
    (tmp_path / "a_file").write_text("x")
    with pytest.raises(UserError, match="--out .*: cannot create the folder"):
        run_demo(DemoConfig(out=tmp_path / "a_file" / "d"))
    assert not (tmp_path / "d").exists()  # nothing was started or written
