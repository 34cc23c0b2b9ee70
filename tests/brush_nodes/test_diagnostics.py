"""/diagnostics levels that recover once the cause is gone; the clock QoS; node --help."""

from __future__ import annotations

import subprocess
import sys

import pytest

from brush_nodes import diagnostics as d
from tests.brush_nodes._ros_helpers import Collector, spin_until


def test_summarize_takes_the_worst_current_cause():
    assert d.summarize([], ok_message="running") == (d.OK, "running")
    level, msg = d.summarize([d.Cause(d.WARN, "a"), d.Cause(d.ERROR, "b"), d.Cause(d.ERROR, "c")])
    assert (level, msg) == (d.ERROR, "b; c")


def test_twin_causes_recover_when_the_cause_is_gone():
    warn = d.twin_causes(error=None, health=None, recent_rejects={"robot/workpiece_pose": "NaN"})
    assert d.summarize(warn)[0] == d.WARN and "robot/workpiece_pose" in d.summarize(warn)[1]
    assert d.summarize(d.twin_causes(error=None, health=None, recent_rejects={}))[0] == d.OK
    assert d.summarize(d.twin_causes(error="RuntimeError: x", health=None, recent_rejects={}))[0] == d.ERROR
    h_warn = {"status": "warn", "bounds": {"speed": 50.0}, "maxima": {"speed": 61.0},
              "warnings": ["element speed 61 m/s above 50 m/s"]}
    level, msg = d.summarize(d.twin_causes(error=None, health=h_warn, recent_rejects={}))
    assert level == d.WARN and "61 m/s" in msg
    assert d.summarize(d.health_causes({"status": "stopped", "warnings": ["NaN"]}))[0] == d.ERROR
    assert d.health_causes({"status": "ok"}) == []
    vals = dict(d.health_values(h_warn))
    assert vals["health_status"] == "warn" and vals["health/maxima/speed"] == "61"
    slow = d.twin_causes(error=None, health=None, recent_rejects={}, rtf=0.01, rtf_min=0.1)
    assert d.summarize(slow)[0] == d.WARN


def test_vision_causes():
    assert d.summarize(d.vision_causes(last_error=None, last_clamps=None, recent_rejects={}))[0] == d.OK
    assert d.summarize(d.vision_causes(last_error=None, last_clamps=0, recent_rejects={}))[0] == d.WARN
    assert d.summarize(d.vision_causes(last_error=None, last_clamps=40, missing_rows=10, rows=100,
                                       recent_rejects={}))[0] == d.WARN
    assert d.summarize(d.vision_causes(last_error=None, last_clamps=40, missing_rows=1, rows=100,
                                       recent_rejects={}))[0] == d.OK
    assert d.summarize(d.vision_causes(last_error="boom", last_clamps=40, recent_rejects={}))[0] == d.ERROR


def test_reject_log_recent_window():
    from brush_nodes.node_common import RejectLog

    class Log:
        def warning(self, _):
            pass

    now = [0.0]
    log = RejectLog(Log(), clock=lambda: now[0])
    log.reject("a", "bad")
    assert log.recent(5.0) == {"a": "bad"}
    now[0] = 5.1
    assert log.recent(5.0) == {} and log.total == 1  # counts stay, the level recovers


def _level(status):
    return status.level[0] if isinstance(status.level, bytes) else int(status.level)


@pytest.mark.ros
def test_twin_diagnostics_warn_then_recover_and_clock_qos(rclpy_context, monkeypatch):
    from rclpy.qos import HistoryPolicy, ReliabilityPolicy

    from tests.brush_nodes.test_twin_node import GAP, R_TIP, Rig

    monkeypatch.setattr(d, "REJECT_HOLD_S", 3.0)  # > the 1 s publishing period, also on a loaded machine
    rig = Rig(rclpy_context, chunk=0.001)
    diags = Collector(rig.probe, "diagnostics", depth=100)
    try:
        twin = lambda: [s for m in diags.msgs for s in m.status if s.name.endswith(": twin")]  # noqa: E731
        assert spin_until(rig.ex, lambda: twin(), 10.0), "no twin status on /diagnostics"
        assert _level(twin()[-1]) == d.OK, twin()[-1].message
        rig.pose(0.0, float("nan"))
        assert spin_until(rig.ex, lambda: _level(twin()[-1]) == d.WARN, 10.0)
        assert "robot/workpiece_pose" in twin()[-1].message
        n = len(twin())
        assert spin_until(rig.ex, lambda: len(twin()) > n and _level(twin()[-1]) == d.OK, 20.0), \
            twin()[-1].message  # recovered once no input is refused any more
        keys = {kv.key for kv in twin()[-1].values}
        assert {"sim_time", "real_time_factor", "rejected_total"} <= keys
        assert "sim_time_s" not in keys and "real_time_factor_node" not in keys
        from brush_msgs_py.metrics import is_metric_key
        assert all(is_metric_key(k) for k in keys), sorted(k for k in keys if not is_metric_key(k))
        info = rig.probe.get_publishers_info_by_topic("/clock")
        assert info, "no /clock publisher"
        qos = info[0].qos_profile
        assert qos.reliability == ReliabilityPolicy.BEST_EFFORT and qos.history in (
            HistoryPolicy.KEEP_LAST, HistoryPolicy.UNKNOWN)
        assert qos.depth in (1, 0)  # depth is not sent in discovery data by every rmw (0 = unknown)
        assert rig.node.clock_pub.qos_profile.depth == 1
        del GAP, R_TIP
    finally:
        rig.close()


@pytest.mark.parametrize("argv", [
    [sys.executable, "-m", "brush_nodes.twin_node", "--help"],
    [sys.executable, "-m", "brush_nodes.cli", "node", "vision", "--help"],
    [sys.executable, "-m", "brush_nodes.llts_emulator", "-h"],
])
def test_every_node_entry_point_answers_help(argv):
    r = subprocess.run(argv, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("usage:") and "parameters" in r.stdout


def test_unknown_node_argument_is_refused():
    r = subprocess.run([sys.executable, "-m", "brush_nodes.robot_emulator", "--bogus"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "--bogus" in r.stderr and "Traceback" not in r.stderr
