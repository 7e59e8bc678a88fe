"""World.sync's compiled refill (sitl.world.refill_noise) refills every noise block through one
specialisation of _refill_if_due and refill_rows: numba types a bare integer literal argument as
its value, and the block's slot given as one compiled them once per slot (9 blocks: 9 of each, ~17 s
of a cold first run's CPU). Run in a child with a cold cache of its own (NUMBA_CACHE_DIR), on a
kernel of small blocks, each half used."""

from __future__ import annotations

_PROBE = """
import numpy as np
from sitl.environment.noise import refill_rows
from sitl.world import KERNEL_FIELDS, _refill_if_due, make_kernel, refill_noise

ROWS, COLS = 4, 2
arrays = {name: np.zeros((ROWS,) * ndim if ndim != 2 else (ROWS, COLS), dtype) for name, dtype, ndim in KERNEL_FIELDS}
blocks = [("vrs_noise", "vrs_state")] + [(p + "_n", p + "_s") for p in ("fan", "wind", "lc", "imu", "moc", "pow", "gyr", "esc")]
for noise, state in blocks:
    arrays[state][0] = ROWS // 2  # half of the block's rows used: due for a refill
pcg = np.zeros((len(blocks), 4), np.uint64)
for i in range(len(blocks)):  # a real PCG64 state per block (an all-zero one never leaves the ziggurat's tail)
    st = np.random.default_rng(i).bit_generator.state["state"]
    pcg[i] = (st["state"] >> 64, st["state"] & (2**64 - 1), st["inc"] >> 64, st["inc"] & (2**64 - 1))
k = make_kernel(**arrays)
print(refill_noise(k, pcg))
print(sum(int(arrays[s][0]) for _, s in blocks), sum(int(np.count_nonzero(arrays[n])) for n, _ in blocks))
print(len(_refill_if_due.signatures), len(refill_rows.signatures))
"""


def test_the_nine_blocks_refill_through_one_specialisation(run_cold):
    bad, counts, specialisations = run_cold(_PROBE, timeout=300)
    assert bad == "-1"  # no block overran
    # every cursor back to 0, and in each block the 2 used rows of 2 columns drawn anew (9 x 4 normals)
    assert counts.split() == ["0", "36"]
    assert specialisations.split() == ["1", "1"]
