"""The one script a trial flies, whichever way the vehicle is reached (MAVLink or in-process).

Every step waits on simulated time, never on the wall clock, and the timeline is absolute: arm at
ARM_AT_US, the first disturbance at FIRST_START_US, each next one the moment the last run ends.
The SITL starts a SIM_*_SEQ disturbance on the first whole 100 ms after the set arrives and
announces the instant, so the script sends each set SLOT_MARGIN_US before the instant it wants:
a ground station that answers within that margin of simulated time gets exactly that instant,
as the in-process way always does, and both meet the same turbulence and sensor noise.
"""

from __future__ import annotations

from typing import Callable, Protocol as Interface

from mission.protocols import HOVER_ALT_M, Protocol
from mission.record import Record

ARM_AT_US = 10_000_000  # chosen: leaves a ground station time to connect while the SITL's clock runs
FIRST_START_US = 18_000_000  # chosen: 8 s after arming to level the rig or take off and settle
SLOT_US = 100_000  # the SITL's start alignment (sitl.process.SCHEDULE_ALIGN_US)
SLOT_MARGIN_US = 90_000  # send a start this long before the slot wanted (< SLOT_US)
TAIL_US = 200_000  # telemetry past the last run's window, so every stream covers all of it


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


def tfb_value(mode: str) -> int:
    if mode not in ("thrust", "classic"):
        raise ValueError(f"{mode!r}: modes are thrust (TFB_ENABLE=1) and classic (TFB_ENABLE=0)")
    return 1 if mode == "thrust" else 0


def fly(v: Vehicle, protocol: Protocol, mode: str, runs: int, on_run: Callable[[int], None] = lambda k: None) -> Record:
    """Level the rig or take off, run `runs` disturbances back to back, land; the record of it all."""
    run_us = round(protocol.run_s * 1e6)
    if run_us % SLOT_US:
        raise ValueError(f"{protocol.name}: a run of {run_us} us does not end on a {SLOT_US} us start slot")
    v.set_param("TFB_ENABLE", tfb_value(mode))
    v.run_until(ARM_AT_US)
    if protocol.flight:
        v.set_mode("GUIDED")
        v.arm()
        v.takeoff(HOVER_ALT_M)
    else:
        v.set_mode("STABILIZE")
        v.arm()
    fan = protocol.disturbance == "fan"
    starts: list[int] = []
    for k in range(runs):
        wanted = starts[-1] + run_us if starts else FIRST_START_US  # back to back: the next as the last ends
        sends = fan or k == 0  # the plate's cycles all follow from its one set, as the paper's did
        v.run_until(wanted - (SLOT_MARGIN_US if sends else 0))
        if k:
            on_run(k - 1)
        if sends:
            v.set_param(*(("SIM_FAN_SEQ", 1) if fan else ("SIM_PLATE_SEQ", runs)))
            starts.append(v.wait_start(k if fan else 0))
        else:
            starts.append(wanted)
    v.run_until(starts[-1] + run_us + TAIL_US)
    on_run(runs - 1)
    if protocol.flight:
        v.set_mode("LAND")
        v.wait_disarmed()
    return v.record(mode, tuple(starts))
