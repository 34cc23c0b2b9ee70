"""`brush-cell bench record` refuses bad options before it starts any process."""

from __future__ import annotations

import pytest

from brush_nodes.cli import main


@pytest.mark.parametrize("argv, message", [
    (["--map-size", "abc"], "--map-size 'abc': expected WIDTHxHEIGHT"),
    (["--duration", "-1"], "--duration -1.0: expected > 0"),
    (["--wrench-rate", "0"], "--wrench-rate 0.0: expected > 0"),
    (["--profile-points", "0"], "expected at least 1 point"),
    (["--map-size", "0x400"], "expected at least 1 point and 1x1 px"),
])
def test_bad_bench_record_options_exit_2(argv, message, capsys):
    assert main(["bench", "record", "--no-results", *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


@pytest.mark.parametrize("argv, message", [
    (["--duration", "0"], "--duration 0: expected a finite value > 0"),
    (["--wrench-rate", "500"], "--wrench-rate 500 Hz: the live twin publishes the wrench at >= 1 kHz"),
    (["--scene", "seed2_cup_brush"], "bench live plunges a round brush"),
    (["--fidelity", "ultra"], "fidelity 'ultra': expected one of realtime, scene, coarse"),
])
def test_bad_bench_live_options_exit_2(argv, message, capsys):
    assert main(["bench", "live", "--no-results", *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
