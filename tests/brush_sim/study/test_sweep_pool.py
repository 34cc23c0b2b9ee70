"""`brush-sim sweep` on the local pool: design options, sampled designs end to end, resume of a
grown grid (only the new points run)."""

from __future__ import annotations

import json

import pytest

from brush_sim.cli import main

from ._tiny import TINY


@pytest.mark.parametrize("design, says", [
    ([], "no design given"),
    (["--grid", "process.infeed=1e-3", "--lhs", "4", "--range", "process.infeed=1e-3:2e-3"], "--grid and --lhs given together"),
    (["--grid", "process.infeed=1e-3", "--range", "process.infeed=1e-3:2e-3"], "--range process.infeed=1e-3:2e-3: only with"),
    (["--lhs", "3"], "needs at least one --range"),
    (["--sobol", "3", "--range", "process.infeed=1e-3:2e-3"], "power of 2"),
    (["--lhs", "3", "--range", "process.infeed=0.026:0.03"], "process.infeed"),  # sampled points the scene refuses
    (["--grid", "process.infeed=1e-3", "--engine", "pool", "--address", "auto"], "only with --engine ray"),
    (["--grid", "process.dwell=0.01,0.02", "--sector", "60"], "--set process.dwell: not used by a sector run"),
])
def test_bad_designs_fail_before_the_folder_is_made(tmp_path, capsys, design, says):
    out = tmp_path / "o"
    assert main(["sweep", "seed1_round_brush", *design, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert says in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_latin_hypercube_sweep_writes_table_and_plots(tmp_path):
    rc = main(["sweep", "seed1_round_brush", "--lhs", "2", "--range", "process.infeed=0.001:0.003", "--seed", "5",
               *TINY, "--out", str(tmp_path)])
    assert rc == 0
    doc = json.loads((tmp_path / "sweep.json").read_text())
    assert doc["design"]["kind"] == "lhs" and doc["design"]["seed"] == 5
    lo_half = [p["point"]["process.infeed"] < 0.002 for p in doc["points"]]
    assert sorted(lo_half) == [False, True]  # one point per stratum
    assert all(p["status"] == "ok" and p["summary"]["mean_normal_force"] > 0 for p in doc["points"])
    assert doc["provenance"]["version"] and "--lhs 2" in doc["provenance"]["command"]
    assert (tmp_path / "fn.png").exists() and (tmp_path / "ac.png").exists()


def test_a_grown_grid_runs_only_its_new_points(tmp_path, capsys):
    out = str(tmp_path)
    assert main(["sweep", "seed1_round_brush", "--grid", "process.infeed=0.001", *TINY, "--out", out]) == 0
    first = (tmp_path / "run_00" / "point.json").read_bytes()
    capsys.readouterr()
    assert main(["sweep", "seed1_round_brush", "--grid", "process.infeed=0.001,0.002", *TINY, "--out", out]) == 0
    assert "resume: 1 of 2 points" in capsys.readouterr().out
    assert (tmp_path / "run_00" / "point.json").read_bytes() == first
    doc = json.loads((tmp_path / "sweep.json").read_text())
    assert [p["from_store"] for p in doc["points"]] == [True, False]
    assert main(["sweep", "seed1_round_brush", "--grid", "process.infeed=0.001", *TINY, "--no-resume", "--out", out]) == 0
    assert "resume:" not in capsys.readouterr().out
    assert json.loads((tmp_path / "sweep.json").read_text())["points"][0]["from_store"] is False
    # another --set changes every point's scene hash: nothing is reused
    assert main(["sweep", "seed1_round_brush", "--grid", "process.infeed=0.001,0.002", *TINY,
                 "--set", "model.contact_stiffness_factor=0.12", "--out", out]) == 0
    assert "resume:" not in capsys.readouterr().out


def test_explicit_points_from_a_csv_file_run_end_to_end(tmp_path):
    f = tmp_path / "points.csv"
    f.write_text("process.infeed,model.contact_geometry\n0.002,sphere\n")
    assert main(["sweep", "seed1_round_brush", "--points", str(f), *TINY, "--out", str(tmp_path / "s")]) == 0
    doc = json.loads((tmp_path / "s" / "sweep.json").read_text())
    assert doc["design"] == {"kind": "points", "keys": ["process.infeed", "model.contact_geometry"], "count": 1,
                             "file": str(f)}
    p = doc["points"][0]
    assert p["status"] == "ok" and p["summary"]["mean_normal_force"] > 0
    summary = json.loads((tmp_path / "s" / p["name"] / "summary.json").read_text())
    assert summary["provenance"]["scene"]["model"]["contact_geometry"] == "sphere"  # the point's resolved scene
    assert (tmp_path / "s" / "fn.png").exists()
