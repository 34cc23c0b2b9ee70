"""Runtime health guard (brush_sim.dem.health): reductions against formulas, each bound trips, reports."""

from __future__ import annotations

import math

import numpy as np
import pytest

# a tiny round brush (as tests/brush_sim/dem/test_run.py): 200 filaments x 4 elements
SMALL = ["tool.filament_count=200", "model.elements_per_filament=4", "model.contact_stiffness_factor=0.1",
         "process.brushing_velocity=30", "outputs.wrench_sample_rate=20000", "model.node_pitch=0.0005",
         "effects.inter_filament_contact=off"]


def _sim(*extra, scene="seed1_round_brush", **kw):
    from brush_sim.dem.run import Simulation
    from brush_sim.scene import load_scene

    return Simulation(load_scene(scene, overrides=(SMALL if scene == "seed1_round_brush" else []) + list(extra)), **kw)


def test_bending_stress_and_elastic_energy_of_a_bent_filament_match_beam_theory():
    """A filament bent to a constant curvature kappa: outer-fibre stress E kappa r and elastic
    energy E I kappa^2 l / 2 (beam theory, from E and d alone), 1 %."""
    from brush_sim.materials import get_material

    sim = _sim("model.elements_per_filament=8", "effects.gravity=off")
    sim.control.set_hub_speed(0.0)  # no rotation: speed and kinetic energy are zero
    sim.state.v.zero_()
    sim.state.w.zero_()
    tool = sim.scene.tool
    n = 8
    el = tool.filament_length / n
    theta = 0.01  # [rad] per joint; the clamp joint gets half (half an element from the clamp)
    # kernels_rod: the clamp joint is twice as stiff (half lever), so it takes theta/2 for the same moment
    angles = np.cumsum([theta / 2] + [theta] * (n - 1))
    sim.state.bend_filament(sim.model, 0, angles, axis=np.cross(sim.model.host["filament_direction"][0], [0, 0, 1]))
    r = sim.guard.reduce()
    E = get_material(tool.material).E
    kappa = theta / el
    rad = tool.filament_diameter / 2
    assert r["bending_stress"] == pytest.approx(E * kappa * rad, rel=0.01)
    assert r["axial_stress"] < 1e-2 * r["bending_stress"]  # float32 rounding of the joint gaps only
    I = math.pi * tool.filament_diameter**4 / 64
    # n joints: n - 1 interior ones over a full element each, the clamp's over half an element
    assert r["elastic"] == pytest.approx(0.5 * E * I * kappa**2 * (n - 0.5) * el, rel=0.01)
    assert r["speed"] == 0.0 and r["nonfinite"] == 0
    assert sim.launched().get("health", 0) >= 1


def test_non_finite_state_stops_with_one_line_naming_the_filament():
    from brush_sim.dem.health import HealthError

    sim = _sim()
    sim.advance(40)
    v = sim.state.v.numpy()
    k = int(sim.model.host["filament_start"][7]) + 2
    v[k, 0] = np.nan
    sim.state.v.assign(v)
    with pytest.raises(HealthError) as err:
        sim.advance(1)
    msg = str(err.value)
    assert "\n" not in msg and "non-finite" in msg and "first at filament 7," in msg and "safety_factor" in msg
    assert "t = " in msg and sim.health["status"] == "stopped"


def test_keep_going_records_instead_and_status_says_so():
    sim = _sim(keep_going=True)
    sim.advance(40)
    assert sim.health["status"] == "ok" and sim.health["violations"] == []
    sim.state.v.assign(np.full((sim.model.element_count, 3), 500.0, np.float32))  # far beyond the speed bound
    sim.advance(1)
    h = sim.health
    assert h["status"] == "warn" and any("element speed" in v for v in h["violations"])
    assert h["maxima"]["speed"] > h["bounds"]["speed"]
    assert set(h) >= {"status", "bounds", "maxima", "warnings", "violations"}


def test_energy_beyond_the_work_put_in_is_a_violation():
    """20 m/s of relative motion appears with no work done: below the speed bound, above the energy one."""
    sim = _sim(keep_going=True)
    sim.advance(40)
    assert not sim.health["violations"]
    v = sim.state.v.numpy()
    v[:, 2] += 20.0  # along the spindle axis: not a rigid rotation
    sim.state.v.assign(v)
    sim.advance(1)
    h = sim.health
    assert h["maxima"]["speed"] < h["bounds"]["speed"]
    assert [line for line in h["violations"] if "mechanical energy" in line and "W_in" in line]
    assert h["maxima"]["energy"] > h["maxima"]["energy_allowed"]


def test_the_published_cup_brush_is_stopped_at_first_contact_by_rod_yield():
    """seed 2's process (1 mm, mu = 0.44) pressed at the issue's pace (start_gap 0, feed 0.2 m/s): the tips
    stick (F_t/F_n ~ tan 10 deg < mu) and the rods are loaded as columns (E A / l_free in series with the
    contact: 8.5 MN/m, 160 N a rod after 20 um); the guard stops it within 0.15 ms (the axial stress
    alone reaches 450 MPa after 33 um), where it used to run on to 25 kN."""
    from brush_sim.dem.health import HealthError

    sim = _sim("process.start_gap=0", "process.feed_rate=0.2", "process.infeed=0.001", "model.friction_workpiece=0.44",
               scene="seed2_cup_brush")
    sim.driver.set_keyframes(sim.program.times, sim.program.positions)
    with pytest.raises(HealthError, match=r"rod stress .* crossed the yield strength 450 MPa of brass_c2600"):
        for _ in range(8):
            sim.advance(sim.steps_for(2.5e-5))
    assert sim.sim_time <= 1.5e-4 + 1e-9


def test_summary_has_health_window_samples_and_explains_a_max_time_before_the_window():
    from brush_sim.dem.run import MIN_WINDOW_SAMPLES, run_process, window_sample_rate
    from brush_sim.errors import UserError
    from brush_sim.scene import load_scene

    scene = load_scene("seed1_round_brush", overrides=SMALL + ["outputs.wrench_sample_rate=1000"])
    early = run_process(scene, sector_deg=60, max_time=1e-4, progress=False).summary.as_dict()
    assert math.isnan(early["mean_normal_force"]) and early["window_samples"] == 0
    why = early["undefined"]["mean_normal_force"]
    assert "ends before the averaging window" in why and why in early["notes"]  # explained, not silent
    r = run_process(scene, sector_deg=60, progress=False)
    s = r.summary.as_dict()
    assert s["health"]["status"] in ("ok", "warn") and s["health"]["checks"] >= 1
    assert s["window_samples"] >= MIN_WINDOW_SAMPLES  # 1 kHz asked for: raised, and said so
    assert s["wrench_sample_rate"] > 1000 and any("raised to" in n for n in s["notes"])
    assert "contact_frequency" not in s  # inter-filament contact off: the sensor is off, not reported
    assert "slipped_length" not in s and "total_contact_area" not in s and "contact_area" in s
    assert r.summary["mean_normal_force"] == s["mean_normal_force"]
    # a window too short even at one sample per step is refused
    with pytest.raises(UserError, match="fewer than the 20 wrench samples"):
        window_sample_rate(1e4, 10 * 1e-8, 1e-8)


def test_non_finite_summary_values_are_listed_with_a_reason(tmp_path):
    from brush_sim.commands.run import summary_json

    out = summary_json({"a": float("nan"), "b": {"c": float("inf")}, "undefined": {"a": "no samples"}})
    assert out["a"] is None and out["b"]["c"] is None
    assert out["undefined"] == {"a": "no samples", "b.c": "non-finite value (inf)"}


def test_twin_runs_the_guard_every_chunk_and_reports_it():
    from brush_sim.scene import load_scene
    from brush_sim.twin import Twin

    twin = Twin(load_scene("seed1_round_brush", overrides=SMALL), chunk_s=1e-4, keep_going=True)
    twin.advance(3e-4)
    h = twin.health
    assert h["status"] == "ok" and h["checks"] == 3 and h["keep_going"] is True
    assert h["bounds"]["speed"] > 0 and h["maxima"]["speed"] < h["bounds"]["speed"]


def test_health_kernel_compiles_for_cuda(tmp_path_factory):
    """NVRTC -> PTX for sm_90 (H100/H200), as tests/brush_sim/dem/test_contact_cuda_compile.py does for
    the contact kernels: a construct valid only on CPU fails here, not first on the GPU machine."""
    import os

    import warp as wp
    from warp._src import context as warp_context

    from brush_sim.dem import kernels_health

    wp.init()
    runtime = warp_context.runtime
    if runtime.toolkit_version is None or 90 not in runtime.nvrtc_supported_archs:  # pragma: no cover
        pytest.skip("this Warp build has no NVRTC for sm_90")
    out_dir = os.path.join(wp.config.kernel_cache_dir or str(tmp_path_factory.mktemp("aot")), "aot_sm90")
    paths = wp.compile_aot_module(kernels_health, device=None, arch=90, module_dir=out_dir, use_ptx=True)
    assert paths and all(os.path.getsize(p) > 0 for p in paths)


def test_free_rotation_at_100_m_s_is_in_bounds():
    """Centrifugal stretching at 100 m/s is no energy 'beyond the work put in': the guard uses the energy
    of the rotating hub frame (with the centrifugal potential), which free rotation conserves or damps."""
    from brush_sim.process import hold

    sim = _sim("process.brushing_velocity=100", program=hold(position=(0, -0.09, 0), spindle_speed=100 / 0.075,
                                                            surface_normal=(0, 1, 0), orientation_xyzw=(0, 0, 0, 1),
                                                            tip_envelope=0.075), keep_going=True)
    sim.advance(sim.steps_for(5e-4))
    h = sim.health
    assert h["status"] == "ok", h["violations"]
    r = sim.guard.reduce()
    assert r["elastic"] > 10 * h["bounds"]["energy_margin"]  # the filaments did stretch
    assert r["energy"] <= h["maxima"]["energy_allowed"]


def test_a_full_touch_list_is_reported_with_what_the_pair_list_needs():
    """The pair list's touch list (one force thread per touching pair) made to hold 2 pairs: the cup
    brush with its tufts pinned, pressed at seed 2's 1 mm, has more element pairs touching at once;
    the guard counts the contacts without room and says what they were (no force) and what to
    change; it no longer points at the slot table's model.contact_slots."""
    import warp as wp

    sim = _sim("process.start_gap=0", "process.feed_rate=0.2", "process.infeed=0.001", "model.initial_overlaps=pin",
               scene="seed2_cup_brush", keep_going=True)
    fc = sim.filament_contacts
    assert fc.pinned > 2
    fc.touch_pair = wp.zeros(2, dtype=wp.int32, device=fc.device)  # before the first step: graphs capture it
    sim.driver.set_keyframes(sim.program.times, sim.program.positions)
    for _ in range(4):
        sim.advance(sim.steps_for(2.5e-5))
    assert sim.sensors.counters()["slot_overflow"] > 0
    lines = sim.health["warnings"] + sim.health["violations"]
    hit = [line for line in lines if "touch list (2 pairs" in line]
    assert hit and "no force" in hit[0] and "contact_slots" not in " ".join(lines)
