"""The one script a trial flies, whichever way the vehicle is reached (MAVLink or in-process).

Every step waits on simulated time, never on the wall clock, and the disturbance instants are the
ones the vehicle announces, so both ways fly the same protocol on the same simulated timeline.
"""

from __future__ import annotations

from typing import Callable, Protocol as Interface

from mission.protocols import HOVER_ALT_M, LEAD_IN_S, Protocol
from mission.record import Record

ARM_AT_US = 1_000_000  # chosen: sensors delivering and load cells tared before arming


class Vehicle(Interface):
    """What the script needs of a vehicle; both implementations speak ArduCopter semantics."""

    def now_us(self) -> int: ...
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
    v.set_param("TFB_ENABLE", tfb_value(mode))
    v.run_until(ARM_AT_US)
    if protocol.flight:
        v.set_mode("GUIDED")
        v.arm()
        v.takeoff(HOVER_ALT_M)
    else:
        v.set_mode("STABILIZE")
        v.arm()
    v.run_until(round(LEAD_IN_S * 1e6))
    run_us = round(protocol.run_s * 1e6)
    if protocol.disturbance == "plate":
        v.set_param("SIM_PLATE_SEQ", runs)  # the plate's cycles run back to back, as the paper's
    starts: list[int] = []
    for k in range(runs):
        if protocol.disturbance == "fan":
            v.set_param("SIM_FAN_SEQ", 1)
            starts.append(v.wait_start(k))
        else:  # one announcement for all cycles; cycle k starts k cycle lengths later
            starts.append(v.wait_start(0) + k * run_us)
        v.run_until(starts[-1] + run_us)
        on_run(k)
    if protocol.flight:
        v.set_mode("LAND")
        v.wait_disarmed()
    return v.record(mode, tuple(starts))
