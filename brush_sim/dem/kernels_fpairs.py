"""Filament-pair collisions: f_cp as seed 1 counts it (docs/contacts.md, "Contact frequency").

Seed 1 gives f_cp as inter-particle collisions per second (Rocky): a flexible fibre is one
particle there, so a collision is two *filaments* meeting, however many of their elements touch.
Counted per element pair, one filament-filament collision is 15-17 onsets on the seed-1 tool
(docs/benchmarks.md, "f_cp per element pair and per filament pair").

The table: open addressing on the device, keyed by ``lo * F + hi`` (the two filament indices,
``F`` the filament count, so ``F * F`` must stay below 2^31), with the step of the pair's last
touch beside each key. A touching element pair of two different filaments calls
`filament_pair_onset` once per step; the first of them in a step swaps the step in with
``atomic_max`` and sees the previous touch, the others of the same step see this step. A collision
starts when the two filaments had no touching element pair for more than ``steps_apart`` steps
(or never). A full table (no free slot within `MAX_PROBES`) returns -1: the caller counts it
(the host sizes the table so this does not happen; the count says if it did).
"""

import warp as wp

__all__ = ["EMPTY_KEY", "NEVER_TOUCHED", "MAX_PROBES", "filament_pair_onset", "mark_touching_kernel", "table_size"]

EMPTY_KEY = wp.constant(-1)
NEVER_TOUCHED = wp.constant(-1000000000)  #: last-touch step of a new pair (far before any step)
MAX_PROBES = wp.constant(64)


def table_size(filament_count: int, *, per_filament: int = 32) -> int:
    """Slots for ``per_filament`` distinct partners per filament at a load of at most 1/2: a power
    of two (the probe wraps with a mask)."""
    want = max(64, 2 * per_filament * int(filament_count))
    return 1 << (want - 1).bit_length()


@wp.func
def _hash(key: int, mask: int) -> int:
    # integer mixing with the multiplier 0x45d9f3b (it fits an int32 literal, which Warp's code
    # generator needs: a larger literal is written as a narrowing int32 constant)
    h = wp.uint32(key)
    h = ((h >> wp.uint32(16)) ^ h) * wp.uint32(73244475)
    h = ((h >> wp.uint32(16)) ^ h) * wp.uint32(73244475)
    h = (h >> wp.uint32(16)) ^ h
    return int(h & wp.uint32(mask))


@wp.func
def filament_pair_onset(keys: wp.array(dtype=wp.int32), last: wp.array(dtype=wp.int32), fa: int, fb: int,
                        filament_count: int, now: int, steps_apart: int) -> int:
    """1 if this touch of filaments ``fa`` != ``fb`` at step ``now`` starts a collision, 0 if it
    continues one, -1 if the table has no room for the pair."""
    lo = wp.min(fa, fb)
    hi = wp.max(fa, fb)
    key = lo * filament_count + hi
    mask = keys.shape[0] - 1
    h = _hash(key, mask)
    slot = int(-1)
    for _probe in range(MAX_PROBES):
        old = wp.atomic_cas(keys, h, EMPTY_KEY, key)
        if old == EMPTY_KEY or old == key:
            slot = h
            break
        h = (h + 1) & mask
    if slot < 0:
        return -1
    prev = wp.atomic_max(last, slot, now)
    if prev < now and now - prev > steps_apart:
        return 1
    return 0


@wp.kernel
def mark_touching_kernel(pair_i: wp.array(dtype=wp.int32), pair_j: wp.array(dtype=wp.int32),
                         element_filament: wp.array(dtype=wp.int32), keys: wp.array(dtype=wp.int32),
                         last: wp.array(dtype=wp.int32), filament_count: int, now: int):
    """Enter the filament pairs of element pairs ``(pair_i[p], pair_j[p])`` as touching at step
    ``now`` (the pinned initial overlaps: in contact from t = 0, so no collision on their next push)."""
    p = wp.tid()
    fa = element_filament[pair_i[p]]
    fb = element_filament[pair_j[p]]
    if fa != fb:
        filament_pair_onset(keys, last, fa, fb, filament_count, now, 0)
