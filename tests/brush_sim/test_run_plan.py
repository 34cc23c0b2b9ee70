"""`brush-sim run` says what it will cost before it starts, records its provenance, prints units,
and refuses an override that a sector run would ignore."""

import json

from brush_sim.plan import plan_run
from brush_sim.scene import load_scene

SMALL = ["tool.filament_count=120", "model.elements_per_filament=4", "model.contact_stiffness_factor=0.1",
         "effects.inter_filament_contact=off"]


def test_plan_counts_steps_and_elements_and_offers_cheaper_ways():
    scene = load_scene("seed1_round_brush")
    plan = plan_run(scene, device="cpu")
    assert plan.elements == 4094 * 20 and plan.filaments == 4094
    assert abs(plan.steps * plan.time_step - plan.sim_time) < 2 * plan.time_step
    assert plan.estimated_wall_time > 3600  # hours on a CPU: the cheaper ways are listed
    text = "\n".join(plan.lines())
    assert "--sector 60" in text and "--device cuda" in text and "elements_per_filament=10" in text
    assert "--set model.fidelity=realtime" in text  # the realtime level is a cheaper way too
    sector = plan_run(scene, device="cpu", sector_deg=60)
    assert sector.filaments == round(4094 / 6) and sector.estimated_wall_time < plan.estimated_wall_time / 50
    assert plan_run(scene, device="cuda").estimated_wall_time < plan.estimated_wall_time / 20


def test_run_prints_the_plan_first_and_writes_provenance(tmp_path, capsys):
    from brush_sim.cli import main

    out = tmp_path / "r"
    args = ["run", "seed1_round_brush", "--sector", "60", "--max-time", "2e-5", "--no-plots", "--out", str(out)]
    for o in SMALL:
        args += ["--set", o]
    assert main(args) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("plan: seed1_round_brush on cpu, a 60 deg sector, DEM level: 20 filaments, 80 elements")
    assert "estimated wall time" in lines[1]
    assert any(ln.strip().startswith("mean_normal_force:") and ln.rstrip().endswith((" N", "n/a")) for ln in lines)
    assert any(ln.strip().startswith("time_step:") and ln.rstrip().endswith(" ns") for ln in lines)
    assert any(ln.strip() == "fidelity: dem" for ln in lines)
    assert json.loads((out / "summary.json").read_text())["fidelity"] == "dem"  # the level that ran
    prov = json.loads((out / "summary.json").read_text())["provenance"]
    assert prov["overrides"] == SMALL and prov["sector_deg"] == 60 and prov["device"] == "cpu"
    assert prov["scene"]["tool"]["filament_count"] == 120 and len(prov["scene_hash"]) == 16
    assert prov["estimated_wall_time"] > 0 and prov["warp"] and prov["numpy"]


def test_dwell_override_with_a_sector_is_refused(tmp_path, capsys):
    from brush_sim.cli import main

    args = ["run", "seed1_round_brush", "--sector", "60", "--set", "process.dwell=0.01", "--out", str(tmp_path / "x")]
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("brush-sim run: error: --set process.dwell: not used by a sector run")
    assert not (tmp_path / "x").exists()
