"""One command path: `brush-sim run`, `run_process` and `sweep` honour ``model.fidelity: realtime`` (the
realtime level runs, with the DEM's outputs, and says so), and refuse in one line what it cannot do."""

from __future__ import annotations

import json

import numpy as np
import pytest

from brush_sim.cli import main
from brush_sim.scene import load_scene

RT = ["model.fidelity=realtime", "tool.filament_count=1000", "process.brushing_velocity=20", "process.infeed=0.002"]


def _sets(overrides):
    return sum((["--set", o] for o in overrides), [])


def test_run_runs_the_realtime_level_with_the_dem_outputs(tmp_path, capsys):
    from brush_sim.realtime import run_realtime

    out = tmp_path / "r"
    assert main(["run", "seed1_round_brush", *_sets(RT), "--sector", "60", "--out", str(out)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("plan: seed1_round_brush on the realtime level (model.fidelity = realtime")
    assert "a 60 deg sector: 167 filaments" in lines[0] and "us = " in lines[0]
    assert "estimated wall time" in lines[1] and "planar path" in lines[1]
    assert any(ln.strip() == "fidelity: realtime" or ln.strip().startswith("fidelity: realtime (planar path")
               for ln in lines)
    s = json.loads((out / "summary.json").read_text())
    assert s["fidelity"] == "realtime" and s["device"] == "cpu" and s["reduced"]["sector_deg"] == 60
    for key in ("mean_normal_force", "mean_tangential_force", "contact_area", "pressure_max", "pressure_mean",
                "time_step", "steps", "wall_time", "health", "window_samples", "window", "provenance"):
        assert key in s, key
    for name in ("wrench.npz", "maps.npz", "force.png", "force_map.png", "pressure.png"):
        assert (out / name).exists(), name
    # it is the realtime level that ran: the same figures as run_realtime of the same scene
    ref = run_realtime(load_scene("seed1_round_brush", overrides=RT), sector_deg=60, progress=False).summary
    for key in ("mean_normal_force", "mean_tangential_force", "contact_area"):
        assert s[key] == pytest.approx(ref[key], rel=1e-9)
    w = np.load(out / "wrench.npz")
    assert w["force"].shape == (len(w["times"]), 3) and np.all(-w["force"][:, 1] >= 0)
    # the DEM is still what a plain scene runs (its summary says so): tests/brush_sim/test_run_plan.py


def test_run_process_and_sweep_honour_the_level(tmp_path):
    from brush_sim.dem.run import run_process

    r = run_process(load_scene("seed1_round_brush", overrides=RT), sector_deg=60, progress=False)
    assert r.summary["fidelity"] == "realtime" and "brush" in r.extra  # no DEM Simulation was built
    out = tmp_path / "sw"
    assert main(["sweep", "seed1_round_brush", *_sets(RT[:2]), "--grid", "process.infeed=0.001,0.002",
                 "--sector", "60", "--no-plots", "--out", str(out)]) == 0
    doc = json.loads((out / "sweep.json").read_text())
    assert [p["summary"]["fidelity"] for p in doc["points"]] == ["realtime", "realtime"]
    fn = [p["summary"]["mean_normal_force"] for p in doc["points"]]
    assert 0 < fn[0] < fn[1]


def test_full_program_with_max_time_before_the_window_says_why(tmp_path):
    out = tmp_path / "p"
    assert main(["run", "seed1_round_brush", *_sets(RT + ["tool.filament_count=300"]), "--max-time", "0.004",
                 "--no-plots", "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["fidelity"] == "realtime" and s["mean_normal_force"] is None
    assert "ends before the averaging window" in s["undefined"]["mean_normal_force"]
    assert s["sim_time"] == pytest.approx(0.004, abs=s["time_step"])


@pytest.mark.parametrize("option, says", [(["--device", "cuda"], "--device cuda: the realtime level runs on the CPU"),
                                          (["--keep-going"], "--keep-going: the realtime level has no DEM health")])
def test_options_the_level_cannot_do_are_refused_in_one_line(tmp_path, capsys, option, says):
    out = tmp_path / "x"
    assert main(["run", "seed1_round_brush", *_sets(RT), "--sector", "60", *option, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("brush-sim run: error: model.fidelity = realtime: ")
    assert says in err[0] and "--set model.fidelity=dem" in err[0]
    assert not out.exists()
    from brush_sim.dem.run import run_process
    from brush_sim.errors import UserError

    with pytest.raises(UserError, match="model.fidelity = realtime"):
        run_process(load_scene("seed1_round_brush", overrides=RT), sector_deg=60, progress=False,
                    **({"device": "cuda"} if option[0] == "--device" else {"keep_going": True}))


def test_dem_points_of_calibrate_run_the_dem_whatever_the_scene_says(monkeypatch):
    import brush_sim.dem.run as dem_run
    from brush_sim.realtime.fit import run_dem_point

    seen = {}

    def fake(scene, **kw):
        seen["fidelity"] = scene.model.fidelity
        raise RuntimeError("stop here")

    monkeypatch.setattr(dem_run, "run_process", fake)
    with pytest.raises(RuntimeError, match="stop here"):
        run_dem_point("seed1_round_brush", ["model.fidelity=realtime"], {}, sector_deg=60)
    assert seen["fidelity"] == "dem"
