"""Steady wind and Dryden gusts: MIL-F-8785C scales, mean vector, RMS and correlation of long
seeded runs against the analytic Dryden forms, run-time settings, seeding."""

import math

import numpy as np
import pytest

from sitl.environment import wind as W

DT = 0.01  # the discretisation is exact, so statistics do not depend on the step


@pytest.fixture(scope="module")
def config():
    return W.load_wind_params()


def trace(wind, n):
    out = np.zeros((n, 3))
    for k in range(n):
        if k % 4000 == 0:
            wind.refill()
        W.wind_step(wind.state, wind.coef, wind.noise.noise)
        W.wind_velocity(wind.state, wind.coef, out[k])
    return out


def autocorrelation(x, lag):
    x = x - x.mean()
    return (x[:-lag] @ x[lag:]) / (x @ x)


def test_low_altitude_scales_at_ten_feet():
    l_uv, l_w, s_uv, s_w = W.dryden_scales(3.048, 2.0)
    k = 0.177 + 0.000823 * 10.0
    assert l_uv == pytest.approx(10.0 / k**1.2 * 0.3048)  # 23.05 m
    assert l_w == pytest.approx(3.048)
    assert (s_uv, s_w) == pytest.approx((2.0, 2.0 * k**0.4))


@pytest.mark.parametrize("direction, mean", [(0.0, (-5.0, 0.0, 0.0)), (90.0, (0.0, -5.0, 0.0)), (225.0, (3.5355, 3.5355, 0.0))])
def test_steady_wind_blows_from_its_direction(config, direction, mean):
    w = W.Wind(config, np.random.default_rng(0), DT)
    w.set(5.0, direction, 0.0)
    out = trace(w, 10)
    np.testing.assert_allclose(out, np.tile(mean, (10, 1)), atol=1e-4)


def test_gust_rms_and_correlation_match_the_dryden_forms(config):
    speed, sigma = 10.0, 1.0
    w = W.Wind(config, np.random.default_rng(11), DT, block_ticks=4000)
    w.set(speed, 0.0, sigma)
    n = 300_000  # 3000 s: ~1300 u time scales, ~10^4 w time scales
    g = trace(w, n) - np.array([-speed, 0.0, 0.0])
    u, v, wz = -g[:, 0], -g[:, 1], g[:, 2]  # u along the flow (south), v to its right (west)
    l_uv, l_w, _, s_w = W.dryden_scales(config["dryden.altitude"], sigma)
    assert u.std() == pytest.approx(sigma, rel=0.1)
    assert v.std() == pytest.approx(sigma, rel=0.1)
    assert wz.std() == pytest.approx(s_w, rel=0.05)
    t_u, t_w = l_uv / speed, l_w / speed
    # u: exponential autocorrelation exp(-tau/T); v, w: (1 - tau/(2T)) exp(-tau/T)
    assert autocorrelation(u, round(t_u / DT)) == pytest.approx(math.exp(-1), abs=0.06)
    assert autocorrelation(wz, round(t_w / DT)) == pytest.approx(0.5 * math.exp(-1), abs=0.04)
    assert autocorrelation(wz, round(2 * t_w / DT)) == pytest.approx(0.0, abs=0.04)


def test_settings_change_at_run_time_and_bad_ones_change_nothing(config):
    w = W.Wind(config, np.random.default_rng(0), DT)
    assert np.all(trace(w, 100) == 0.0)  # shipped default: calm, no gusts
    w.set(3.0, 180.0, 0.5)
    np.testing.assert_allclose(w.coef[W.C_MEAN : W.C_MEAN + 3], [3.0, 0.0, 0.0], atol=1e-12)
    assert trace(w, 1000).std(axis=0).min() > 0.01  # gusts on in every axis
    before = w.coef.copy()
    for bad in ((-1.0, 0.0, 0.0), (1.0, math.nan, 0.0), (1.0, 0.0, -0.1)):
        with pytest.raises(ValueError):
            w.set(*bad)
    assert np.array_equal(before, w.coef)


def test_same_seed_bit_identical_different_seed_differs(config):
    def run(seed):
        w = W.Wind(config, np.random.default_rng(seed), DT)
        w.set(4.0, 30.0, 1.0)
        return trace(w, 500)

    assert np.array_equal(run(5), run(5))
    assert not np.array_equal(run(5), run(6))
