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

`_wrap` makes the copies local: just before a freshly compiled library's object is emitted,
every function it holds as `linkonce_odr` (the linked-in callees; its own functions are external)
becomes `internal`, so each library's calls go to its own copies and its results are a function of
its source and its callees' IR alone (which numba's cache stores bit for bit). Nothing else
changes: the optimisation ran before (the same code as without this), and the module other
libraries link (numba's shared module, also what its cache stores for linking) is taken before the
change, as numba would take it. numba's `CPUCodeLibrary._finalize_final_module` is private; this
is one wrapper, checked by tests/sitl/test_compile_history.py, to drop should numba make its linked
copies local itself.

`install()` runs at `import flightstack` (sitl imports it first), so it covers every process that
compiles the project's code: the world's, the lockstep's and the typed controller's alike. It does
not import numba (0.5 s a CLI call would pay): it wraps numba's code library as numba.core.codegen
loads, or at once when numba is loaded already.
"""

from __future__ import annotations

import importlib.abc
import importlib.machinery
import sys

_CODEGEN = "numba.core.codegen"
_original = None  # numba's own CPUCodeLibrary._finalize_final_module, once wrapped


def _finalize_with_local_copies(self) -> None:
    import llvmlite.binding as ll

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
    _original(self)


def _wrap(codegen) -> None:
    global _original
    library = codegen.CPUCodeLibrary
    if library._finalize_final_module is not _finalize_with_local_copies:
        _original = library._finalize_final_module
        library._finalize_final_module = _finalize_with_local_copies


class _WhenCodegenLoads(importlib.abc.MetaPathFinder):
    """Finds numba.core.codegen as the path finder would, and wraps it once it has run."""

    def find_spec(self, name, path, target=None):
        if name != _CODEGEN:
            return None
        sys.meta_path.remove(self)  # once; the import machinery stops at the spec returned
        spec = importlib.machinery.PathFinder.find_spec(name, path, target)
        if spec is not None and spec.loader is not None:
            run = spec.loader.exec_module

            def exec_then_wrap(module):
                run(module)
                _wrap(module)

            spec.loader.exec_module = exec_then_wrap
        return spec


def install() -> None:
    """Make every later compile's callee copies local (idempotent); compiles before keep numba's weak copies."""
    if _CODEGEN in sys.modules:
        _wrap(sys.modules[_CODEGEN])
    elif not any(isinstance(f, _WhenCodegenLoads) for f in sys.meta_path):
        sys.meta_path.insert(0, _WhenCodegenLoads())


def installed() -> bool:
    codegen = sys.modules.get(_CODEGEN)
    return codegen is not None and codegen.CPUCodeLibrary._finalize_final_module is _finalize_with_local_copies
