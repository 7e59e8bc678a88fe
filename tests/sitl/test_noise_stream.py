"""The noise blocks' compiled refills draw numpy's own standard normals, bit for bit: a block's rows
after any sequence of refills of any lengths are the Generator's `standard_normal` stream for the
seed, the generator handed back (`NoiseBlock.rng`) stands where numpy's would, draws made from the
shared generator before the block takes its stream over come first, and the World's one-call
refill of all its blocks equals each block refilled alone."""

from __future__ import annotations

import numpy as np
import pytest

from sitl.environment.noise import CURSOR, PCG_WORDS, NoiseBlock, lcg128
from sitl.world import SYNC_TICKS, World, run_ticks


def _bits(a) -> np.ndarray:
    return np.ascontiguousarray(a).view(np.uint64)


def _stream(seed, n) -> np.ndarray:
    return np.random.default_rng(seed).standard_normal(n)


def _consume(block, state, used, seen):
    """The model's side: read the next `used` rows in order, advance the cursor."""
    start = int(state[CURSOR])
    seen.append(block.noise[start : start + used].copy())
    state[CURSOR] = start + used


@pytest.mark.parametrize("cols", [1, 3, 12])
def test_refills_of_every_length_give_numpys_stream(cols):
    rows = 37
    block, state = NoiseBlock(np.random.default_rng(5), rows, cols), np.zeros(1)
    seen = []
    lengths = list(range(rows + 1)) + [1, rows, 2, rows - 1, 5]  # every length from none to the whole block
    for used in lengths:
        _consume(block, state, used, seen)
        block.refill(state)
        assert state[CURSOR] == 0.0
    _consume(block, state, rows, seen)  # what the last refill left
    got = np.concatenate(seen).ravel()
    assert got.size == (sum(lengths) + rows) * cols
    assert np.array_equal(_bits(got), _bits(_stream(5, got.size)))
    # the generator the block hands back stands where numpy's does after those draws
    ref = np.random.default_rng(5)
    ref.standard_normal(got.size)
    assert block.rng.bit_generator.state == ref.bit_generator.state
    assert np.array_equal(_bits(block.rng.standard_normal(50)), _bits(ref.standard_normal(50)))


def test_five_hundred_thousand_normals_equal_numpys():
    """A long stream, so the tail (idx 0, ~1 in 4000) and the wedges (~1 in 100) come up often."""
    block, state = NoiseBlock(np.random.default_rng(np.random.SeedSequence(11).spawn(3)[2]), 50_000, 2), np.zeros(1)
    first = block.noise.copy()
    for _ in range(4):
        state[CURSOR] = block.rows
        block.refill(state)
    ref = np.random.default_rng(np.random.SeedSequence(11).spawn(3)[2])
    assert np.array_equal(_bits(first), _bits(ref.standard_normal((50_000, 2))))
    for _ in range(3):
        ref.standard_normal((50_000, 2))
    assert np.array_equal(_bits(block.noise), _bits(ref.standard_normal((50_000, 2))))


def test_draws_from_the_shared_generator_before_the_hand_over_come_first():
    rng = np.random.default_rng(3)
    block, state = NoiseBlock(rng, 8, 2), np.zeros(1)
    extra = rng.standard_normal(3)  # as the fan and the wind draw their initial state after their block
    state[CURSOR] = 8
    block.refill(state)
    ref = _stream(3, 16 + 3 + 16)
    assert np.array_equal(_bits(extra), _bits(ref[16:19]))
    assert np.array_equal(_bits(block.noise.ravel()), _bits(ref[19:]))
    # from the hand-over on the block owns the stream: a draw from the old generator does not move it
    rng.standard_normal(100)
    state[CURSOR] = 8
    block.refill(state)
    ref2 = np.random.default_rng(3)
    ref2.standard_normal(16 + 3 + 16)
    assert np.array_equal(_bits(block.noise.ravel()), _bits(ref2.standard_normal(16)))


def test_lcg_step_is_pcg64s():
    rng = np.random.default_rng(9)
    s = rng.bit_generator.state["state"]
    m = (1 << 64) - 1
    hi, lo = lcg128(np.uint64(s["state"] >> 64), np.uint64(s["state"] & m), np.uint64(s["inc"] >> 64), np.uint64(s["inc"] & m))
    rng.bit_generator.advance(1)
    assert ((int(hi) << 64) | int(lo)) == rng.bit_generator.state["state"]["state"]


def test_overrun_raises_and_changes_nothing():
    block, state = NoiseBlock(np.random.default_rng(1), 4, 2), np.zeros(1)
    before = block.noise.copy()
    state[CURSOR] = 5
    with pytest.raises(RuntimeError, match="overrun"):
        block.refill(state)
    assert np.array_equal(block.noise, before) and state[CURSOR] == 5
    with pytest.raises(ValueError, match="PCG64"):
        NoiseBlock(np.random.Generator(np.random.MT19937(1)), 4, 2)


def test_world_refills_all_blocks_in_one_call_as_each_alone():
    """World.sync's compiled refill of its nine blocks against each block's own Python refill from
    the same state, over syncs of several lengths (blocks refilled at different syncs)."""
    w = World("quad", seed=4)
    w.set_fan_throttle(60.0)
    w.set_wind(3.0, 40.0, 0.5)  # the wind's block in use too
    throttle = np.full(4, 0.5)
    refills = {}
    for n in (SYNC_TICKS, 137, 1, SYNC_TICKS, 410, SYNC_TICKS, SYNC_TICKS):  # 2048 ticks at the 6th: half of 4096
        run_ticks(w.kernel, throttle, w.t_us, n, w._loadcell)
        twins = []
        for block, state in w._noise:
            twin = NoiseBlock(np.random.default_rng(0), block.rows, block.noise.shape[1])
            twin.noise[:] = block.noise
            twin.use_stream(np.zeros((1, PCG_WORDS), dtype=np.uint64), 0)
            twin._pcg[0] = block._pcg[block._slot]
            twins.append((twin, state.copy(), 2 * state[CURSOR] >= block.rows))
        w.sync()
        for (block, state), (twin, tstate, due) in zip(w._noise, twins):
            if due:
                twin.refill(tstate)
            assert np.array_equal(_bits(block.noise), _bits(twin.noise)) and state[CURSOR] == tstate[CURSOR]
            assert block.rng.bit_generator.state == twin.rng.bit_generator.state
            refills[id(block)] = refills.get(id(block), 0) + bool(due)
    assert len(refills) == 9 and all(refills.values())  # every block was refilled, at its own syncs
