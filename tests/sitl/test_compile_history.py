"""A seed gives the same bits whatever compiled first (flightstack/compiled_linking.py).

numba links a copy of each callee into every caller's library; with the tick's fast-math licence
the copies may differ in their last bits, and numba's JIT binds each weak copy process-wide to the
first one loaded. The simdrotor branch's trial changed when plant.py alone was recompiled against
cached callees (docs/architecture.md "Speed"). Here three processes, each with its own numba cache
folder, fly the same seeded plant (the world's physics: the four rotors' vector loops, the
midpoint step, ground contact; the whole World costs ~3x the compile): one compiling everything
(each callee before its callers), one recompiling sitl/physics/plant.py (the plant tick and
outputs) against the cached callees, one loading everything from the cache (each caller's library
before its callees'); their states must be equal bit for bit, and the compiled library must hold
its callees' copies as local symbols (what makes the binding independent of the load order).
Without the fix the all-cached process flies other bits on the vector loops.
"""

from __future__ import annotations

import os
import pickle
import shutil
import struct
import subprocess
import sys
from pathlib import Path

import numba
import pytest

pytestmark = pytest.mark.skipif(numba.config.DISABLE_JIT, reason="compiled path only")

# the child: 1.6 s of the quad's plant from 1 m up, gusty air at the discs, throttle steps (climb,
# descent, asymmetric, the landing); prints the hash of its state, aux and bus after every 10 ticks
CHILD = """
import hashlib
import numpy as np
from sitl.physics import layout as L
from sitl.physics.plant import Plant, run_plant
from sitl.physics.vehicle import load_vehicle
pl = Plant(load_vehicle("quad"), np.random.default_rng(11))
pl.x[L.X_POS + 2] = -1.0
pl.x[L.X_OMEGA : L.X_OMEGA + 4] = 1350.0
air = np.random.default_rng(5)
h = hashlib.sha256()
for thr in ([0.535] * 4, [0.25] * 4, [0.8, 0.5, 0.8, 0.5], [0.535] * 4):
    pl.throttle[:] = thr
    for _ in range(40):
        pl.a[:, L.A_AIR : L.A_AIR + 3] = air.normal(0.0, 2.0, (4, 3))
        run_plant(pl.x, pl.throttle, pl.p, pl.g, pl.a, pl.b, pl.work, pl.vrs.noise, pl.vrs_state, 10)
        for a in (pl.x, pl.a, pl.b):
            h.update(np.ascontiguousarray(a).tobytes())
print(h.hexdigest())
"""

# the plant tick's file: its caches dropped, the rest kept
TICK_FILES = ("plant.",)


def _fly(cache: Path) -> str:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
    out = subprocess.run([sys.executable, "-c", CHILD], env=env, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    return out.stdout.strip().splitlines()[-1]


@pytest.fixture(scope="module")
def fresh(tmp_path_factory) -> tuple[Path, str]:
    """A cache compiled from nothing (callees first) and the hash its process flew."""
    cache = tmp_path_factory.mktemp("fresh-cache")
    return cache, _fly(cache)


def _function_bindings(obj: bytes) -> dict[str, int]:
    """Symbol name -> ELF binding (0 local, 1 global, 2 weak) of the functions of an ELF64 object."""
    shoff, = struct.unpack_from("<Q", obj, 0x28)
    shentsize, shnum = struct.unpack_from("<HH", obj, 0x3A)
    sections = [struct.unpack_from("<IIQQQQIIQQ", obj, shoff + k * shentsize) for k in range(shnum)]
    out = {}
    for _name, kind, _flags, _addr, offset, size, link, _info, _align, entsize in sections:
        if kind != 2:  # SHT_SYMTAB
            continue
        strtab = sections[link][4]
        for k in range(size // entsize):
            st_name, st_info = struct.unpack_from("<IB", obj, offset + k * entsize)
            if st_info & 0xF == 2:  # STT_FUNC
                end = obj.index(b"\0", strtab + st_name)
                out[obj[strtab + st_name : end].decode()] = st_info >> 4
    return out


def test_the_plant_holds_its_callees_as_local_copies(fresh):
    cache, _ = fresh
    (index,) = cache.glob("physics_*/plant.run_plant-*.1.nbc")
    name, kind, (obj, _bitcode) = pickle.loads(index.read_bytes())[0]
    assert kind == "object"
    bindings = _function_bindings(obj)
    callees = {s: b for s, b in bindings.items() if "run_plant" not in s}
    assert any("rotors_aero" in s for s in callees)  # the physics is linked in
    assert {s for s, b in callees.items() if b != 0} == set()  # none weak or global: nothing to rebind
    assert any(b == 1 for s, b in bindings.items() if "run_plant" in s)  # its own entry exported


def test_the_same_bits_whatever_compiled_first(fresh, tmp_path):
    cache, compiled = fresh
    partial = tmp_path / "partial"
    shutil.copytree(cache, partial)
    dropped = [p for p in partial.glob("*/*") if p.name.startswith(TICK_FILES)]
    assert dropped
    for p in dropped:
        p.unlink()
    recompiled = _fly(partial)
    loaded = _fly(cache)
    assert recompiled == compiled
    assert loaded == compiled
