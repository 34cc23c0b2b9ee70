"""brush_sim.twin facade: live targets in sim time, wrench chunks, maps, refusals, rebuild."""

from __future__ import annotations

import numpy as np
import pytest


def test_twin_follows_a_target_into_contact_and_reports():
    from brush_sim.errors import UserError
    from brush_sim.scene import load_scene
    from brush_sim.twin import Twin

    scene = load_scene("seed1_round_brush", overrides=[
        "tool.filament_count=200", "model.elements_per_filament=4", "model.contact_stiffness_factor=0.1",
        "process.brushing_velocity=30", "effects.inter_filament_contact=off", "model.node_pitch=0.0005",
        "outputs.wrench_sample_rate=20000"])
    twin = Twin(scene)
    assert twin.time_step > 0 and twin.sim_time == 0.0
    chunk = twin.advance(2e-4)
    assert twin.sim_time == pytest.approx(2e-4, rel=0.01)
    period = twin.simulation.sensors.steps_per_sample * twin.time_step  # 1/20 kHz, rounded to whole steps
    assert len(chunk.times) == int(twin.sim_time / period) and np.all(chunk.force == 0)  # 0.5 mm gap
    # the hub is at 50 mm: a plate 50.2 mm from the axis would cut into it
    with pytest.raises(UserError, match="cut into the brush body"):
        twin.set_workpiece_target((0.0, -0.0502, 0.0))
    twin.set_workpiece_target((0.0, -(0.075 - 0.001), 0.0))  # 1 mm infeed
    twin.advance(3e-3)
    chunk = twin.advance(5e-4)
    assert -chunk.force[:, 1].mean() > 0.1  # the plate is pushed down by the filaments [N]
    m = twin.metrics()
    assert m["mean_normal_force"] > 0.1 and m["contact_area"] > 0 and m["effects"]["inter_filament_contact"] is False
    fmap, pitch, origin = twin.contact_map(reset=True)
    assert pitch == 0.0005 and fmap.sum() > 0
    assert twin.contact_frequency_map() is None  # no inter-filament contact: nothing counted
    lines = twin.filament_centerlines()
    assert lines.shape == (200, 5, 3)
    r_root = np.linalg.norm(lines[:, 0, :2], axis=1)
    assert np.abs(r_root - scene.tool.hub_radius).max() < 1e-4, np.abs(r_root - scene.tool.hub_radius).max()
    # a new pattern: 10 radial filaments; time and pose carry over
    t = twin.sim_time
    th = np.linspace(0, 2 * np.pi, 10, endpoint=False)
    dirs = np.column_stack([np.cos(th), np.sin(th), np.zeros(10)])
    twin.rebuild((dirs * scene.tool.hub_radius, dirs))
    assert twin.sim_time == pytest.approx(t) and twin.filament_centerlines().shape == (10, 5, 3)
