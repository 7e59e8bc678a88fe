"""Battery monitor: charge drawn (the power monitor's current integrated, as ArduPilot counts mAh),
remaining capacity, and the low-battery verdict (ArduCopter's BATT_LOW_VOLT for BATT_LOW_TIMER, or
BATT_LOW_MAH remaining), latched once reached.

The count is one compiled step (`count_step`) on a small state array: the monitor calls it for
every power sample, and the SITL's quiet frames (sitl/quiet.py) call it on a copy of the monitor's
array inside their compiled run and write the copy back, so both count with the same arithmetic."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from flightstack.params import ParamTable
from flightstack.types import PowerSample

# the count's state (float64, `BatteryMonitor.counts`): the last sample's stamp (us, -1 before the
# first), current (A) and voltage (V); the charge drawn (mAh); since when the voltage is below
# BATT_LOW_VOLT (us, -1: it is not); the low verdict (latched)
C_T, C_I, C_V, C_MAH, C_BELOW, C_LOW = range(6)
C_LEN = 6
NOT_LOW, LOW_VOLTAGE, LOW_CHARGE = 0, 1, 2  # the verdict: none, BATT_LOW_VOLT for BATT_LOW_TIMER, BATT_LOW_MAH left


@njit(cache=True)
def count_step(c, t_us, voltage, current, low_v, low_timer, capacity, low_mah):
    """A power sample (stamp us, V, A) into the count c (C_*) with the limits BATT_LOW_VOLT (V),
    BATT_LOW_TIMER (s), BATT_CAPACITY and BATT_LOW_MAH (mAh): the charge by the trapezoid over the
    interval since the last sample (none for a sample not after it), the verdict latched once
    reached. Returns the verdict this sample set (NOT_LOW if none)."""
    if c[C_T] >= 0.0 and t_us > c[C_T]:
        # trapezoid over the interval, A s -> mAh
        c[C_MAH] += 0.5 * (c[C_I] + current) * (t_us - np.int64(c[C_T])) * 1e-6 / 3.6
    c[C_T], c[C_I], c[C_V] = t_us, current, voltage
    found = NOT_LOW
    if low_v > 0.0 and 0.0 < voltage < low_v:
        if c[C_BELOW] < 0.0:
            c[C_BELOW] = t_us
        if c[C_LOW] == NOT_LOW and (t_us - np.int64(c[C_BELOW])) * 1e-6 >= low_timer:
            found = LOW_VOLTAGE
    else:
        c[C_BELOW] = -1.0
    if c[C_LOW] == NOT_LOW and found == NOT_LOW and capacity > 0.0 and low_mah > 0.0 and capacity - c[C_MAH] < low_mah:
        found = LOW_CHARGE
    if found != NOT_LOW:
        c[C_LOW] = found
    return found


@dataclass(frozen=True, slots=True)
class BatteryState:
    t_us: int
    voltage: float  # V
    current: float  # A
    consumed_mah: float  # mAh drawn since boot
    remaining_pct: int  # 0..100, -1 when the capacity is unknown (BATT_CAPACITY = 0)
    low: bool  # latched
    low_reason: str  # "" until low


class BatteryMonitor:
    def __init__(self, params: ParamTable) -> None:
        self.params = params
        self._p = params.floats  # read for every power sample
        # the count (C_*), count_step's: sitl/quiet.py counts on a copy of it and writes that back
        self.counts = np.array([-1.0, 0.0, 0.0, 0.0, -1.0, NOT_LOW])
        self._reason = ""

    def update(self, s: PowerSample) -> BatteryState:
        self.count(s)
        return self.state

    def count(self, s: PowerSample) -> None:
        """`update` without building the state (the SITL's intake, every frame)."""
        p = self._p
        low_v, cap, low_mah = p["BATT_LOW_VOLT"], p["BATT_CAPACITY"], p["BATT_LOW_MAH"]
        # int and float: one compiled specialisation whatever number types the sample carries
        found = count_step(self.counts, int(s.t_us), float(s.voltage), float(s.current), low_v, p["BATT_LOW_TIMER"],
                           cap, low_mah)
        if found == LOW_VOLTAGE:
            self._reason = f"voltage {s.voltage:.2f} V below {low_v:.2f} V"
        elif found == LOW_CHARGE:
            self._reason = f"{cap - float(self.counts[C_MAH]):.0f} mAh left, below {low_mah:.0f} mAh"

    @property
    def low(self) -> bool:
        """The latched low verdict (`state.low`, without building the state)."""
        return bool(self._reason)

    @property
    def last(self) -> PowerSample | None:
        """The newest sample counted (None before the first)."""
        t, i, v = self.counts[C_T : C_V + 1].tolist()
        return None if t < 0.0 else PowerSample(int(t), v, i)

    @property
    def state(self) -> BatteryState:
        t, i, v, mah = self.counts[: C_MAH + 1].tolist()
        cap = float(self.params["BATT_CAPACITY"])
        remaining = -1 if cap <= 0.0 else int(round(min(max(100.0 * (1.0 - mah / cap), 0.0), 100.0)))
        return BatteryState(max(int(t), 0), v, i, mah, remaining, bool(self._reason), self._reason)
