"""The battery's one counting step (flightstack/health/battery.py count_step): the charge it
integrates against the analytic integral of a known current, the same step in both of its callers
(BatteryMonitor.count, and sitl/quiet.py's compiled run over the power ring), bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from flightstack.health import battery as bt
from flightstack.health.params import HEALTH_PARAMS
from flightstack.params.table import ParamTable
from flightstack.types import PowerSample
from sitl import quiet
from sitl.sensors.clock import STAMP
from sitl.sensors.power import RING_COLS, RING_I, RING_V

# a current ramp I(t) = A0 + SLOPE t on stamps at uneven intervals, one stamp repeated (its sample
# counts no interval): the trapezoid is exact on a ramp, so the charge is A0 T + SLOPE T^2 / 2
A0, SLOPE = 4.0, 0.5  # A, A/s
STEPS_US = [10_000, 7_000, 13_000, 0, 10_000, 25_000, 1_000] * 40


def _samples(voltage: float = 11.1) -> list[PowerSample]:
    t, out = 2_000_000, []
    for dt in [0] + STEPS_US:
        t += dt
        out.append(PowerSample(t, voltage, A0 + SLOPE * (t - 2_000_000) * 1e-6))
    return out


def _params(**values) -> ParamTable:
    p = ParamTable(HEALTH_PARAMS)
    p.update(values)
    return p


def test_the_count_is_the_integral_of_the_current():
    samples = _samples()
    span_s = (samples[-1].t_us - samples[0].t_us) * 1e-6
    analytic_mah = (A0 * span_s + SLOPE * span_s**2 / 2.0) / 3.6  # A s -> mAh
    m = bt.BatteryMonitor(_params(BATT_CAPACITY=1300.0))
    for s in samples:
        m.count(s)
    st = m.state
    print(f"{span_s:.2f} s of the ramp: {st.consumed_mah:.6f} mAh counted, {analytic_mah:.6f} analytic")
    assert st.consumed_mah == pytest.approx(analytic_mah, rel=1e-12)
    assert (st.t_us, st.voltage, st.current) == (samples[-1].t_us, 11.1, samples[-1].current)
    assert m.last == samples[-1]
    assert st.remaining_pct == round(100.0 * (1.0 - analytic_mah / 1300.0))


def _quiet_count(samples: list[PowerSample], p: ParamTable) -> tuple[np.ndarray, int]:
    """The quiet run's count over a power ring holding `samples`: its count array, and the row it
    stopped at (len(samples) if none set the verdict)."""
    ring = np.zeros((len(samples), RING_COLS))
    for r, s in enumerate(samples):
        ring[r, STAMP], ring[r, RING_V], ring[r, RING_I] = s.t_us, s.voltage, s.current
    q = np.zeros(quiet.Q_LEN)
    q[quiet.Q_COUNT : quiet.Q_COUNT + bt.C_LEN] = bt.BatteryMonitor(p).counts
    q[quiet.Q_LOW_V], q[quiet.Q_TIMER] = p["BATT_LOW_VOLT"], p["BATT_LOW_TIMER"]
    q[quiet.Q_CAP], q[quiet.Q_LOW_MAH] = p["BATT_CAPACITY"], p["BATT_LOW_MAH"]
    end = 0
    count = q[quiet.Q_COUNT : quiet.Q_COUNT + bt.C_LEN]
    while end < len(samples) and quiet._battery(count, q, ring, end, end + 1):
        end += 1
    return count, end


@pytest.mark.parametrize("limits, verdict", [({}, bt.NOT_LOW),
                                             ({"BATT_LOW_VOLT": 11.5, "BATT_LOW_TIMER": 0.5}, bt.LOW_VOLTAGE),
                                             ({"BATT_CAPACITY": 20.0, "BATT_LOW_MAH": 17.0}, bt.LOW_CHARGE)])
def test_the_monitor_and_the_quiet_run_count_alike(limits, verdict):
    """Sample by sample the two callers leave the same count array, bit for bit; the quiet run
    stops at the sample whose count sets the monitor's verdict (after BATT_LOW_TIMER below the
    voltage; once less than BATT_LOW_MAH is left: 3 mAh drawn at ~4.1 A, ~2.6 s)."""
    p = _params(**{"BATT_CAPACITY": 1300.0, **limits})
    samples = _samples()
    counts, stop = _quiet_count(samples, p)
    m = bt.BatteryMonitor(p)
    for k, s in enumerate(samples):
        m.count(s)
        if m.low:
            break
    assert int(m.counts[bt.C_LOW]) == verdict
    assert counts.tobytes() == m.counts.tobytes()
    if verdict == bt.NOT_LOW:
        assert stop == len(samples) and not m.low
        return
    assert stop == k < len(samples) - 1
    late_s = (samples[k].t_us - samples[0].t_us) * 1e-6
    print(f"verdict {m.state.low_reason!r} at {late_s:.3f} s")
    if verdict == bt.LOW_VOLTAGE:  # below from the first sample: the first at least BATT_LOW_TIMER later
        assert late_s >= 0.5 > (samples[k - 1].t_us - samples[0].t_us) * 1e-6
        assert m.state.low_reason == "voltage 11.10 V below 11.50 V"
    else:
        assert m.counts[bt.C_MAH] > 3.0 > m.counts[bt.C_MAH] - 0.5 * (samples[k - 1].current + samples[k].current) \
            * (samples[k].t_us - samples[k - 1].t_us) * 1e-6 / 3.6
        assert m.state.low_reason == "17 mAh left, below 17 mAh"
