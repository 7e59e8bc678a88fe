"""`borrowed(a)`: a view of array `a` without NRT ownership, for the arrays a bundle holds.

numba reference-counts every array it holds with atomic instructions (docs/architecture.md "Keeping
the compiled path cheap"): each field read from the world kernel and each array argument of a
branching callee costs an atomic increment and decrement, ~170 a world tick. A view whose meminfo
pointer is NULL is skipped by numba's NRT_incref/NRT_decref (their null check), so the kernel holds
its arrays as such views and the tick pays none of those atomics. The view keeps the array's
`parent` (the numpy object), so boxing it back to Python gives that numpy array itself.

The tick's callees that take arrays only (no allocation, no array returned or kept: the fan, plate,
wind and noise-row functions, the samplers and their clock helpers, hold_inputs, rotors_aero, plant_outputs,
ground contact, the fluctuation) are compiled with numba's `_nrt=False` (`NO_NRT`): no NRT_incref/NRT_decref
call is emitted for their arguments and views at all, where a NULL meminfo still cost a call and a
spill of the floating-point registers around it (~10 % of the world tick). Their arguments are
borrowed for the call's duration, which is safe for any caller's arrays. `plant_tick` and
`midpoint_step` keep NRT: compiled without it, LLVM shapes the derivative's loops differently and
the fast-math licence (sitl/fastmath.py) then rounds differently (docs/architecture.md "Keeping the
compiled path cheap").

Ownership stays with Python: the kernel's proxy holds the numpy arrays (world.make_kernel; World
keeps them too, World.kernel_arrays), which outlive every compiled call that reads the kernel. With
NUMBA_DISABLE_JIT the function is the identity.
"""

from __future__ import annotations

from numba import types
from numba.extending import intrinsic, overload

from flightstack.bundle import NO_NRT  # noqa: F401  (the one definition; the world's callees take it from here)


def borrowed(a):
    """`a` itself (the readable path); compiled: the same array without a reference count."""
    return a


@intrinsic
def _borrowed(typingctx, arr):
    if not isinstance(arr, types.Array):
        return None

    def codegen(context, builder, sig, args):
        view = context.make_array(sig.args[0])(context, builder, value=args[0])
        view.meminfo = context.get_constant_null(types.MemInfoPointer(types.voidptr))
        return view._getvalue()

    return arr(arr), codegen


@overload(borrowed)
def _borrowed_overload(a):
    return lambda a: _borrowed(a)
