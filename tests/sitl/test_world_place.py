"""World.place drops the samples measured before (they are not of the new pose): the next polls give
only samples stamped after it, and a ring that overran still raises (sitl/sensors/clock.py
Delivery.discard)."""

from __future__ import annotations

import numpy as np
import pytest

from sitl.world import QUAD_HOVER_POINT, World

THROTTLE = np.full(4, 0.535)


def test_the_samples_before_a_place_are_dropped_and_the_ones_after_it_delivered():
    w = World("quad", seed=2)
    w.advance(1000, THROTTLE)  # 1 s: the IMU/mocap/power rings drained into the pending rows, and written anew
    t_place = w.t_us
    w.place(QUAD_HOVER_POINT, 1350.0)
    w.advance(50, THROTTLE)
    polls = (w.poll_imu, w.poll_mocap, w.poll_power, w.poll_fc_gyro, w.poll_esc)
    stamps = [[s.t_us for s in p()] for p in polls]
    # only the new pose's: the IMU's, mocap's and power monitor's sample at t_place was measured at
    # the tick ending there (the old pose); the 1 kHz FC gyro's at t_place and the ESC's after it by
    # the tick after (docs/architecture.md "Rates"); 50 ms at 100 / 120 / 100 Hz less their latencies
    assert [s[0] for s in stamps] == [t_place + 10_000, t_place + 8_333, t_place + 10_000, t_place, t_place + 2_000]
    assert [len(s) for s in stamps] == [4, 5, 4, 50, 24]
    assert w.delivered_sensors() is not None  # nothing pending either


def test_a_place_over_a_ring_that_overran_raises():
    w = World("quad", seed=2)
    w.advance(10, THROTTLE)
    w.imu.delivery.read = w.imu.delivery.read - w.imu.ring.shape[0] - 1
    with pytest.raises(RuntimeError, match="overrun"):
        w.place(QUAD_HOVER_POINT)
