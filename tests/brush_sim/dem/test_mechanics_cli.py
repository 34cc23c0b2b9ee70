"""`brush-sim filament` and `brush-sim bench mechanics` from the outside (small runs)."""

from __future__ import annotations

import json

import pytest

from brush_sim.cli import main
from brush_sim.dem.references import Cantilever
from brush_sim.materials import get_material


def _json(capsys, argv):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_filament_tip_force_json(capsys):
    out = _json(capsys, ["filament", "--length", "0.025", "--diameter", "1.1e-3", "--elements", "20",
                         "--tip-force", "0.01", "--hub-radius", "0", "--safety-factor", "0.5",
                         "--damping-ratio", "0.1", "--json"])
    for key in ("tip_position", "tip_rotation", "first_frequency", "time_step", "steps", "wall_time"):
        assert key in out
    ref = Cantilever(length=0.025, diameter=1.1e-3, material=get_material("pa612_sic"))
    assert out["tip_position"][1] == pytest.approx(ref.tip_deflection(0.01), rel=0.01)
    # tip slope of a tip-loaded cantilever P l^2/(2EI) (rotation about z), 1 %
    assert out["tip_rotation"][2] == pytest.approx(0.01 * 0.025**2 / (2 * ref.EI), rel=0.01)
    assert out["steps"] > 0 and out["time_step"] < out["dt_crit"]


def test_filament_release_gives_first_frequency(capsys):
    out = _json(capsys, ["filament", "--release-deflection", "2.5e-4", "--hub-radius", "0",
                         "--damping-ratio", "0", "--safety-factor", "0.5", "--periods", "3", "--json"])
    assert out["first_frequency"] == pytest.approx(out["first_frequency_continuum"], rel=0.02)


def test_filament_bad_input_exits_2(capsys):
    assert main(["filament", "--length", "-1"]) == 2
    assert "--length" in capsys.readouterr().err
    assert main(["filament", "--time-step", "1e-3"]) == 2
    assert "stability limit" in capsys.readouterr().err
    # a device name Warp does not know, or one this machine lacks: a UserError, not a traceback
    assert main(["filament", "--device", "tpu"]) == 2
    err = capsys.readouterr().err
    assert "--device tpu" in err and "devices here: cpu" in err  # cpu is always listed first
    for argv, message in ((["--revolutions", "-1", "--hub-speed", "100"], "--revolutions must be > 0"),
                          (["--periods", "0"], "--periods must be > 0"),
                          (["--max-periods", "-2"], "--max-periods must be > 0"),
                          (["--hub-radius", "-0.01"], "--hub-radius must be >= 0 m"),
                          (["--release-deflection", "0.03"], "smaller than the filament length 0.025 m")):
        assert main(["filament", *argv]) == 2, argv
        assert message in capsys.readouterr().err


def test_bench_mechanics_quick_writes_a_section(tmp_path, capsys):
    results = tmp_path / "bench.md"
    assert main(["bench", "mechanics", "--quick", "--skip-accuracy", "--results", str(results)]) == 0
    text = results.read_text()
    assert "Filament mechanics (cpu)" in text and "| 36 | 720 | walk |" in text
