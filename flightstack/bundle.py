"""Named bundles of arrays that compiled code takes as one argument (the world kernel, the frame).

Each array argument of a compiled call costs about 0.1 us to unbox from Python (numba wraps it in a
fresh NRT meminfo every call), and a tuple of arrays more, since every member is reference-counted
again inside. A numba structref that holds the arrays is unboxed as one object; compiled code reads
its fields as attributes (`kernel.x`). The arrays stay the numpy arrays Python holds (shared memory,
nothing copied). With NUMBA_DISABLE_JIT=1 the same attribute names sit on a plain object, so the
readable path runs the same functions.

    T = bundle_type(TypeClass, (("x", float64, 1), ("clock", int64, 1), ...))   # module level
    make = bundle_maker(T, Proxy, FIELDS, compiled_ctor)                          # see sitl/world.py, flightstack/frame.py
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
from numba import config, types
from numba.np.numpy_support import from_dtype
from numba.experimental import structref

# numba's own (undocumented, underscored) option, one place to drop it should a numba version stop
# taking it: `@njit(..., **NO_NRT)` compiles without reference counting. For functions that take
# arrays (or tuples of them) only and neither allocate, return nor keep one: their arguments are then
# borrowed for the call (sitl/borrowed.py, flightstack/frame.py); a structref's field read needs NRT.
NO_NRT = {"_nrt": False}
# the flight stack's compiled path (flightstack/frame.py's stages and their callees): cached, without
# NRT, and never force-inlined by inheritance: numba hands a caller's unset flags down to its callees
# (`forceinline`, `_nrt`, `fastmath`, `error_model`) and its cache does not key on them, so an unset
# flag would make the compiled code depend on which caller compiled first
FRAME_JIT = {"cache": True, "_nrt": False, "forceinline": False}


def bundle_type(type_class, fields) -> types.StructRef:
    """The structref type of a bundle: (name, numpy dtype, ndim) per field, C-contiguous arrays (a
    structured dtype gives an array of numba records)."""
    return type_class([(name, types.Array(from_dtype(np.dtype(dtype)), ndim, "C")) for name, dtype, ndim in fields])


def bundle_maker(type_class, proxy_class, fields, compiled_ctor):
    """A constructor taking the fields as keywords: checks each array against its declared dtype,
    shape rank and layout (a mismatch would otherwise surface as a numba typing error), then builds
    the structref with `compiled_ctor` (the fields positionally), or a plain namespace with
    NUMBA_DISABLE_JIT."""
    names = tuple(f[0] for f in fields)
    if not config.DISABLE_JIT:
        structref.define_boxing(type_class, proxy_class)

    def make(**arrays):
        if set(arrays) != set(names):
            raise ValueError(f"bundle fields {sorted(set(arrays) ^ set(names))} missing or unknown")
        for name, dtype, ndim in fields:
            a = arrays[name]
            if not (isinstance(a, np.ndarray) and a.dtype == dtype and a.ndim == ndim and a.flags.c_contiguous):
                raise TypeError(f"bundle field {name!r}: expected a C-contiguous {np.dtype(dtype)} array of {ndim} dims")
        if config.DISABLE_JIT:
            return SimpleNamespace(**arrays)
        return compiled_ctor(*(arrays[n] for n in names))

    return make


def records(n: int, dtype: np.dtype) -> np.ndarray:
    """n zeroed records of a named state layout (a structured dtype). Compiled code reads their fields
    as attributes (numba records: `st[i].meas`), Python by name (`st["meas"]`, `st[i]["meas"]`). A plain
    structured array, since numpy's record-array view costs ~4 us per attribute read and per compiled
    call from Python; with NUMBA_DISABLE_JIT the record-array view, whose records take the compiled
    code's attribute syntax."""
    a = np.zeros(n, dtype)
    return a.view(np.recarray) if config.DISABLE_JIT else a
