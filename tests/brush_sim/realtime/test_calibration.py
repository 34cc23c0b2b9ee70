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


def test_stored_seed1_calibration_matches_the_dem_at_every_reference_point():
    # the targets over the seed-1 grid (and the sparser tool): F_n,mu and F_t,mu within 15 %,
    # A_c within 25 % at every point; 7 of the 11 are validation points
    cal = load_calibration(calibration_path("seed1_round_brush"))
    ref = load_reference(SEED1_REF)
    used = [p["point"] for p in cal.source["points"]]
    assert len(used) == 4 and {"process.brushing_velocity": 30.0, "process.infeed": 0.001} not in used
    assert cal.tip_mass > 0 and "strike_damping" in cal.source["fitted"]  # striking is on
    errors = {}
    for p in ref["points"]:
        m = run_model_point("seed1_round_brush", ref["base_overrides"], p["point"], calibration=cal,
                            sector_deg=ref["sector_deg"])
        errors[tuple(p["point"].values())] = compare(m, p["dem"])
    assert len(errors) == 11
    for point, err in errors.items():
        assert abs(err["mean_normal_force"]) < 0.15 and abs(err["mean_tangential_force"]) < 0.15, point
        assert abs(err["contact_area"]) < 0.25, point


def test_without_striking_the_fast_tips_overestimate_a_c():
    # what the striking constants fix: the quasi-static tips stay on the surface (30 m/s, 1 mm: +71 %)
    cal = load_calibration(calibration_path("seed1_round_brush")).with_values(tip_mass=0.0)
    ref = load_reference(SEED1_REF)
    point = {"process.brushing_velocity": 30, "process.infeed": 0.001}
    dem = next(p["dem"] for p in ref["points"] if p["point"] == point)
    m = run_model_point("seed1_round_brush", ref["base_overrides"], point, calibration=cal,
                        sector_deg=ref["sector_deg"])
    assert compare(m, dem)["contact_area"] > 0.5


def test_dem_reference_was_rerun_after_the_friction_fix_and_moved_little():
    # docs/fidelity.md: the grid made before the tangential-stiffness fix and rerun after it agree
    # within 2.5 % in F_n,mu, F_t,mu and A_c at every point
    ref = load_reference(SEED1_REF)
    assert ref["git_commit"].startswith("5ed0f03") and ref["previous_commit"] == "856565e"
    for p in ref["points"]:
        for key in ("mean_normal_force", "mean_tangential_force", "contact_area"):
            assert abs(p["dem"][key] / p["previous"][key] - 1.0) < 0.025, (p["point"], key)


def test_calibrate_on_a_small_scene_reproduces_the_stored_values_and_matches_a_dem_run(tmp_path):
    stored = DATA / "small.calibration.yaml"
    out = tmp_path / "small.calibration.yaml"
    args = ["calibrate", "seed1_round_brush", *sum((["--set", s] for s in SMALL), []),
            "--point", "process.brushing_velocity=30,process.infeed=0.002", "--sector", "60"]
    assert main([*args, "--out", str(out)]) == 0  # real DEM run
    new, old = load_calibration(out), load_calibration(stored)
    assert new.force_scale == pytest.approx(old.force_scale, rel=0.02)
    assert new.speed_exponent == old.speed_exponent == 0.0  # one tip speed: not fitted
    # the stored file predates the striking model (tips kept on the surface: A_c +173 % at 30 m/s on this
    # sparse tool); the refit's striking constants bring A_c at the point within 50 %
    err_old = old.source["points"][0]["error"]["contact_area"]
    err_new = new.source["points"][0]["error"]["contact_area"]
    assert old.tip_mass == 0 and new.tip_mass > 0 and err_old > 1.5 and abs(err_new) < 0.5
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
