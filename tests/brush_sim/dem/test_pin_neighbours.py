"""Pinning the initial overlaps searches neighbours in the hub frame, not all pairs at the origin
(the slot-table path, which searches on the device; the pair list builds its first list on the
host: tests/brush_sim/dem/test_pair_list.py)."""

import numpy as np


def test_pin_builds_the_neighbour_grid_from_the_hub_frame_centres():
    from brush_sim.dem.contacts import SlotFilamentContacts
    from brush_sim.dem.run import Simulation, sector_plan
    from brush_sim.scene import load_scene

    class SlotSimulation(Simulation):
        def _filament_contacts(self, cls):
            return super()._filament_contacts(SlotFilamentContacts)

    scene = load_scene("seed1_round_brush", overrides=["model.elements_per_filament=4"])
    sim = SlotSimulation(scene, device="cpu", sector=sector_plan(scene, 40).sector)
    fc = next(ev for ev in sim.evaluators if isinstance(ev, SlotFilamentContacts))
    # hub angle 0 at t = 0: the hub frame is the tool frame, so the grid's points are the element centres
    assert np.allclose(fc.centers_hub.numpy(), sim.state.x.numpy(), atol=1e-7)
    assert sim.pinned["pinned_pairs"] > 0 and sim.pinned["unpinned_pairs"] == 0
    counts = fc.nbr_count.numpy()
    assert counts.max() < 0.2 * sim.model.element_count  # candidates from nearby cells, not every element
