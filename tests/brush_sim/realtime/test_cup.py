"""The cup brush on both levels through one run_process: why it has no stored calibration
(docs/fidelity.md, "Realtime level vs DEM: the cup brush"): the DEM runs past the rods' yield
strength with its tips stuck, the realtime level's tips slide, so no force scale maps one onto the other."""

from __future__ import annotations

import warnings

from brush_sim.dem.run import run_process
from brush_sim.realtime import calibration_path
from brush_sim.scene import load_scene

CUP = ["outputs.force_map=true", "process.feed_rate=0.2", "process.start_gap=0", "process.dwell=0.001",
       "process.infeed=0.00002", "effects.inter_filament_contact=off",
       "model.friction_workpiece=0.44"]  # seed 2's brass-steel mu (the scene slides its tips at 0.15)


def test_cup_dem_and_realtime_differ_in_kind_and_the_cup_has_no_calibration():
    assert not calibration_path("seed2_cup_brush").exists()
    dem = run_process(load_scene("seed2_cup_brush", overrides=CUP + ["model.fidelity=dem"]), max_time=0.003,
                      progress=False, keep_going=True).summary
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # no calibration: documented defaults
        rt = run_process(load_scene("seed2_cup_brush", overrides=CUP + ["model.fidelity=realtime"]),
                         max_time=0.003, progress=False).summary
    assert dem["fidelity"] == "dem" and rt["fidelity"] == "realtime"
    # the DEM: past the brass yield strength (its guard records it) with the tips stuck (F_t/F_n < mu = 0.44)
    assert dem["health"]["violations"] and dem["health"]["maxima"]["stress"] > 450e6
    assert dem["mean_tangential_force"] / dem["mean_normal_force"] < 0.15
    # the realtime level: sliding tips, and a force several times smaller
    assert rt["mean_tangential_force"] / rt["mean_normal_force"] > 0.25
    assert dem["mean_normal_force"] > 2.5 * rt["mean_normal_force"]
    assert dem["contact_area"] > 0 and rt["contact_area"] > 0
