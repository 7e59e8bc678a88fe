"""Compile the simulation and the flight stack ahead of the first run, on two processes.

numba compiles the per-tick and per-frame code at its first call and caches it next to the sources
(`__pycache__/*.nbi`, `*.nbc`; or under NUMBA_CACHE_DIR); every later process loads it in about a
second. A cold first trial used to compile all of it in each of its two vehicles at once, twice the
same work. Here, before the vehicles start, the cold cache is filled by two processes that split
the work: one compiles the world's tick (physics, environment, sensors) and the FC gyro / ESC
switch, the other the controller's compiled path: its intake through its typed API, the frame's
three stages (outer, thrust tick, load-cell round with their callees: estimator, outer step,
laws, thrust loops, health checks) compiled as the lockstep calls them, and then, on the
controller's intake functions it has just compiled, the lockstep's intake (`deliver`,
`deliver_fast` with their world-side callees), compiled for the types the lockstep passes. Then
what joins the two halves, from their cache: the lockstep frame (`run_frame`), the only compiled
entry of a vehicle (sitl.process.build_sim) besides the intake and the World's and the
controller's own; once, not in each of the trial's two vehicles as they start side by side.
Beside it, in the other process, the SITL's mocap input's intake (`deliver_gated` with its state,
which no frame calls) and then the vehicle's battery count (which its power intake calls from
Python), while the caller's own preparation (`meanwhile`) runs too. A run flown
in-process (`trial --direct`, every sweep's) also flies quiet frames (sitl/quiet.py `run_quiet`,
the commander's hold and the recorder compiled): a third stage compiles those, after the join
whose frame they call. A warm cache costs one index read. Measured cold (bench/coldstart.py;
docs/architecture.md "The first run and the trial over MAVLink"): the halves ~31 s of CPU each on
a free machine, the join ~3.5 s.
"""

from __future__ import annotations

import multiprocessing
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Callable


def _cached(src: Path, function: str) -> bool:
    """Whether numba's cache holds `function` of the source file `src`: its index file, where numba
    keeps it, no older than the source."""
    root = os.environ.get("NUMBA_CACHE_DIR")  # numba then caches only there, a folder per source folder
    pattern = f"{src.stem}.{function}-*.nbi"
    found = Path(root).glob(f"{src.parent.name}_*/{pattern}") if root else (src.parent / "__pycache__").glob(pattern)
    return any(f.stat().st_mtime >= src.stat().st_mtime for f in found)


def warm(quiet: bool = False) -> bool:
    """Whether the cache holds the lockstep frame (the last thing a vehicle compiles) and, with
    `quiet`, the quiet frames (the last of an in-process run). Read from the file system, so a warm
    start pays no numba import here."""
    import sitl

    folder = Path(sitl.__file__).parent
    return _cached(folder / "lockstep.py", "run_frame") and (not quiet or _cached(folder / "quiet.py", "run_quiet"))


def _world() -> None:
    """The world's tick (physics, environment, sensors: World's tare runs it) and the FC gyro / ESC
    switch (set_fast_sensors, run_frame's callee)."""
    from sitl.world import World, fast_sensors_on, set_fast_sensors

    world = World("quad", seed=1)
    k = world.kernel
    set_fast_sensors(k, not fast_sensors_on(k), 0)


def _controller() -> None:
    """The controller's compiled path: its intake through its typed API (IMU, mocap, power, FC gyro
    and ESC samples), the frame's three stages as the lockstep calls them (`_stages`), then the
    lockstep's intake (`_intake`)."""
    from flightstack.controller import FlightController
    from flightstack.params.defs import make_param_table
    from flightstack.types import EscSample, GyroSample, ImuSample, MocapSample, PositionSetpoint, PowerSample

    fc = FlightController("quad", make_param_table("quad"))
    fc.set_position_setpoint(PositionSetpoint(0, (0.0, 0.0, -1.0)))
    fc.set_armed(True)
    fc.on_imu(ImuSample(1_000, 0.0, 0.0, 0.0, (0.0, 0.0, 0.0), (0.0, 0.0, -9.81)))
    fc.on_mocap(MocapSample(900, (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0)))
    fc.on_power(PowerSample(1_000, 11.1, 1.0))
    fc.on_gyro(GyroSample(1_000, (0.0, 0.0, 0.0)))  # the frame's FC gyro / ESC intake (deliver_fast's callees)
    fc.on_esc(EscSample(1_000, (1000.0,) * 4, (1.0,) * 4, (11.1,) * 4))
    _stages(fc.frame)
    _intake()


def _stages(frame) -> None:
    """The frame's stages (flightstack/frame.py outer_stage_on, thrust_tick_on, loadcell_round_on)
    as run_frame calls them: on the bundle's arrays (frame_arrays' FrameArrays tuple, whose type
    from Python is the one compiled code gets), an int64 time and a float64. Not through the typed
    API's outer_stage / thrust_tick / loadcell_round (a call of a stage on the bundle), which no
    trial or sweep calls: each would cost its stage's whole LLVM optimisation and code generation
    again (~0.6 s of CPU each, on the longer half); the typed API's first call compiles them."""
    from flightstack import scheduler
    from flightstack.frame import frame_arrays, loadcell_round_on, outer_stage_on, thrust_tick_on

    a = frame_arrays(frame)
    outer_stage_on(a, 10_000, scheduler.OUTER_DT)
    thrust_tick_on(a, 10_000, scheduler.THRUST_DT)
    loadcell_round_on(a, 12_000, float(scheduler.LOADCELL_HZ))


def _intake() -> None:
    """The lockstep's intake (deliver, deliver_fast, and deliver's deliver_gated without the mocap
    input's state; their world-side callee, the rings' visibility), compiled for the types the
    lockstep calls them with (the world kernel's and the frame's structref types, their fields'
    types) rather than run: running them needs a World, whose kernel only the world's half builds.
    After the controller's half, in its process: the intake's callees there are the controller's
    intake functions (imu_in, mocap_in, power_in, gyro_intake, esc_intake) that half has just
    compiled, not compiled again; the join is then run_frame alone. With NUMBA_DISABLE_JIT there
    is nothing to compile."""
    from flightstack.frame import FRAME_TYPE
    from sitl.lockstep import deliver, deliver_fast
    from sitl.sensors.clock import visible_end
    from sitl.world import KERNEL_TYPE

    if not hasattr(deliver, "compile"):  # NUMBA_DISABLE_JIT: plain functions
        return
    kf = KERNEL_TYPE.field_dict
    ring, state, stamp = kf["imu_r"], kf["imu_s"], kf["reads"].dtype  # a ring, a state vector, a time (int64 us)
    visible_end.compile((ring, state, stamp, stamp, stamp))
    for entry in (deliver, deliver_fast):
        entry.compile((KERNEL_TYPE, FRAME_TYPE, stamp))


def _frame() -> None:
    """The frame that joins the two halves, from their cache: run_frame (its intake, deliver and
    deliver_fast, compiled by `_intake`), as sitl.process.build_sim's vehicle calls it."""
    from flightstack.controller import FlightController
    from flightstack.params.defs import make_param_table
    from sitl.lockstep import Lockstep
    from sitl.world import World

    world, fc = World("quad", seed=1), FlightController("quad", make_param_table("quad"))
    Lockstep(world, fc).step_frame()  # no supervisor, no mocap input: run_frame(..., intake=True)


def _gated() -> None:
    """The SITL's mocap input's intake (deliver_gated with its state, and its mocap checks `accept`),
    which no frame calls: beside the join, from the cache of the controller's half (mocap_in, the
    rings' visibility), for the types the SITL passes (the kernel's, the frame's, an int64 time, a
    float64 vector). After that half, so that deliver_gated's two specialisations are saved one
    after the other (numba's cache index of a function is read, extended and rewritten by each
    process that saves one: at once, one could lose the other's entry). None with
    NUMBA_DISABLE_JIT."""
    from flightstack.frame import FRAME_TYPE
    from sitl.lockstep import deliver_gated
    from sitl.mocap_accept import accept
    from sitl.world import KERNEL_TYPE

    if not hasattr(deliver_gated, "compile"):
        return
    kf = KERNEL_TYPE.field_dict
    state, stamp = kf["imu_s"], kf["reads"].dtype
    accept.compile((state, state, FRAME_TYPE.field_dict["kf_x"]))  # g, a mocap ring's row, the filter's state
    deliver_gated.compile((KERNEL_TYPE, FRAME_TYPE, stamp, state))


def _battery() -> None:
    """The vehicle's battery count (flightstack/health/battery.py `count_step`), which the SITL's
    power intake calls from Python every frame (VehicleHealth.on_power) and no compiled frame does:
    beside the join, where the mocap input's intake leaves its core free. Before this part each
    vehicle of a cold first trial over MAVLink compiled it as it started, both at once."""
    from flightstack.health.battery import BatteryMonitor
    from flightstack.health.params import FAILSAFE_PARAMS
    from flightstack.params import ParamTable
    from flightstack.types import PowerSample

    BatteryMonitor(ParamTable(FAILSAFE_PARAMS)).count(PowerSample(1_000, 11.1, 1.0))  # its BATT_ limits, as a vehicle's


def _quiet() -> None:
    """The quiet frames of a run flown in-process (sitl/quiet.py run_quiet and its callees: the
    commander's hold and carrot, the battery count, the recorder), as a sweep worker's warm-up
    flies them (mission.direct_vehicle.warm_up)."""
    from mission.direct_vehicle import warm_up

    warm_up()


# on two processes: the halves side by side, then what joins them (run_frame), from their cache (all of it needs
# both), beside the mocap input's intake and then the battery count, then for runs flown in-process their quiet
# frames, which call the join's frame;
# bench/coldstart.py --compiles runs the parts in this order in one process
# what the newcomer waits for, and why (measured: docs/architecture.md "The first run and the trial
# over MAVLink")
PROGRESS = ("first run on this machine: numba compiles the simulation and the flight stack to machine code, once "
            "(cached next to the sources: later runs load it in about a second); 60-75 s of CPU on 2 processes, "
            "about 30-35 s on 2 free cores, longer on a busy machine...")
STAGES = ((_world, _controller), (_frame, _gated, _battery))
QUIET_STAGE = (_quiet,)
PARTS = tuple(part for stage in STAGES for part in stage) + QUIET_STAGE


def _timed(part) -> tuple[str, float, float, float]:
    """Run a part; its name, start and end (perf_counter: one clock for all processes) and CPU seconds."""
    t0, c0 = time.perf_counter(), time.process_time()
    part()
    return part.__name__.strip("_"), t0, time.perf_counter(), time.process_time() - c0


def ensure(progress: bool = True, quiet: bool = False, meanwhile: Callable[[], None] | None = None) -> float:
    """Fill a cold cache (no-op when warm), with `quiet` also the quiet frames of runs flown
    in-process; the seconds it took. `meanwhile` (the caller's own preparation) runs in this
    process while the last stage compiles (the join: run_frame and the mocap input's intake)."""
    stages = (() if warm() else STAGES) + ((QUIET_STAGE,) if quiet and not warm(True) else ())
    if not stages:
        return 0.0
    t0 = time.perf_counter()
    if progress:
        print(PROGRESS, file=sys.stderr, flush=True)
    parts = []
    # spawned, not forked: a fork of this process, whose pool threads already run, can start deadlocked
    with ProcessPoolExecutor(max_workers=2, mp_context=multiprocessing.get_context("spawn")) as pool:
        for i, stage in enumerate(stages):
            running = [pool.submit(_timed, part) for part in stage]
            if meanwhile is not None and i == len(stages) - 1:
                meanwhile()
            parts += [f.result() for f in running]
    took = time.perf_counter() - t0
    if progress:
        each = ", ".join(f"{name} {cpu:.1f} s CPU in {t1 - t0:.1f}-{t2 - t0:.1f} s" for name, t1, t2, cpu in parts)
        print(f"compiled in {took:.0f} s ({each})", file=sys.stderr, flush=True)
    return took
