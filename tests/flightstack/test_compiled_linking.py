"""`import flightstack` makes numba's linked callee copies library-local (flightstack/compiled_linking.py)
in any import order, without importing numba itself; tests/sitl/test_compile_history.py checks what
that buys (the same bits whatever compiled first)."""

from __future__ import annotations

import subprocess
import sys

import pytest

CHECK = """
import sys
{first}
from flightstack import compiled_linking
print("numba" in sys.modules, compiled_linking.installed())
import numba
from numba.core.codegen import CPUCodeLibrary
print(compiled_linking.installed(), CPUCodeLibrary._finalize_final_module.__name__)
"""


@pytest.mark.parametrize("first, numba_loaded", [("import flightstack", "False"), ("import numba; import flightstack", "True")])
def test_the_wrapper_is_on_before_anything_compiles(first, numba_loaded):
    out = subprocess.run([sys.executable, "-c", CHECK.format(first=first)], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    before, after = out.stdout.split("\n")[:2]
    # numba untouched by the import alone (a CLI call does not pay for it); wrapped once it loads
    assert before == f"{numba_loaded} {numba_loaded}"
    assert after == "True _finalize_with_local_copies"
