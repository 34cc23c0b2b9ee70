"""Assembled round brush vs plate: action = reaction, effects that cost nothing, overlaps, infeed trend, CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest

# a tiny round brush: 200 filaments on the full mantle, a 60 deg sector of it (~33 filaments x 4 elements)
SMALL = ["tool.filament_count=200", "model.elements_per_filament=4", "model.contact_stiffness_factor=0.1",
         "process.brushing_velocity=60", "outputs.wrench_sample_rate=20000", "model.node_pitch=0.0005"]


def _scene(*extra):
    from brush_sim.scene import load_scene

    return load_scene("seed1_round_brush", overrides=SMALL + list(extra))


class _Probe:
    """Evaluator placed after the contacts: records sum of element forces and the workpiece force."""

    name = "probe"

    def __init__(self, sensors):
        self.sensors = sensors
        self.rows = []

    def eval(self, model, state, control, dt):
        f_el = state.f.numpy().astype(np.float64)
        f_wp = self.sensors.arrays.wrench.numpy()[0].astype(np.float64)
        self.rows.append((f_el.sum(axis=0), f_wp, np.abs(f_el).sum()))


def test_action_equals_reaction_every_step():
    from brush_sim.dem.brush import Sector
    from brush_sim.dem.run import Simulation
    from brush_sim.process import hold

    # a dense 20 deg sector already in the contact zone (plate at 0.3 mm infeed from t = 0)
    scene = _scene("process.infeed=0.0003", "tool.filament_count=2000")
    prog = hold(position=(0, -(0.075 - 0.0003), 0), spindle_speed=800.0, surface_normal=(0, 1, 0),
                orientation_xyzw=(0, 0, 0, 1), tip_envelope=0.075)
    # the separate sequence: the probe reads the plate forces from state.f, where the folded one
    # never puts them (tests/brush_sim/dem/test_folded_step.py: both give the same bits)
    sim = Simulation(scene, sector=Sector(start=-np.pi / 2 - 0.17, angle=0.35), program=prog, fold=False)
    sim.solver.use_graphs = False  # the probe reads arrays on the host: step one by one
    probe = _Probe(sim.sensors)
    sim.solver.force_evaluators.insert(len(sim.solver.force_evaluators) - 1, probe)  # before the tick
    sim.advance_steps(400)
    sums = np.array([r[0] for r in probe.rows])
    wps = np.array([r[1] for r in probe.rows])
    scale = np.array([r[2] for r in probe.rows])
    assert (scale > 0).sum() >= 0.9 * len(scale)  # contacts in (nearly) every step
    assert sim.sensors.counters()["element_contact_steps"] > 0  # element-element pairs too
    # element forces from the contacts + force on the workpiece = 0, each step (float32 sums)
    resid = np.linalg.norm(sums + wps, axis=1)
    assert np.all(resid <= 1e-5 * np.maximum(scale, 1e-9))


def test_inter_filament_off_builds_and_launches_nothing_for_it():
    from brush_sim.dem.contacts import FilamentContacts
    from brush_sim.dem.run import Simulation

    for switch, expect in (("off", False), ("on", True)):
        sim = Simulation(_scene(f"effects.inter_filament_contact={switch}", "outputs.contact_frequency=false"))
        sim.advance_steps(4)
        launched = sim.launched()
        has = any(isinstance(ev, FilamentContacts) for ev in sim.solver.force_evaluators)
        assert has is expect
        assert ("pair_contact" in launched) is expect
        assert ("pair_clock_check" in launched) is expect
        assert launched.get("workpiece_contact") == 4
        assert sim.analysis.effects["inter_filament_contact"].on is expect


def test_auto_effects_say_why():
    from brush_sim.dem.brush import tool_layout
    from brush_sim.dem.analyzer import analyze

    scene = _scene("effects.inter_filament_contact=auto", "effects.friction=auto",
                   "model.friction_workpiece=0", "model.friction_filament=0")
    a = analyze(scene, tool_layout(scene))
    assert a.effects["friction"].on is False and "zero" in a.effects["friction"].why
    assert a.effects["inter_filament_contact"].on is True and "tip gap" in a.effects["inter_filament_contact"].why


def test_initial_overlaps_are_reported():
    from brush_sim.dem.analyzer import initial_overlaps
    from brush_sim.dem.brush import tool_layout
    from brush_sim.dem.run import Simulation
    from brush_sim.process import hold
    from brush_sim.scene import load_scene

    # plate already at 2 mm infeed at t = 0: the bottom filaments start inside it
    prog = hold(position=(0, -(0.075 - 0.002), 0), spindle_speed=100.0, surface_normal=(0, 1, 0),
                orientation_xyzw=(0, 0, 0, 1), tip_envelope=0.075)
    sim = Simulation(_scene("effects.inter_filament_contact=off"), program=prog)
    rep = sim.initial_overlaps()
    assert rep["workpiece_elements"] > 0 and rep["workpiece_max_depth"] == pytest.approx(0.002, rel=0.05)
    # the published cup brush has overlapping rods at the root (docs/physics.md section 1)
    cup = load_scene("seed2_cup_brush")
    rep = initial_overlaps(tool_layout(cup), cup.tool)
    assert rep["root_pairs"] > 0 and rep["root_max_depth"] > 0


def test_sector_against_plate_force_rises_with_infeed_and_cli_writes_outputs(tmp_path, capsys):
    from brush_sim.cli import main

    fn = []
    for i, a_e in enumerate((0.001, 0.003)):
        out = tmp_path / f"r{i}"
        args = ["run", "seed1_round_brush", "--sector", "60", "--out", str(out)]
        # denser than SMALL (800 filaments, 133 in the sector) and at 30 m/s, so that the window mean
        # is over many filaments in the contact zone
        for o in SMALL + ["tool.filament_count=800", "process.brushing_velocity=30", f"process.infeed={a_e}"]:
            args += ["--set", o]
        if i == 0:
            args.append("--no-plots")
        assert main(args) == 0
        wrote = [ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("wrote ")]
        assert len(wrote) == 1 and "summary.json" in wrote[0] and "maps.npz" in wrote[0]
        assert ("force.png" in wrote[0]) == (i == 1) and "plots" not in wrote[0]  # says what it wrote
        s = json.loads((out / "summary.json").read_text())
        for key in ("mean_normal_force", "mean_tangential_force", "contact_area", "pressure_max", "pressure_mean",
                    "contact_frequency", "time_step", "steps", "wall_time", "device", "effects",
                    "contact_slot_overflow", "health", "window_samples"):
            assert key in s
        assert "slipped_length" not in s and "tip_force_max" not in s  # sensors off: not reported
        assert s["reduced"]["sector_deg"] == 60 and s["device"] == "cpu"
        assert (out / "wrench.npz").exists() and (out / "maps.npz").exists()
        fn.append(s["mean_normal_force"])
        assert s["mean_normal_force"] > 0 and s["contact_area"] > 0
    assert (tmp_path / "r1" / "force.png").exists() and (tmp_path / "r1" / "pressure.png").exists()
    assert fn[1] > 1.5 * fn[0]


def test_sweep_runs_the_grid_and_writes_table_and_plots(tmp_path):
    from brush_sim.cli import main
    from brush_sim.commands.sweep import parse_grid

    assert parse_grid(["process.infeed=0.001,0.002", "a.b=x"]) == [("process.infeed", [0.001, 0.002]), ("a.b", ["x"])]
    # written as 1e-3 (no dot): a float, as in the scene files, so the sweep plots can use it
    args = ["sweep", "seed1_round_brush", "--grid", "process.infeed=1e-3,3e-3", "--sector", "60",
            "--no-plots", "--out", str(tmp_path), "--results", str(tmp_path / "results.md")]
    for o in SMALL + ["effects.inter_filament_contact=off"]:
        args += ["--set", o]
    assert main(args) == 0
    section = (tmp_path / "results.md").read_text()
    assert "Sweep process.infeed" in section and " dt " in section and "F_n,mu [N]" in section
    rows = json.loads((tmp_path / "sweep.json").read_text())["points"]
    assert [r["point"]["process.infeed"] for r in rows] == [0.001, 0.003]
    assert (tmp_path / "fn.png").exists() and (tmp_path / "ac.png").exists()
    assert "F_n,mu [N]" in (tmp_path / "sweep.md").read_text()
    assert len((tmp_path / "sweep.csv").read_text().splitlines()) == 3
