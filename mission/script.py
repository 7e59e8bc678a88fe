"""The one script a trial flies, whichever way the vehicle is reached (MAVLink or in-process).

Every step waits on simulated time, never on the wall clock, and the timeline is absolute: arm at
ARM_AT_US, the first disturbance at FIRST_START_US, each next one the moment the last run ends.
Each group of commands is sent while the SITL holds its clock (SIM_HOLD_AT) at a chosen instant,
and the next hold is what releases it, so every command takes effect at exactly that instant
over a socket as in process, and both ways meet the same turbulence and sensor noise. The SITL
starts a SIM_*_SEQ disturbance on the first whole 100 ms after the set arrives and announces it;
the script holds SLOT_MARGIN_US before the instant it wants and sends the set there.
"""

from __future__ import annotations

from typing import Callable, Protocol as Interface

from mission import modes
from mission.protocols import HOVER_ALT_M, OPEN_LOOP, Protocol
from mission.record import Record

ARM_AT_US = 10_000_000  # chosen: leaves a ground station time to connect while the SITL's clock runs
FIRST_START_US = 18_000_000  # chosen: 8 s after arming to level the rig or take off and settle
SLOT_US = 100_000  # the SITL's start alignment (sitl.process.SCHEDULE_ALIGN_US)
SLOT_MARGIN_US = 90_000  # send a start this long before the slot wanted (< SLOT_US)
TAIL_US = 200_000  # telemetry past the last run's window, so every stream covers all of it
HOLD = "SIM_HOLD_AT"  # the SITL's clock hold (sitl.process)


class Vehicle(Interface):
    """What the script needs of a vehicle; both implementations speak ArduCopter semantics."""

    def set_param(self, name: str, value: float) -> None: ...
    def set_mode(self, name: str) -> None: ...
    def arm(self) -> None: ...
    def takeoff(self, alt_m: float) -> None: ...
    def run_until(self, t_us: int) -> None: ...
    def wait_start(self, k: int) -> int: ...  # the k-th announced disturbance start (0-based), us
    def wait_disarmed(self) -> None: ...
    def record(self, mode: str, starts_us: tuple[int, ...]) -> Record: ...


# the parameters per mode (mission/modes.py); the open-loop runs pin the output (TFB_OUT_MIN =
# TFB_OUT_MAX) under the classic stack, any mode would do
MODE_PARAMS = {**modes.PARAMS, OPEN_LOOP: modes.PARAMS["classic"]}


def mode_params(mode: str) -> dict[str, float]:
    if mode not in MODE_PARAMS:
        raise ValueError(f"{mode!r}: modes are {', '.join(modes.NAMES)}")
    return MODE_PARAMS[mode]


def tfb_value(mode: str) -> int:
    """TFB_ENABLE of a mode (1: load cell or the ESC loops, 0: bypass)."""
    return mode_params(mode)["TFB_ENABLE"]


def check_timeline(protocol: Protocol) -> None:
    """ValueError if the script cannot sequence this trial's runs back to back on the start slots."""
    run_us = round(protocol.run_s * 1e6)
    if run_us % SLOT_US:
        raise ValueError(f"{protocol.name}: a run of {run_us * 1e-6:g} s does not end on a {SLOT_US * 1e-6:g} s start slot "
                         f"(the {protocol.disturbance}'s durations must add up to whole {SLOT_US // 1000} ms)")


def fly(v: Vehicle, protocol: Protocol, mode: str, runs: int, on_run: Callable[[int], None] = lambda k: None,
        params: dict | None = None) -> Record:
    """Level the rig or take off, run `runs` disturbances back to back, land; the record of it all.
    `params` (flight-stack NAME: value) are set first, before arming."""
    check_timeline(protocol)
    run_us = round(protocol.run_s * 1e6)
    fan = protocol.disturbance == "fan"
    seq = ("SIM_FAN_SEQ", 1) if fan else ("SIM_PLATE_SEQ", runs)  # the plate's cycles all follow from one set, as the paper's did
    sends = range(runs) if fan else range(1)
    end_us = FIRST_START_US + runs * run_us + TAIL_US
    holds = [ARM_AT_US, *(FIRST_START_US + k * run_us - SLOT_MARGIN_US for k in sends), end_us]
    # the mode's parameters before the clock runs: an in-process vehicle's has not; a MAVLink job's
    # vehicle has them on its command line already (mission/trial_vehicle.py `over_mavlink`'s `first`),
    # so this set lands as a repeat of the same values, wherever its clock is by then
    for name, value in mode_params(mode).items():
        v.set_param(name, value)
    v.set_param(HOLD, holds[0] * 1e-6)
    starts: list[int] = []
    for i, at in enumerate(holds):
        v.run_until(at)  # the SITL holds here: what follows takes effect at `at`, to the microsecond
        if i == 0:
            for name, value in (params or {}).items():  # during the hold: in effect from ARM_AT_US either way
                v.set_param(name, value)
            v.set_mode("GUIDED" if protocol.flight else "STABILIZE")
            v.arm()
            if protocol.flight:
                v.takeoff(HOVER_ALT_M)
        elif at < end_us:
            v.set_param(*seq)
        elif protocol.flight:
            v.set_mode("LAND")
        v.set_param(HOLD, holds[i + 1] * 1e-6 if i + 1 < len(holds) else 0.0)  # run on to the next hold
        if 0 < i < len(holds) - 1:
            starts.append(v.wait_start(i - 1))
            if i > 1:
                on_run(i - 2)
    if not fan:  # the plate's later cycles follow its first back to back
        starts += [starts[0] + k * run_us for k in range(1, runs)]
    on_run(runs - 1)
    if protocol.flight:
        v.wait_disarmed()
    return v.record(mode, tuple(starts))

