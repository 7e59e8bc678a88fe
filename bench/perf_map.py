"""perf profile of the world tick with numba's functions named: bench/plant.py's scene (the quad in
the fan at 100 %, all sensors on) under `perf record`, and a perf map (/tmp/perf-<pid>.map) of the
compiled functions, so that `perf report` names them instead of showing bare JIT addresses.

numba's own NUMBA_ENABLE_PROFILING wrote no map here and slowed the tick ~2x. The map is written
from each compiled function's LLVM module, which only a fresh compile has (a function loaded from
numba's cache keeps only its object code), so the script compiles into a temporary cache
directory (~30 s); the function sizes are taken up to the next function's start.

    python bench/perf_map.py [--seconds 8] [--out /tmp/tick.perf]
    perf report -i /tmp/tick.perf --no-children --sort symbol
"""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile

_CACHE = tempfile.mkdtemp(prefix="perf_map_")
os.environ["NUMBA_CACHE_DIR"] = _CACHE  # before numba loads: a fresh compile
atexit.register(shutil.rmtree, _CACHE, True)

import one_core  # noqa: F401,E402  (numeric libraries single-threaded)

import argparse  # noqa: E402
import gc  # noqa: E402
import subprocess  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
from numba.core.dispatcher import Dispatcher  # noqa: E402

from sitl.world import QUAD_HOVER_POINT, SYNC_TICKS, World, run_ticks  # noqa: E402

HOVER_THROTTLE = 0.535  # bench/plant.py's


def write_perf_map(path: str) -> int:
    """Address, size and name of every compiled function of every loaded dispatcher; their count."""
    syms = set()
    for d in gc.get_objects():
        if not isinstance(d, Dispatcher):
            continue
        for cres in d.overloads.values():
            module = getattr(cres.library, "_final_module", None)
            for f in module.functions if module is not None else ():
                if not f.is_declaration:
                    addr = cres.library.get_pointer_to_function(f.name)
                    if addr:
                        syms.add((addr, f.name))
    syms = sorted(syms)
    with open(path, "w") as out:
        for (addr, name), nxt in zip(syms, [s[0] for s in syms[1:]] + [syms[-1][0] + 4096]):
            out.write(f"{addr:x} {min(nxt - addr, 1 << 20):x} {name}\n")
    return len(syms)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=8.0, help="wall seconds recorded")
    ap.add_argument("--out", default="/tmp/tick.perf")
    a = ap.parse_args()
    w = World("quad", seed=1)
    w.set_fan_placement("below-quad")
    w.set_fan_throttle(100.0)
    thr = np.full(w.n_rotors, HOVER_THROTTLE)
    w.place(QUAD_HOVER_POINT, 1350.0)
    w.advance(1000, thr)  # compiled and warm
    n = write_perf_map(f"/tmp/perf-{os.getpid()}.map")
    perf = subprocess.Popen(["perf", "record", "-F", "5000", "-o", a.out, "-p", str(os.getpid()), "--", "sleep", str(a.seconds)])
    time.sleep(0.5)  # perf attached
    out = np.zeros(w.n_rotors)
    ticks, cpu = 0, time.process_time()
    while perf.poll() is None:
        w.place(QUAD_HOVER_POINT)
        for _ in range(2):
            run_ticks(w.kernel, thr, w.t_us, SYNC_TICKS, out)
            w.sync()
        ticks += 2 * SYNC_TICKS
    cpu = time.process_time() - cpu
    print(f"{n} compiled functions mapped; {ticks} ticks at {cpu / ticks * 1e6:.2f} us CPU each (perf attached)")
    print(f"perf report -i {a.out} --no-children --sort symbol")


if __name__ == "__main__":
    main()
