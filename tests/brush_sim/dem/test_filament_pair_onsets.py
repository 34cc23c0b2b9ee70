"""brush_sim.dem.kernels_fpairs: the device table of filament-pair collisions against the same
scripted touches as the host counter of brush_sim.bench.fcp (tests/brush_sim/dem/test_fcp_counter.py)."""

import numpy as np
import warp as wp

from brush_sim.dem.kernels_fpairs import EMPTY_KEY, NEVER_TOUCHED, filament_pair_onset, table_size


@wp.kernel
def _touch(fa: wp.array(dtype=wp.int32), fb: wp.array(dtype=wp.int32), keys: wp.array(dtype=wp.int32),
           last: wp.array(dtype=wp.int32), filaments: int, now: int, steps_apart: int, out: wp.array(dtype=wp.int32)):
    k = wp.tid()
    out[k] = filament_pair_onset(keys, last, fa[k], fb[k], filaments, now, steps_apart)


def _table(size):
    return (wp.full(size, EMPTY_KEY, dtype=wp.int32, device="cpu"),
            wp.full(size, NEVER_TOUCHED, dtype=wp.int32, device="cpu"))


def _step(keys, last, pairs, now, steps_apart=3, filaments=10):
    fa = wp.array(np.array([p[0] for p in pairs] or [0], np.int32), dtype=wp.int32, device="cpu")
    fb = wp.array(np.array([p[1] for p in pairs] or [0], np.int32), dtype=wp.int32, device="cpu")
    out = wp.zeros(max(len(pairs), 1), dtype=wp.int32, device="cpu")
    if pairs:
        wp.launch(_touch, dim=len(pairs), inputs=[fa, fb, keys, last, filaments, now, steps_apart, out], device="cpu")
    return out.numpy()[:len(pairs)]


def test_element_pairs_of_one_filament_pair_in_a_step_are_one_collision_and_a_short_gap_none():
    keys, last = _table(64)
    onsets = 0
    # filaments (0, 1) touch by two element pairs at steps 1-2, by one at 3 and 6 (3 apart: same
    # collision), then at 11 (5 apart: a new one); (1, 0) is the same pair as (0, 1)
    script = {1: [(0, 1), (1, 0)], 2: [(0, 1), (0, 1)], 3: [(1, 0)], 6: [(0, 1)], 11: [(0, 1), (1, 0)]}
    for now, pairs in script.items():
        out = _step(keys, last, pairs, now)
        assert set(out.tolist()) <= {0, 1}
        onsets += int(out.sum())
    assert onsets == 2
    assert int((keys.numpy() != -1).sum()) == 1  # one filament pair, one slot


def test_distinct_pairs_get_their_own_slots_and_a_full_table_says_so():
    keys, last = _table(64)
    out = _step(keys, last, [(a, b) for a in range(4) for b in range(a + 1, 5)], now=1)
    assert out.tolist() == [1] * 10 and int((keys.numpy() != -1).sum()) == 10
    keys, last = _table(4)  # four slots: the fifth pair finds none
    out = _step(keys, last, [(0, b) for b in range(1, 6)], now=1)
    assert sorted(out.tolist()) == [-1, 1, 1, 1, 1]


def test_table_size_is_a_power_of_two_at_load_below_half():
    for f in (1, 36, 1000, 4094):
        n = table_size(f)
        assert n & (n - 1) == 0 and n >= 2 * 32 * f
