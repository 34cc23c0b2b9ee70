"""The demo chain (scan -> vision -> clamps -> twin <- robot, recorded) with the stand-in twin.

The real DEM is exercised by `brush-cell demo` itself; this checks the wiring: the detected
clamps become the twin's tool, commands drive it, every topic lands in the bag, and the summary
numbers come from what was published.
"""

from __future__ import annotations

import json

import pytest

from tests.brush_nodes._fake_twin import K, FakeTwin

pytestmark = pytest.mark.ros


def test_demo_chain_with_stand_in_twin(tmp_path):
    from brush_nodes.demo import DemoConfig, demo_timing, run_demo

    FakeTwin.instances.clear()
    cfg = DemoConfig(out=tmp_path / "demo", twin_factory=FakeTwin, patch_arc=0.004, timeout=120.0)
    s = run_demo(cfg)
    twin = FakeTwin.instances[-1]
    tm = demo_timing(cfg)
    assert s["clamps_found"] > 10 and s["precision"] >= 0.7 and s["recall"] >= 0.7
    assert twin.kw == {} and s["sim_time_s"] == pytest.approx(tm["retract"], abs=1e-9)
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


def test_demo_refuses_a_bad_device_or_out_before_starting(tmp_path):
    from brush_nodes.demo import DemoConfig, run_demo
    from brush_sim.errors import UserError

    with pytest.raises(UserError, match="device tpu: .*devices here: cpu"):  # the CLI shows it as --device
        run_demo(DemoConfig(out=tmp_path / "d", device="tpu"))
    (tmp_path / "a_file").write_text("x")
    with pytest.raises(UserError, match="--out .*: cannot create the folder"):
        run_demo(DemoConfig(out=tmp_path / "a_file" / "d"))
    assert not (tmp_path / "d").exists()  # nothing was started or written
