"""Compile the simulation and the flight stack ahead of the first run, on two processes.

numba compiles the per-tick and per-frame code at its first call and caches it next to the sources
(`__pycache__/*.nbi`, `*.nbc`; or under NUMBA_CACHE_DIR); every later process loads it in about a
second. A cold first trial used to compile all of it in each of its two vehicles at once, twice the
same work. Here, before the vehicles start, the cold cache is filled by two processes that split
the work: one compiles the world's tick (`World.advance`: physics, environment, sensors), the other
the controller's compiled path through its typed API (intake, estimator, outer step, thrust loops,
load-cell checks). Then one of them runs a few frames of the vehicle `flightstack sitl` builds
(sitl.process.build_sim), which compiles the lockstep frame that joins the two halves (`run_frame`
and the intake around it, ~11 s of CPU with loading the other half from the cache): once, not in each
of the trial's two vehicles as they start side by side. A warm cache costs one index read. Measured
cold (docs/architecture.md "The first run and the trial over MAVLink"): the world's half 33-39 s of
CPU, the controller's 35-44 s, so the two run side by side for about as long.
"""

from __future__ import annotations

import multiprocessing
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np


def warm() -> bool:
    """Whether numba's cache holds the lockstep frame (the last thing a run compiles) for this
    lockstep.py: its index file, where numba keeps it, no older than the source. Read from the file
    system, so a warm start pays no numba import here."""
    import sitl

    src = Path(sitl.__file__).with_name("lockstep.py")
    root = os.environ.get("NUMBA_CACHE_DIR")  # numba then caches only there, a folder per source folder
    found = Path(root).glob("sitl_*/lockstep.run_frame-*.nbi") if root else (src.parent / "__pycache__").glob(
        "lockstep.run_frame-*.nbi")
    return any(f.stat().st_mtime >= src.stat().st_mtime for f in found)


def _world() -> None:
    from sitl.world import World

    world = World("quad", seed=1)
    world.advance(20, np.full(world.n_rotors, 0.5))
    world.sync()
    world.poll_imu(), world.poll_mocap(), world.poll_power(), world.poll_loadcell()


def _controller() -> None:
    from flightstack.controller import FlightController
    from flightstack.params.defs import make_param_table
    from flightstack.types import ImuSample, LoadCellSample, MocapSample, PositionSetpoint, PowerSample

    fc = FlightController("quad", make_param_table("quad"))
    fc.set_position_setpoint(PositionSetpoint(0, (0.0, 0.0, -1.0)))
    fc.set_armed(True)
    fc.on_imu(ImuSample(1_000, 0.0, 0.0, 0.0, (0.0, 0.0, 0.0), (0.0, 0.0, -9.81)))
    fc.on_mocap(MocapSample(900, (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0)))
    fc.on_power(PowerSample(1_000, 11.1, 1.0))
    fc.on_loadcell(LoadCellSample(1_000, (1.0,) * 4, (True,) * 4))
    fc.outer_step(10_000)
    fc.thrust_step(10_000)
    fc.loadcell_verdicts()  # the typed API runs the one frame's stages (flightstack/frame.py), as the lockstep does


def _frame() -> None:
    from sitl.process import build_sim

    sim = build_sim("quad", 1, [])  # no links, no logs: the frame's compiled path as a vehicle runs it
    for _ in range(3):
        sim.step()


PARTS = (_world, _controller, _frame)  # the order bench/coldstart.py --compiles runs them in


def _timed(part) -> tuple[str, float, float, float]:
    """Run a part; its name, start and end (perf_counter: one clock for all processes) and CPU seconds."""
    t0, c0 = time.perf_counter(), time.process_time()
    part()
    return part.__name__.strip("_"), t0, time.perf_counter(), time.process_time() - c0


def ensure(progress: bool = True) -> float:
    """Fill a cold cache (no-op when warm); the seconds it took."""
    if warm():
        return 0.0
    t0 = time.perf_counter()
    if progress:
        print("first run on this machine: compiling the simulation and the flight stack (numba, cached for later "
              "runs) on 2 processes, 60-90 s of CPU, about 45 s on 2 free cores...", file=sys.stderr, flush=True)
    # spawned, not forked: a fork of this process, whose pool threads already run, can start deadlocked
    with ProcessPoolExecutor(max_workers=2, mp_context=multiprocessing.get_context("spawn")) as pool:
        parts = [f.result() for f in [pool.submit(_timed, _world), pool.submit(_timed, _controller)]]
        parts.append(pool.submit(_timed, _frame).result())  # after both: it loads their halves from the cache
    took = time.perf_counter() - t0
    if progress:
        each = ", ".join(f"{name} {cpu:.1f} s CPU in {t1 - t0:.1f}-{t2 - t0:.1f} s" for name, t1, t2, cpu in parts)
        print(f"compiled in {took:.0f} s ({each})", file=sys.stderr, flush=True)
    return took
