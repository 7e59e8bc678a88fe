"""Pre-drawn noise blocks: the only randomness the compiled world code sees.

Every noisy model owns one `numpy.random.Generator` and a `NoiseBlock` of standard-normal rows
(one row per tick or per sample). By convention `state[0]` of the model's state array counts the
rows its compiled code has consumed since the last refill; `take_row` hands out the next row.
`NoiseBlock.refill` replaces exactly the consumed rows, drawn in order, so the stream of rows a
model sees depends only on the seed, never on how often the World refills (bit-identical traces
for a seed whatever the frame length). Uniform variates, where a model needs one, are made from a
normal column with the normal CDF, so every column stays one sequential normal stream.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from sitl.borrowed import NO_NRT

CURSOR = 0  # state[CURSOR]: rows consumed since the last refill (a float64 holding an integer)


@njit(cache=True, error_model="numpy", **NO_NRT)
def take_row(state, noise):
    """Index of the next unused noise row; advances the cursor in `state` (in place).

    The index wraps so that compiled code never reads out of bounds; `NoiseBlock.refill` raises if
    more rows were consumed than the block holds, so a reused row is always reported.
    """
    i = int(state[CURSOR])
    state[CURSOR] = i + 1
    return i % noise.shape[0]


@njit(cache=True, error_model="numpy")
def normal_to_uniform(z):
    """Map a standard-normal variate to a uniform one on (0, 1) (the normal CDF)."""
    return 0.5 * (1.0 + math.erf(z / math.sqrt(2.0)))


class NoiseBlock:
    """A block of `rows` x `cols` standard normals drawn from `rng`, refilled as it is consumed."""

    def __init__(self, rng: np.random.Generator, rows: int, cols: int):
        if rows < 1 or cols < 1:
            raise ValueError(f"noise block needs rows >= 1 and cols >= 1, got {rows} x {cols}")
        self.rng = rng
        self.noise = rng.standard_normal((rows, cols))

    @property
    def rows(self) -> int:
        return self.noise.shape[0]

    def refill(self, state: np.ndarray) -> None:
        """Shift the unused rows to the front, draw the consumed ones anew, reset the cursor."""
        used = int(state[CURSOR])
        if used > self.rows:
            raise RuntimeError(
                f"noise block overrun: {used} rows consumed from a block of {self.rows}; "
                "refill more often (see the model's capacity)"
            )
        if used:
            self.noise[: self.rows - used] = self.noise[used:]  # (numpy copies overlapping memory as if buffered)
            self.rng.standard_normal(out=self.noise[self.rows - used :])  # the same draws, in place
        state[CURSOR] = 0.0
