"""Static thrust map: the steady-state inverse of the paper's motor + rotor model in calm air.

Motor (paper):  (lambda/R) V = I_R dw/dt + (lambda^2/R) w + kQ w^2
Rotor (paper):  T = kT w^2 - kc w dv,  with dv = 0 in calm air at rest.
In steady state dw/dt = 0, so the voltage that holds thrust T is
    w = sqrt(T / kT),   V = lambda w + (R kQ / lambda) w^2
and the ESC throttle is V / V_bus (PWM duty cycle times bus voltage). The constants are the flight
stack's own identification (MOT_ parameters), never the simulated world's files.
"""

from __future__ import annotations

import math

from numba import njit

from flightstack.bundle import FRAME_JIT


@njit(**FRAME_JIT)
def throttle_for_thrust(thrust, kt, kq, lam, res, vbus):
    """Throttle (0..1, unclipped) that holds `thrust` N in steady state, calm air."""
    if thrust <= 0.0:
        return 0.0
    w = math.sqrt(thrust / kt)
    return (lam * w + res * kq / lam * w * w) / vbus


@njit(**FRAME_JIT)
def throttle_slope(thrust, kt, kq, lam, res, vbus):
    """d throttle / d thrust of the static map at `thrust` (> 0), 1/N."""
    w = math.sqrt(thrust / kt)
    dw_dt = 1.0 / (2.0 * kt * w)
    return (lam + 2.0 * res * kq / lam * w) * dw_dt / vbus


@njit(**FRAME_JIT)
def thrust_for_throttle(throttle, kt, kq, lam, res, vbus):
    """Inverse of `throttle_for_thrust`: steady-state thrust at a throttle (for tests and checks)."""
    if throttle <= 0.0:
        return 0.0
    c = res * kq / lam
    v = throttle * vbus
    w = (-lam + math.sqrt(lam * lam + 4.0 * c * v)) / (2.0 * c)
    return kt * w * w
