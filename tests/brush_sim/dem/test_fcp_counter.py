"""brush_sim.bench.fcp.OnsetCounter: element-pair and filament-pair onsets under the time rule, on
a scripted sequence of touching pairs (no engine: the counter's own logic)."""

import numpy as np

from brush_sim.bench.fcp import OnsetCounter


class _Arr:
    def __init__(self, a):
        self.a = np.asarray(a)
        self.shape = self.a.shape

    def numpy(self):
        return self.a


class _Contacts:
    """Pair list (i, j) of 3 pairs: elements 0-2 and 1-3 join filaments 0 and 1; 4-5 is within filament 2."""

    def __init__(self):
        self.live = {"i": _Arr([0, 1, 4]), "j": _Arr([2, 3, 5])}
        self.touch_pair = _Arr(np.zeros(8, np.int32))
        self.touch_count = _Arr(np.zeros(1, np.int32))

    def steps_apart(self, dt):
        return 3

    def touching(self):  # as brush_sim.dem.contacts.FilamentContacts.touching
        return self.touch_pair.a[:self.touch_count.a[0]]

    def set(self, pairs):
        self.touch_count.a[0] = len(pairs)
        self.touch_pair.a[:len(pairs)] = pairs


class _Sim:
    dt = 1.0

    def __init__(self):
        class M:
            element_filament = _Arr([0, 0, 1, 1, 2, 2])

        class S:
            class arrays:
                window_on = _Arr([1])

        self.model, self.sensors = M, S


def test_two_element_pairs_of_one_filament_pair_are_one_collision_and_a_short_gap_is_none():
    sim, fc = _Sim(), _Contacts()
    c = OnsetCounter(sim, fc)
    script = [[0, 1], [0, 1], [0], [], [], [0, 2], [], [], [], [], [1]]  # steps 1..11
    for pairs in script:
        fc.set(pairs)
        c(None, None)
    # element pair 0: steps 1, 2, 3, then 6 (3 apart: not > tau) -> 1 onset;
    # pair 1: step 1, 2, then 11 (9 apart) -> 2 onsets; pair 2 (self-contact) at 6 -> 1 onset
    assert c.counts["element_pairs"] == 4
    # filaments (0, 1): touched at 1, 2, 3, 6 (3 apart), then 11 (5 apart) -> 2; self-contact is not a filament pair
    assert c.counts["filament_pairs"] == 2 and c.counts["filament_first"] == 1
    assert c.counts["window_steps"] == len(script)


def test_nothing_counts_outside_the_window():
    sim, fc = _Sim(), _Contacts()
    sim.sensors.arrays.window_on = _Arr([0])
    c = OnsetCounter(sim, fc)
    fc.set([0, 1])
    c(None, None)
    assert c.counts == {"element_pairs": 0, "filament_pairs": 0, "filament_first": 0, "window_steps": 0}
    sim.sensors.arrays.window_on.a[0] = 1
    c(None, None)  # still touching: not an onset (the touch before the window is remembered)
    assert c.counts["element_pairs"] == 0 and c.counts["filament_pairs"] == 0


def test_sensor_f_cp_is_the_host_count_of_filament_pair_collisions():
    """The engine's f_cp (kernels_fpairs, in the pair force kernel) against the host counter of
    brush_sim.bench.fcp reading the touching pairs after every substep: the same rule, so the same
    count; and fewer filament-pair collisions than element-pair onsets."""
    from brush_sim.bench.fcp import measure
    from brush_sim.scene import load_scene

    scene = load_scene("seed1_round_brush", overrides=[
        "tool.filament_count=1200", "model.elements_per_filament=4", "model.contact_stiffness_factor=0.1",
        "process.brushing_velocity=30", "process.infeed=0.001"])
    row = measure(scene, sector_deg=60)
    assert row["fcp_filament_pairs"] > 0
    assert row["sensor_fcp"] == row["fcp_filament_pairs"]
    assert row["rules"]["filament_pairs"] == row["sensor_fcp"]
    assert row["rules"]["element_pairs"] > row["sensor_fcp"]
