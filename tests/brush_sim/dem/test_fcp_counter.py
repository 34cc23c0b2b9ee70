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
