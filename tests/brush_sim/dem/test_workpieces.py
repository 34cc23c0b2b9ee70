"""Workpieces: plane = height field = mesh, no force spike across mesh edges, hub-cutting refused."""

from __future__ import annotations

import numpy as np
import pytest

from tests.brush_sim.dem._contact_harness import Bodies, sensors, settings

R, H = 0.55e-3, 1.25e-3


def _force(workpiece, x, direction, v=(0.0, 0.0, 0.0)):
    from brush_sim.dem.contacts import WorkpieceContacts

    b = Bodies(x=[x], directions=[direction], radius=R, half_length=H)
    sens = sensors()
    sens.pose = workpiece.pose
    ev = WorkpieceContacts(b.model, settings(friction=False), workpiece, sens)
    b.set(v=[v])
    f = b.forces([ev], 1e-8)
    return f[0], b.state.t.numpy()[0].astype(float)


def _three_plates():
    from brush_sim.dem.workpieces import Workpiece, heightfield_mesh, plate_mesh

    size = (0.02, 0.02)
    plane = Workpiece(kind="plate", size=size, thickness=0.005)
    h = np.zeros((41, 41))
    hf = Workpiece(kind="heightfield", size=size, thickness=0.005,
                   mesh=heightfield_mesh(h, pitch=0.0005, origin=(-0.01, -0.01)))
    mesh = Workpiece(kind="mesh", size=size, thickness=0.005, mesh=plate_mesh(size, cells=(3, 3)))
    return plane, hf, mesh


def test_plane_heightfield_and_mesh_give_the_same_force():
    """One tilted and one flat element on the same flat plate in three representations (1 %)."""
    plane, hf, mesh = _three_plates()
    tilt = np.array([0.3, -1.0, 0.2])
    cases = [((0.0012, R - 3e-6 + H / np.linalg.norm(tilt), 0.0007), tilt),  # tilted: one end touches
             ((-0.0031, R - 2e-6, 0.0023), (1.0, 0.0, 0.4))]                 # flat: line contact
    k = settings().k_workpiece
    for (x, d), delta in zip(cases, (3e-6, 2e-6)):
        f_ref, t_ref = _force(plane, x, d)
        assert f_ref[1] == pytest.approx(k * delta, rel=1e-3)  # the plane itself is right
        for wpc in (hf, mesh):
            f, t = _force(wpc, x, d)
            assert np.linalg.norm(f - f_ref) <= 0.01 * np.linalg.norm(f_ref)
            # torque: 1 % of force x half length (the flat case has ~0 torque up to float32 noise)
            assert np.linalg.norm(t - t_ref) <= 0.01 * np.linalg.norm(f_ref) * H


def test_sliding_across_mesh_edges_gives_no_force_spike():
    """An element at fixed overlap crossing the shared edges (and a vertex) of a triangulated
    plate: the force stays at K_L * delta everywhere (no double counting at edges/vertices)."""
    from brush_sim.dem.workpieces import Workpiece, plate_mesh

    mesh = Workpiece(kind="mesh", size=(0.02, 0.02), thickness=0.005, mesh=plate_mesh((0.02, 0.02), cells=(4, 4)))
    delta = 2e-6
    k = settings().k_workpiece
    forces = []
    # cells are 5 mm; edges at x = -5, 0, 5 mm; the path passes the vertex (0, 0) and the diagonals
    for xs in np.linspace(-0.006, 0.006, 61):
        for direction in ((0.0, -1.0, 0.0), (1.0, 0.0, 0.0)):
            height = R + H - delta if direction[1] else R - delta
            f, _ = _force(mesh, (xs, height, 0.0), direction)
            forces.append(f[1])
    forces = np.array(forces)
    assert forces == pytest.approx(k * delta, rel=1e-3)


def test_heightfield_groove_removes_contact_over_it():
    from brush_sim.dem.workpieces import Workpiece, heightfield_from_features, heightfield_mesh
    from brush_sim.scene import Feature

    size = (0.02, 0.02)
    h = heightfield_from_features(size, 0.0005, [Feature(kind="groove", center=(0.0, 0.0), width=0.004, depth=0.001)])
    assert h.min() == pytest.approx(-0.001) and h.max() == 0.0
    hf = Workpiece(kind="heightfield", size=size, thickness=0.005, mesh=heightfield_mesh(h, pitch=0.0005, origin=(-0.01, -0.01)))
    f_over, _ = _force(hf, (0.0, R + H - 2e-6, 0.0), (0.0, -1.0, 0.0))  # over the groove (z = 0)
    f_beside, _ = _force(hf, (0.0, R + H - 2e-6, 0.006), (0.0, -1.0, 0.0))
    assert np.linalg.norm(f_over) == 0.0
    assert f_beside[1] == pytest.approx(settings().k_workpiece * 2e-6, rel=1e-3)


def test_hub_clearance_geometry():
    from brush_sim.dem.workpieces import hub_clearance

    # plate below the tool (identity orientation): clearance = surface distance - hub radius
    assert hub_clearance(position=(0, -0.07, 0), orientation_xyzw=(0, 0, 0, 1), hub_radius=0.05,
                         width=0.02) == pytest.approx(0.02)
    assert hub_clearance(position=(0, -0.049, 0), orientation_xyzw=(0, 0, 0, 1), hub_radius=0.05,
                         width=0.02) < 0


def test_workpiece_command_that_would_cut_into_the_hub_is_refused():
    from brush_sim.dem.run import Simulation
    from brush_sim.errors import UserError
    from brush_sim.scene import load_scene

    scene = load_scene("seed1_round_brush", overrides=[
        "tool.filament_count=12", "tool.pattern.model=square", "model.elements_per_filament=2",
        "effects.inter_filament_contact=off", "outputs.force_map=false", "outputs.contact_frequency=false"])
    sim = Simulation(scene)
    r_h = scene.tool.hub_radius
    sim.driver.set_keyframes([0.0, 0.01], [(0, -0.070, 0), (0, -0.060, 0)])  # fine: 10 mm from the hub
    with pytest.raises(UserError, match="cut into the brush body"):
        sim.driver.set_keyframes([0.0, 0.01], [(0, -0.070, 0), (0, -(r_h + 0.0002), 0)])
