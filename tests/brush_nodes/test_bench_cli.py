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
