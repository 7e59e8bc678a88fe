"""Motor + ESC + battery against the paper's rotor equation, solved analytically."""

import math

import numpy as np
import pytest

from sitl.physics import layout as L
from sitl.physics.plant import Plant
from sitl.physics.vehicle import load_vehicle

STIFF_BUS = {"battery.internal_resistance": 0.0}  # V_motor = throttle * EMF exactly


def locked_rig(overrides=None):
    return Plant(load_vehicle("seesaw", lock_level=True, overrides=overrides), np.random.default_rng(1))


def steady_speed(p, volts):
    """Root of kQ w^2 + (lambda^2/R) w - (lambda/R) V = 0."""
    a, b, c = p[L.P_KQ], p[L.P_LAMBDA] ** 2 / p[L.P_RES], -p[L.P_LAMBDA] / p[L.P_RES] * volts
    return (-b + math.sqrt(b * b - 4 * a * c)) / (2 * a)


@pytest.mark.parametrize("throttle", [0.2, 0.5, 0.9])
def test_steady_speed_matches_formula(throttle):
    plant = locked_rig(STIFF_BUS)
    plant.run(1500, [throttle, throttle])  # > 30 time constants
    w = steady_speed(plant.p, throttle * plant.p[L.P_EMF])
    assert plant.x[L.X_OMEGA] == pytest.approx(w, rel=1e-9)


def test_small_step_follows_linearised_time_constant():
    plant = locked_rig(STIFF_BUS)
    p = plant.p
    v0, dv = 0.5 * p[L.P_EMF], 0.005 * p[L.P_EMF]
    w0 = steady_speed(p, v0)
    w1 = steady_speed(p, v0 + dv)
    plant.x[L.X_OMEGA : L.X_OMEGA + 2] = w0
    tau = p[L.P_IR] / (p[L.P_LAMBDA] ** 2 / p[L.P_RES] + 2 * p[L.P_KQ] * w0)
    trace = []
    for _ in range(200):
        plant.run(1, [0.505, 0.505])
        trace.append(plant.x[L.X_OMEGA])
    t = np.arange(1, 201) * 1e-3
    expected = w1 - (w1 - w0) * np.exp(-t / tau)
    # a 1 % voltage step stays in the linear range: the response is the first-order lag to 1 %
    assert np.max(np.abs(np.array(trace) - expected)) < 0.01 * (w1 - w0)
    assert 0.02 < tau < 0.08  # small-motor class: tens of ms


def test_battery_sags_under_load_as_ohms_law():
    plant = locked_rig()
    plant.run(1500, [0.8, 0.8])
    p, b = plant.p, plant.b
    assert b[L.B_CURR] > 1.0
    assert b[L.B_VOLT] == pytest.approx(p[L.P_EMF] - p[L.P_RINT] * b[L.B_CURR], rel=1e-12)
    # ESC power balance: battery current = sum throttle * motor current
    assert b[L.B_CURR] == pytest.approx(0.8 * plant.a[:, L.A_CURRENT].sum(), rel=1e-12)
