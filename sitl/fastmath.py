"""The floating-point licence of the world's per-tick compiled code (numba `fastmath=`).

LLVM may fuse a multiply and an add into one FMA (`contract`), multiply by a reciprocal instead of
dividing, computing the reciprocal once for several divisions by the same value (`arcp`), use
its faster forms of library functions (`afn`) and reorder sums and products (`reassoc`). Each
changes results only at rounding level (docs/architecture.md "Numerics": what it moved). Not
licensed, because the code relies on them: `nnan` (NaN sentinels such as the per-tick constants
NaN at load, `x == x` checks of throttles and fault knobs, NaN samples of lost replies), `ninf`
(+inf stamps of stopped sensor clocks, an absent plate at +inf) and `nsz`.
"""

FASTMATH = {"contract", "arcp", "afn", "reassoc"}  # (numba takes a set, not a frozenset)
