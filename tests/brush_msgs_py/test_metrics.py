"""brush_msgs_py.metrics: one set of metric keys, one real-time factor."""

from __future__ import annotations

import math

import pytest

from brush_msgs_py.metrics import METRICS, RealTimeFactor, format_value, is_metric_key


class FakeClock:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


def test_real_time_factor_counts_only_running_intervals():
    clock = FakeClock()
    rtf = RealTimeFactor(clock)
    assert math.isnan(rtf.value)
    rtf.start(0.0)
    clock.t += 2.0
    rtf.update(0.01)            # 10 ms sim in 2 s wall
    assert rtf.value == pytest.approx(0.005)
    rtf.pause()
    clock.t += 50.0             # paused: neither sim nor wall counted
    assert rtf.value == pytest.approx(0.005)
    rtf.start(0.01)
    clock.t += 2.0
    rtf.update(0.05)            # 40 ms more in 2 s
    assert rtf.sim_seconds == pytest.approx(0.05) and rtf.wall_seconds == pytest.approx(4.0)
    assert rtf.value == pytest.approx(0.05 / 4.0)
    clock.t += 1.0              # waiting for commands while running counts as wall time
    assert rtf.value == pytest.approx(0.05 / 5.0)


def test_metric_keys_have_units_and_no_duplicates():
    assert "sim_time" in METRICS and "real_time_factor" in METRICS
    assert "sim_time_s" not in METRICS and "real_time_factor_node" not in METRICS
    assert METRICS["mean_normal_force"].unit == "N" and METRICS["contact_area"].unit == "m^2"
    assert is_metric_key("rejected/robot/workpiece_pose") and not is_metric_key("rtf")
    assert format_value(0.1234567) == "0.123457"
    assert format_value({"b": True, "a": 1.5}) == "a: 1.5, b: true"


def test_the_twin_reports_only_contract_keys():
    """The offline twin's metrics() keys are all in the table (no drift between twin and node)."""
    from brush_sim.scene import load_scene
    from brush_sim.twin import Twin

    scene = load_scene("seed1_round_brush", overrides=[
        "tool.filament_count=8", "model.elements_per_filament=3", "effects.inter_filament_contact=off"])
    twin = Twin(scene, device="cpu")
    twin.advance(2 * twin.time_step)
    keys = set(twin.metrics())
    assert keys and all(is_metric_key(k) for k in keys), sorted(k for k in keys if not is_metric_key(k))
