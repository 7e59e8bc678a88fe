"""Each compiled library runs its own copies of its callees: results independent of what compiled first.

numba links a copy of every compiled callee into each caller's LLVM module (as `linkonce_odr`, a
weak symbol in the object) and optimises the caller's module with it, so each library holds its own
machine code for hold_inputs, the rotor aerodynamics, the plant tick, ... (one library per
compiled function and signature). LLVM treats those copies as interchangeable (the "odr": one
definition rule), but with the tick's fast-math licence (sitl/fastmath.py: FMA contraction,
reassociation, reciprocals) and the loop vectoriser each module's optimisation may compute a
copy's results in another order, so the copies can differ in their last bits. At run time numba's
JIT binds each weak symbol, process-wide, to the first definition loaded: which copy every call
runs then depends on what this process compiled or loaded from numba's cache first (a function
compiled here loads its callees' own libraries before any caller's; a cache hit loads the caller's
library alone). That made a seed's trial depend on the cache's history (docs/architecture.md
"Speed": the simdrotor branch, where the vectorised rotor loops' copies differed).

`install()` makes the copies local: just before a freshly compiled library's object is emitted,
every function it holds as `linkonce_odr` (the linked-in callees; its own functions are external)
becomes `internal`, so each library's calls go to its own copies and its results are a function of
its source and its callees' IR alone (which numba's cache stores bit for bit). Nothing else
changes: the optimisation ran before (the same code as without this), and the module other
libraries link (numba's shared module, also what its cache stores for linking) is taken before the
change, as numba would take it. numba's `CPUCodeLibrary._finalize_final_module` is private; this
is one wrapper, checked by tests/sitl/test_compile_history.py, to drop should numba make its linked
copies local itself.
"""

from __future__ import annotations

import llvmlite.binding as ll
from numba.core.codegen import CPUCodeLibrary

_ORIGINAL = CPUCodeLibrary._finalize_final_module


def _finalize_with_local_copies(self) -> None:
    module = self._final_module
    if self._shared_module is None and any(not fn.is_declaration for fn in module.functions):
        # numba's module for linking, from the module as optimised (numba would take it later)
        shared = module.clone()
        for fn in shared.functions:
            if not fn.is_declaration and fn.linkage == ll.Linkage.external:
                fn.linkage = "linkonce_odr"
        self._shared_module = shared
        for fn in module.functions:
            if not fn.is_declaration and fn.linkage == ll.Linkage.linkonce_odr:
                fn.linkage = "internal"
    _ORIGINAL(self)


def install() -> None:
    """Wrap numba's finalisation once (idempotent); compiles before this keep numba's weak copies."""
    if CPUCodeLibrary._finalize_final_module is _ORIGINAL:
        CPUCodeLibrary._finalize_final_module = _finalize_with_local_copies


def installed() -> bool:
    return CPUCodeLibrary._finalize_final_module is _finalize_with_local_copies
