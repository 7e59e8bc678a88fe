"""The scheduler's rates are exact, and the lockstep runner runs every loop at them for 60 s."""

from __future__ import annotations

import pytest

from flightstack import scheduler
from flightstack.controller import FlightController
from flightstack.params.defs import make_param_table

SECONDS = 60


def test_divisors_give_exact_rates():
    ticks = SECONDS * 1_000_000 // scheduler.BASE_TICK_US
    assert sum(scheduler.due(k, scheduler.THRUST_DIV) for k in range(ticks)) == 500 * SECONDS
    assert sum(scheduler.due(k, scheduler.OUTER_DIV) for k in range(ticks)) == 100 * SECONDS
    assert scheduler.rate_hz(scheduler.THRUST_DIV) == 500.0 and scheduler.rate_hz(scheduler.OUTER_DIV) == 100.0
    assert scheduler.FRAME_US == 10_000
    with pytest.raises(ValueError):
        scheduler.rate_hz(0)


def test_sensor_clock_is_exact_integer_microseconds():
    stamps = [scheduler.sample_time_us(k, scheduler.LOADCELL_HZ) for k in range(320 * SECONDS + 1)]
    assert stamps[-1] == SECONDS * 1_000_000
    assert {b - a for a, b in zip(stamps, stamps[1:])} == {3125}


def test_lockstep_runs_each_loop_at_its_rate_for_60_s():
    from sitl.lockstep import Lockstep
    from sitl.world import World

    stamps = []

    class Recording(FlightController):
        def on_imu(self, s):
            stamps.append(s.t_us)
            super().on_imu(s)

    world = World("seesaw", seed=1)
    r = Lockstep(world, Recording("seesaw", make_param_table("seesaw")))
    t0 = r.t_us  # the world starts after taring its load cells
    r.run_until(t0 + SECONDS * 1_000_000)
    assert r.t_us == t0 + SECONDS * 1_000_000
    assert r.frames == 100 * SECONDS  # outer loops (estimator, attitude, mixer) at 100 Hz
    assert r.counts[0] == 500 * SECONDS  # thrust loops at 500 Hz
    assert r.counts[1] == 320 * SECONDS  # every load-cell round (320 Hz) filtered once
    # every 100 Hz IMU sample reached the controller once, in order, on its exact clock (the last
    # few are still in flight behind the IMU's latency)
    assert stamps == [stamps[0] + k * 10_000 for k in range(len(stamps))]
    assert 100 * SECONDS - 10 <= len(stamps) <= 100 * SECONDS
