"""Pre-drawn noise blocks: the only randomness the compiled world code sees.

Every noisy model owns one `numpy.random.Generator` and a `NoiseBlock` of standard-normal rows
(one row per tick or per sample). By convention `state[0]` of the model's state array counts the
rows its compiled code has consumed since the last refill; `take_row` hands out the next row.
`NoiseBlock.refill` replaces exactly the consumed rows, drawn in order, so the stream of rows a
model sees depends only on the seed, never on how often the World refills (bit-identical traces
for a seed whatever the frame length). Uniform variates, where a model needs one, are made from a
normal column with the normal CDF, so every column stays one sequential normal stream.

The refills draw in compiled code (`refill_rows`; the World refills all its blocks in one call):
numpy's own `Generator.standard_normal`, bit for bit, with the generator's PCG64 state held as four
uint64 words that the block advances itself, from the block's first refill (or the World's
hand-over, `use_stream`) on: numpy's ziggurat over an inlined 128-bit LCG, its sign applied without
a branch, costs ~4 ns a normal against ~12 ns for numpy's draw through its bit generator's function
pointer, and no Python per block.
"""

from __future__ import annotations

import math

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic, overload

# numpy's ziggurat tables for Generator.standard_normal, as numba's own Generator support carries
# them (numba.np.random._constants, copied from numpy's ziggurat_constants.h; tests/sitl/
# test_noise_stream.py pins the draws against numpy's, so a change of either shows)
from numba.np.random._constants import fi_double, ki_double, wi_double, ziggurat_nor_inv_r, ziggurat_nor_r

from sitl.borrowed import NO_NRT

CURSOR = 0  # state[CURSOR]: rows consumed since the last refill (a float64 holding an integer)

# a block's PCG64 state: [state high 64 bits, state low, increment high, increment low]
PCG_WORDS = 4
_MUL = 0x2360ED051FC65DA44385DF649FCCF645  # PCG64's 128-bit LCG multiplier (numpy's pcg64.h)
_M64 = (1 << 64) - 1
_WI = np.asarray(wi_double, dtype=np.float64)
_KI = np.asarray(ki_double, dtype=np.int64)  # all below 2**52: int64 compares as numpy's uint64 does
_FI = np.asarray(fi_double, dtype=np.float64)
_SIGN = np.array([1.0, -1.0])  # times +-1: exact, -0.0 for a zero as numpy's -x
_U53 = 1.0 / 9007199254740992.0  # numpy's next_double: the top 53 bits times 2**-53
U = np.uint64


def lcg128(hi, lo, inc_hi, inc_lo):
    """PCG64's state step s * MUL + inc (mod 2**128) on (high, low) uint64 words; compiled: one
    128-bit multiply-add (the readable path: Python integers)."""
    s = (((int(hi) << 64) | int(lo)) * _MUL + ((int(inc_hi) << 64) | int(inc_lo)))
    return U((s >> 64) & _M64), U(s & _M64)


@intrinsic
def _lcg128(typingctx, hi, lo, inc_hi, inc_lo):
    if not all(t == types.uint64 for t in (hi, lo, inc_hi, inc_lo)):
        return None

    def codegen(context, builder, sig, args):
        i128 = ir.IntType(128)

        def wide(h, l):
            return builder.or_(builder.shl(builder.zext(h, i128), ir.Constant(i128, 64)), builder.zext(l, i128))

        s = builder.add(builder.mul(wide(args[0], args[1]), ir.Constant(i128, _MUL)), wide(args[2], args[3]))
        high = builder.trunc(builder.lshr(s, ir.Constant(i128, 64)), ir.IntType(64))
        return context.make_tuple(builder, sig.return_type, (high, builder.trunc(s, ir.IntType(64))))

    return types.UniTuple(types.uint64, 2)(hi, lo, inc_hi, inc_lo), codegen


@overload(lcg128)
def _lcg128_overload(hi, lo, inc_hi, inc_lo):
    return lambda hi, lo, inc_hi, inc_lo: _lcg128(hi, lo, inc_hi, inc_lo)


@njit(cache=True, inline="always")
def _next64(hi, lo, inc_hi, inc_lo):
    """PCG64's next 64-bit output (XSL-RR of the stepped state) and the new state words."""
    hi, lo = lcg128(hi, lo, inc_hi, inc_lo)
    x = hi ^ lo
    r = hi >> U(58)
    return (x >> r) | (x << ((U(64) - r) & U(63))), hi, lo


@njit(cache=True, inline="always")
def _normal(hi, lo, inc_hi, inc_lo):
    """numpy's random_standard_normal (distributions.c: the 256-layer ziggurat, its wedge test and
    its tail) on the PCG64 state; (normal, new state words)."""
    while True:
        r, hi, lo = _next64(hi, lo, inc_hi, inc_lo)
        idx = np.intp(r & U(0xFF))
        r >>= U(8)
        rabs = np.int64((r >> U(1)) & U(0x000FFFFFFFFFFFFF))
        x = rabs * _WI[idx] * _SIGN[np.intp(r & U(1))]  # -x on the sign bit, without a branch (50/50)
        if rabs < _KI[idx]:
            return x, hi, lo
        if idx == 0:  # the tail beyond the base layer
            while True:
                u1, hi, lo = _next64(hi, lo, inc_hi, inc_lo)
                u2, hi, lo = _next64(hi, lo, inc_hi, inc_lo)
                xx = -ziggurat_nor_inv_r * np.log1p(-((u1 >> U(11)) * _U53))
                yy = -np.log1p(-((u2 >> U(11)) * _U53))
                if yy + yy > xx * xx:
                    return (-(ziggurat_nor_r + xx) if (rabs >> 8) & 1 else ziggurat_nor_r + xx), hi, lo
        else:
            u, hi, lo = _next64(hi, lo, inc_hi, inc_lo)
            if (_FI[idx - 1] - _FI[idx]) * ((u >> U(11)) * _U53) + _FI[idx] < np.exp(-0.5 * x * x):
                return x, hi, lo


@njit(cache=True, **NO_NRT)
def refill_rows(noise, state, pcg, slot):
    """`NoiseBlock.refill` compiled: the unused rows of `noise` to the front, the consumed ones drawn
    anew in order (C order, as numpy fills them) from the PCG64 state pcg[slot] (advanced in
    place), the cursor reset. The caller has checked that no more rows were used than exist."""
    used = int(state[CURSOR])
    rows, cols = noise.shape
    if used:
        for i in range(rows - used):
            for j in range(cols):
                noise[i, j] = noise[i + used, j]
        hi, lo, inc_hi, inc_lo = pcg[slot, 0], pcg[slot, 1], pcg[slot, 2], pcg[slot, 3]
        for i in range(rows - used, rows):
            for j in range(cols):
                noise[i, j], hi, lo = _normal(hi, lo, inc_hi, inc_lo)
        pcg[slot, 0], pcg[slot, 1] = hi, lo
    state[CURSOR] = 0.0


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
    """A block of `rows` x `cols` standard normals drawn from `rng`, refilled as it is consumed.

    `rng` (a PCG64 Generator, numpy's default) stays shared until the block's first refill or
    `use_stream`: draws others make from it before then come first, as in one sequential stream;
    from then on the block draws from its own copy of the state (`rng` then gives a Generator at the
    block's place in the stream)."""

    def __init__(self, rng: np.random.Generator, rows: int, cols: int):
        if rows < 1 or cols < 1:
            raise ValueError(f"noise block needs rows >= 1 and cols >= 1, got {rows} x {cols}")
        if not isinstance(rng.bit_generator, np.random.PCG64):
            raise ValueError(f"noise block needs a PCG64 generator (numpy's default_rng), got {type(rng.bit_generator).__name__}")
        self._rng = rng
        self._pcg: np.ndarray | None = None  # (n, PCG_WORDS) uint64 once the block owns its stream, row _slot
        self._slot = 0
        self.noise = rng.standard_normal((rows, cols))

    @property
    def rows(self) -> int:
        return self.noise.shape[0]

    def use_stream(self, pcg: np.ndarray, slot: int) -> None:
        """Take over the generator's stream where it stands, its state kept in pcg[slot] (uint64, a
        row of PCG_WORDS; the World holds all its blocks' in one array for one compiled refill)."""
        if self._pcg is not None:
            pcg[slot] = self._pcg[self._slot]
        else:
            st = self._rng.bit_generator.state["state"]
            pcg[slot] = (st["state"] >> 64, st["state"] & _M64, st["inc"] >> 64, st["inc"] & _M64)
        self._pcg, self._slot = pcg, slot

    @property
    def rng(self) -> np.random.Generator:
        """A Generator at the block's place in its stream: the shared one until the block owns the
        stream, then a fresh copy (drawing from it does not move the block)."""
        if self._pcg is None:
            return self._rng
        hi, lo, inc_hi, inc_lo = (int(w) for w in self._pcg[self._slot])
        g = np.random.Generator(np.random.PCG64())
        g.bit_generator.state = {**self._rng.bit_generator.state,
                                 "state": {"state": (hi << 64) | lo, "inc": (inc_hi << 64) | inc_lo}}
        return g

    def check(self, state: np.ndarray) -> None:
        """Raise if more rows were consumed than the block holds (a row was reused)."""
        used = int(state[CURSOR])
        if used > self.rows:
            raise RuntimeError(
                f"noise block overrun: {used} rows consumed from a block of {self.rows}; "
                "refill more often (see the model's capacity)"
            )

    def refill(self, state: np.ndarray) -> None:
        """Shift the unused rows to the front, draw the consumed ones anew, reset the cursor."""
        self.check(state)
        if self._pcg is None:
            self.use_stream(np.zeros((1, PCG_WORDS), dtype=np.uint64), 0)
        refill_rows(self.noise, state, self._pcg, self._slot)
