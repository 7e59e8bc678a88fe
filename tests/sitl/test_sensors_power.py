"""INA226 power monitor: 100 Hz clock, register resolution, noise, input-range saturation,
conversion latency, seeding."""

import numpy as np
import pytest

from sitl.sensors import power as P


def run(pm, n_ticks, volts, amps):
    samples = []
    for k in range(n_ticks):
        if k % 500 == 0:
            pm.refill()
            samples += pm.poll(k * 1000)
        P.power_sample(pm.state, pm.params, pm.noise.noise, pm.ring, k * 1000, volts, amps)
    return samples + pm.poll(n_ticks * 1000 + 10_000)


def make(seed=0, **overrides):
    return P.PowerMonitor(P.load_power_params(overrides=overrides), np.random.default_rng(seed))


def test_readings_over_10_s_at_register_resolution_with_noise():
    s = run(make(seed=1), 10_000, 11.1, 6.0)
    assert len(s) == 1000 and s[1].t_us == 10_000
    v = np.array([x.voltage for x in s])
    i = np.array([x.current for x in s])
    np.testing.assert_allclose(v / 1.25e-3, np.round(v / 1.25e-3), atol=1e-6)
    current_lsb = 2.5e-6 / 0.0005  # 5 mA
    np.testing.assert_allclose(i / current_lsb, np.round(i / current_lsb), atol=1e-6)
    assert v.mean() == pytest.approx(11.1, abs=3e-4)
    assert i.mean() == pytest.approx(6.0, abs=2e-3)
    quant = 1 / np.sqrt(12)
    assert v.std() == pytest.approx(np.hypot(2.5e-3, 1.25e-3 * quant), rel=0.1)
    assert i.std() == pytest.approx(np.hypot(5e-6, 2.5e-6 * quant) / 0.0005, rel=0.1)


def test_latency_is_the_conversion_time():
    pm = make()
    P.power_sample(pm.state, pm.params, pm.noise.noise, pm.ring, 0, 11.1, 1.0)
    assert pm.poll(2_199) == [] and len(pm.poll(2_200)) == 1


def test_saturates_at_the_input_ranges():
    quiet = {"ina226.bus_noise": 0.0, "ina226.shunt_noise": 0.0}
    s = run(make(**quiet), 30, 40.0, 200.0)
    assert (s[0].voltage, s[0].current) == (36.0, pytest.approx(0.08192 / 0.0005))
    s = run(make(**quiet), 30, 12.0, -200.0)
    assert s[0].current == pytest.approx(-163.84)


def test_same_seed_bit_identical_different_seed_differs():
    assert run(make(5), 1000, 11.0, 3.0) == run(make(5), 1000, 11.0, 3.0) != run(make(6), 1000, 11.0, 3.0)
