"""`brush-sim calibrate`: the stored calibrations are what calibrate produces, and the model with them
matches the DEM (a stored reference grid, and a small DEM run made here)."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import pytest

from brush_sim.cli import main
from brush_sim.realtime import calibration_path, load_calibration
from brush_sim.realtime.fit import compare, load_reference, run_dem_point, run_model_point

DATA = Path(__file__).parent / "data"
SEED1_REF = str(resources.files("brush_sim.realtime").joinpath("data/seed1_reduced_dem.json"))
SMALL = ["tool.filament_count=400", "model.elements_per_filament=5", "model.contact_stiffness_factor=0.1"]


def test_stored_seed1_calibration_is_reproduced_from_its_dem_reference(capsys):
    # refits from the stored DEM figures of the calibration points (realtime runs only)
    assert main(["calibrate", "seed1_round_brush", "--reference", SEED1_REF, "--check", "--tolerance", "0.01"]) == 0
    assert "reproduced" in capsys.readouterr().out


def test_stored_seed1_calibration_matches_the_dem_at_a_validation_point():
    cal = load_calibration(calibration_path("seed1_round_brush"))
    ref = load_reference(SEED1_REF)
    used = [p["point"] for p in cal.source["points"]]
    point = {"process.brushing_velocity": 20.0, "process.infeed": 0.003}
    assert point not in used
    dem = next(p["dem"] for p in ref["points"] if p["point"] == point)
    m = run_model_point("seed1_round_brush", ref["base_overrides"], point, calibration=cal,
                        sector_deg=ref["sector_deg"])
    err = compare(m, dem)
    assert abs(err["mean_normal_force"]) < 0.15 and abs(err["mean_tangential_force"]) < 0.15
    assert abs(err["contact_area"]) < 0.25


def test_calibrate_on_a_small_scene_reproduces_the_stored_values_and_matches_a_dem_run(tmp_path):
    stored = DATA / "small.calibration.yaml"
    out = tmp_path / "small.calibration.yaml"
    args = ["calibrate", "seed1_round_brush", *sum((["--set", s] for s in SMALL), []),
            "--point", "process.brushing_velocity=30,process.infeed=0.002", "--sector", "60"]
    assert main([*args, "--out", str(out)]) == 0  # real DEM run
    new, old = load_calibration(out), load_calibration(stored)
    assert new.force_scale == pytest.approx(old.force_scale, rel=0.02)
    assert new.speed_exponent == old.speed_exponent == 0.0  # one tip speed: not fitted
    # validation at another point, DEM run here
    point = {"process.brushing_velocity": 10.0, "process.infeed": 0.003}
    dem = run_dem_point("seed1_round_brush", SMALL, point, sector_deg=60)
    m = run_model_point("seed1_round_brush", SMALL, point, calibration=old, sector_deg=60)
    err = compare(m, dem)
    assert abs(err["mean_normal_force"]) < 0.15 and abs(err["mean_tangential_force"]) < 0.15
    assert abs(err["contact_area"]) < 0.25


def test_calibrate_bad_input_exits_2(capsys, tmp_path):
    assert main(["calibrate", "seed1_round_brush", "--point", "nonsense", "--out", str(tmp_path / "x.yaml")]) == 2
    assert "--point 'nonsense'" in capsys.readouterr().err
    bad = tmp_path / "bad.calibration.yaml"
    bad.write_text("constants:\n  force_scal: 1.0\n")
    with pytest.raises(Exception, match="unknown constant"):
        load_calibration(bad)
