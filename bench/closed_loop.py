"""Closed-loop benchmark: the quad holding position over the fan at full throttle, 60 simulated s.

All sensors and loops on, physics at 1 kHz, thrust loops at 500 Hz, outer loops at 100 Hz, on one
core, flown through `Lockstep.run_frames` (the frames between two reads of the truth in one
compiled call, as `run_until` flies them). Prints the hold error, the cost per 10 ms frame in wall
and in this process's CPU time (less sensitive than wall time to other work on a shared machine),
`rtf_cpu=<simulated s per CPU s>` and, on its last line, `rtf=<simulated s per wall s>`. The first
second is run untimed so numba's compile/cache load is not counted.

    python bench/closed_loop.py [--seconds 60] [--seed 1] [--tfb 1]
"""

from __future__ import annotations

import one_core  # noqa: F401  (first: numeric libraries single-threaded)

import argparse
import time

import numpy as np

from flightstack.controller import FlightController
from flightstack.params.defs import make_param_table
from flightstack.scheduler import FRAME_US
from flightstack.types import PositionSetpoint
from sitl.lockstep import Lockstep
from sitl.world import World

HOLD = (0.0, 0.0, -1.0)
TRUTH_EVERY = 10  # frames between the hold error's samples (10 Hz)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--tfb", type=int, choices=(0, 1), default=1)
    a = ap.parse_args()

    params = make_param_table("quad")
    params.set("TFB_ENABLE", a.tfb)
    world = World("quad", seed=a.seed)
    fc = FlightController("quad", params)
    r = Lockstep(world, fc)
    fc.set_position_setpoint(PositionSetpoint(0, HOLD))
    fc.set_armed(True)
    r.run_until(1_000_000)  # warm-up: compile / load the numba cache, leave the ground
    world.set_fan_placement("below-quad")
    world.set_fan_throttle(100.0)

    end = r.t_us + int(a.seconds * 1e6)
    errs = []
    wall, cpu = time.perf_counter(), time.process_time()
    while r.t_us < end:
        # the frames up to the next tenth (or the end) in one call, then its truth: the same frames
        # and samples as step_frame() one by one with the truth read at every 10th
        r.run_frames(min(TRUTH_EVERY - r.frames % TRUTH_EVERY, -(-(end - r.t_us) // FRAME_US)))
        if r.frames % TRUTH_EVERY == 0:
            errs.append(world.truth().position)
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    err = np.linalg.norm(np.array(errs) - np.array(HOLD), axis=1)
    print(f"quad over the fan at 100 %, TFB_ENABLE={a.tfb}, {a.seconds:g} s simulated in {wall:.2f} s wall")
    print(f"position error: mean {err.mean() * 100:.2f} cm, rms {np.sqrt(np.mean(err**2)) * 100:.2f} cm, max {err.max() * 100:.2f} cm")
    frames = a.seconds * 100
    print(f"per frame: {wall / frames * 1e6:.1f} us wall, {cpu / frames * 1e6:.1f} us CPU ({a.seconds / cpu:.1f}x real time)")
    print(f"rtf_cpu={a.seconds / cpu:.1f}")  # one core's worth: what the machine's other work does not inflate
    print(f"rtf={a.seconds / wall:.1f}")


if __name__ == "__main__":
    main()
