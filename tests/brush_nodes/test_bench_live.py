"""`bench live` across processes: the controller (its own rclpy process, wall clock, 1 kHz poses)
against the twin node on the wall clock (stand-in backend, tests/brush_nodes/_fake_twin.py), and the
DEM replay of the same commands on a tiny tool."""

from __future__ import annotations

import pytest

from tests.brush_nodes._fake_twin import K, FakeBackend

pytestmark = pytest.mark.ros

TINY = ("tool.filament_count=24", "model.elements_per_filament=4", "effects.inter_filament_contact=off",
        "model.node_pitch=0.001", "process.brushing_velocity=30")


def test_bench_live_short_run(tmp_path):
    from brush_nodes.bench_live import LiveConfig, run_live

    results = tmp_path / "bench.md"
    # 250 Hz commands and a 1 kHz wrench keep a loaded 2-core machine from backing up (bench live
    # itself runs 1 kHz); stamp_tolerance 10 s: a stalled delivery is measured, not refused
    cfg = LiveConfig(overrides=TINY, duration=2.0, rate=250.0, feed_rate=0.05, dwell=0.5, rest=0.05,
                     replay_duration=0.004, replay_offset=0.2, stamp_tolerance=10.0,
                     replay_settle=0.5, results=results, backend_factory=FakeBackend)
    r = run_live(cfg)
    assert r["refused_commands"] == 0, r["refused_last"]
    assert r["commands_sent"] == 500 and r["command_rate_hz"] == pytest.approx(250, rel=0.05)
    assert 0.8 <= r["real_time_factor"] <= 1.1  # paced by the wall clock, keeping up (50 ms samples)
    by_phase = r["real_time_factor_by_phase"]
    assert set(r["capacity"]) >= {"plate still in contact", "plate moving in contact", "cycle"}
    assert "plate still in contact" in by_phase and all(0.5 < v <= 1.2 for v in by_phase.values()), by_phase
    assert r["wrench_published_hz"] >= 0.8 * 1000
    assert 0 < r["command_delay_ms_p50"] <= r["command_delay_ms_max"]
    # a command's wrench comes with the chunk holding its stamp: at least a fraction of a chunk
    assert 0.0 < r["latency_ms_p50"] <= r["latency_ms_p99"] <= r["latency_ms_max"] < 1000.0
    assert r["commands_answered"] > 0.8 * r["commands_sent"]
    assert r["cpu_twin_pct"] > 0 and r["cpu_controller_pct"] > 0
    rp = r["replay"]
    assert "F_n_mu_live_N" in rp and "F_n_mu_offline_N" in rp, rp
    # the stand-in's law at full infeed (1 mm) in the dwell: K * 1 mm; the DEM's own force is > 0
    # live: late poses on a loaded machine can leave the plate short of full infeed for a while
    assert rp["F_n_mu_live_N"] == pytest.approx(K * 0.001, rel=0.1)
    assert rp["F_n_mu_offline_N"] == pytest.approx(K * 0.001, rel=1e-3)  # the same commands offline
    assert rp["F_n_mu_dem_N"] > 0 and rp["refused"] == 0 and rp["filaments"] == 24
    text = results.read_text()
    assert "### brush-cell bench live: realtime, 24 filaments" in text and "command-to-wrench latency" in text and "vs DEM replay" in text
