"""Attitude loop alone on a rigid rotational plant J theta'' = tau + disturbance."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flightstack.control.attitude import attitude_step, wrap_pi
from flightstack.control.pid import PidGains, pid_step

J = 0.015  # kg m^2, the dual see-saw's order of magnitude
G = PidGains(0.2, 0.1, 0.03, 0.05)
DT = 0.01


def fly(seconds, sp, theta=0.0, omega=0.0, disturbance=0.0, gains=G, tau_max=math.inf):
    integ = (0.0, 0.0, 0.0)
    hold = (False, False, False)
    trace = []
    for _ in range(int(round(seconds / DT))):
        tau, integ, _ = attitude_step((0.0, sp, 0.0), (0.0, theta, 0.0), (0.0, omega, 0.0), integ, (gains,) * 3, DT, hold)
        applied = max(-tau_max, min(tau_max, tau[1]))
        hold = (False, applied != tau[1], False)
        for _ in range(10):  # plant at 1 kHz
            omega += 1e-3 * (applied + disturbance) / J
            theta += 1e-3 * omega
        trace.append((theta, tau[1], integ[1]))
    return np.array(trace)


def test_step_response_settles():
    """0.1 rad step, soft PD gains (wn = sqrt(Kp/J) = 3.65 rad/s, zeta = Kd/(2 sqrt(Kp J)) = 0.27):
    within 5 % by 3.5 s (3/(zeta wn) = 3.0 s), overshoot exp(-pi zeta / sqrt(1 - zeta^2)) = 41 %."""
    tr = fly(5.0, 0.1, gains=PidGains(0.2, 0.0, 0.03, 0.0))
    t = np.arange(len(tr)) * DT
    assert np.all(np.abs(tr[t >= 3.5, 0] - 0.1) < 0.005)
    assert tr[:, 0].max() == pytest.approx(0.1 * 1.41, rel=0.03)


def test_integrator_rejects_constant_torque_within_its_limit():
    tr = fly(20.0, 0.0, disturbance=-0.03)
    assert abs(tr[-1, 0]) < 1e-3
    assert tr[-1, 2] == pytest.approx(0.03, rel=0.02)
    tr = fly(20.0, 0.0, disturbance=-0.2)  # beyond IMAX: integrator stops at 0.05 N m
    assert np.all(np.abs(tr[:, 2]) <= 0.05 + 1e-15) and tr[-1, 2] == pytest.approx(0.05)


def test_derivative_on_measurement_no_kick():
    out, _ = pid_step(0.1, 0.0, 0.0, PidGains(0.2, 0.0, 5.0, 0.0), DT, False)
    assert out == pytest.approx(0.02)  # Kp * step only, however large Kd
    out, _ = pid_step(0.0, 0.5, 0.0, PidGains(0.2, 0.0, 0.03, 0.0), DT, False)
    assert out == pytest.approx(-0.015)


def test_saturated_actuator_holds_integrator():
    """Torque capped at 0.01 N m against a 0.02 N m disturbance: the angle runs away, but the
    integrator, held while saturated, does not climb."""
    tr = fly(2.0, 0.0, disturbance=-0.02, tau_max=0.01)
    held = fly(2.0, 0.0, disturbance=-0.02)
    assert np.abs(tr[:, 2]).max() < 0.2 * np.abs(held[:, 2]).max()


def test_yaw_error_wraps():
    assert wrap_pi(math.radians(350) - 0.0) == pytest.approx(math.radians(-10))
    _, _, e = attitude_step((0, 0, math.pi - 0.1), (0, 0, -math.pi + 0.1), (0, 0, 0), (0, 0, 0), (G,) * 3, DT, (False,) * 3)
    assert e[2] == pytest.approx(-0.2)
