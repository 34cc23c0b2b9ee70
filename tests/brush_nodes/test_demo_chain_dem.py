"""The demo chain with the real DEM twin (brush_sim.twin.Twin), on a tiny scanned patch.

tests/brush_nodes/test_demo_chain.py checks the wiring with a stand-in twin of known force law;
this runs the same chain with the real twin (about 15 s on 2 CPU cores, warm kernel caches): the
detected clamps become the DEM tool, the program is simulated to its end, and the recorded
forces obey the contact law's Coulomb limit.
"""

from __future__ import annotations

import math

import pytest

pytestmark = pytest.mark.ros


def test_demo_chain_with_the_dem_twin(tmp_path):
    from brush_nodes.demo import DemoConfig, demo_scene_overrides, demo_timing, run_demo
    from brush_sim.materials import friction_coefficient
    from brush_sim.scene import load_scene

    cfg = DemoConfig(out=tmp_path / "demo", patch_arc=0.003, elements_per_filament=4,
                     record=False, timeout=300.0, wall_phase=False)  # the DEM chain only
    s = run_demo(cfg)
    tm = demo_timing(cfg)
    # the tool is the detected clamp pattern, each filament with the requested elements
    assert s["clamps_found"] > 10 and s["filaments"] == s["clamps_found"]
    assert s["elements"] == 4 * s["filaments"]
    # simulated to the retract time (the twin advances in whole chunks of cfg.chunk)
    assert tm["retract"] <= s["sim_time_s"] <= tm["retract"] + cfg.chunk + 1e-9
    n = int(tm["retract"] * cfg.wrench_sample_rate) + 1
    assert 0.8 * n <= s["wrench_samples"] <= n
    # the plate is pressed (a_e = 1 mm into the tips) and the filaments slide on it: F_n > 0, and
    # every contact obeys |F_t| <= mu F_n with one plate normal, so the summed forces do too
    # (float32 sums: 1e-4 relative)
    scene = load_scene("seed1_round_brush", overrides=demo_scene_overrides(cfg))
    mu = scene.model.friction_workpiece
    if mu is None:
        mu = friction_coefficient(scene.tool.material, scene.workpiece.material)
    assert s["F_n_mu_N"] > 0.0 and math.isfinite(s["F_t_mu_N"])
    assert abs(s["F_t_mu_N"]) <= mu * s["F_n_mu_N"] * (1 + 1e-4)
    assert s["contact_area_m2"] > 0.0 and s["rejected_inputs"] == 0
