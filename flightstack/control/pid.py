"""One PID axis for the outer loops: derivative on the measurement, clamped conditional integrator.

The derivative acts on the measured rate (gyro rate, Kalman velocity), never on the error, so a
set-point step gives no derivative kick, and no differentiation of noisy samples is needed. The
state is the integrator alone, passed in and returned: the function is pure. Compiled (numba), so
the compiled outer frame (flightstack/control/outer.py) calls it without Python in between.
"""

from __future__ import annotations

from typing import NamedTuple

from numba import njit

from flightstack.bundle import FRAME_JIT


class PidGains(NamedTuple):
    kp: float
    ki: float
    kd: float
    imax: float  # integrator clamp, output units


@njit(**FRAME_JIT)
def pid_step(error: float, rate: float, integ: float, g: PidGains, dt: float, hold: bool) -> tuple[float, float]:
    """(output, new integrator). `rate` is d(measurement)/dt minus any set-point rate; `hold` freezes
    the integrator (the actuator downstream is saturated), which is how wind-up is prevented."""
    out = g.kp * error + integ - g.kd * rate
    if not hold:
        integ += g.ki * error * dt
        integ = -g.imax if integ < -g.imax else (g.imax if integ > g.imax else integ)
    return out, integ
