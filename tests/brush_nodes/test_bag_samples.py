"""The sample bags in bags/: readable by rosbags, on the contract's topics and types."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

BAGS = Path(__file__).resolve().parents[2] / "bags"


def test_llts_sample_bag():
    from rosbags.highlevel import AnyReader

    from brush_msgs_py.contract import TOPICS, topic_name
    from brush_sim.vision.io import load_clamps

    bag = BAGS / "llts_scan"
    if not bag.is_dir():
        pytest.fail("bags/llts_scan missing: remake it with `brush-cell bag sample llts`")
    with AnyReader([bag]) as r:
        (conn,) = r.connections
        assert conn.topic == topic_name("llts_profile")
        assert conn.msgtype == TOPICS["llts_profile"].type_name
        stamps, widths = [], set()
        for c, t, raw in r.messages():
            m = r.deserialize(raw, c.msgtype)
            stamps.append(t)
            widths.add(m.width)
            assert [f.name for f in m.fields] == ["x", "y", "z"] and m.height == 1
    assert len(stamps) == 573 and widths == {800}
    rate = (len(stamps) - 1) / ((stamps[-1] - stamps[0]) * 1e-9)
    assert rate == pytest.approx(1000.0, rel=1e-3)
    import yaml

    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert float(meta["custom_data"]["line_rate_hz"]) == pytest.approx(rate, rel=1e-3)
    truth = load_clamps(BAGS / "llts_scan_truth.csv")
    assert len(truth) == 32 and np.all(np.isfinite(truth.uv))


def test_twin_session_sample_bag():
    from brush_msgs_py.contract import topic_name
    from brush_msgs_py.bag.inspect import check_bag
    from brush_sim.replay import read_recording

    bag = BAGS / "twin_session"
    if not bag.is_dir():
        pytest.fail("bags/twin_session missing: remake it as bags/README.md says")
    res = check_bag(bag)
    assert res.ok, res.problems
    assert res.read[topic_name("wrench")] == 118 and res.read[topic_name("clamps")] == 1
    rec = read_recording(bag)
    assert len(rec.pose[0]) > 10 and rec.pose[0][0] == 0.0
    assert rec.spindle[1][0] == pytest.approx(400.0)  # v_b 30 m/s at r = 75 mm
    # the header-less spindle command lands inside the session's sim-time span
    assert 0.0 <= rec.spindle[0][0] <= rec.pose[0][-1]
    assert rec.wrench[0][-1] == pytest.approx(0.00236, abs=5e-5)  # 2.37 ms of sim time
    assert rec.clamps is not None and rec.clamps[0].shape == (172, 3)
    assert np.allclose(np.linalg.norm(rec.clamps[1], axis=1), 1.0)
