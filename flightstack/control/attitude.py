"""Attitude loop (100 Hz, the IMU rate): PID on roll, pitch and yaw angle -> body torque demand.

Gains are in N m per rad (P), N m per rad s (I), N m s per rad (D), so the output is a torque
directly; the derivative uses the gyro rates (FRD body rates ~ Euler rates near level, the regime
of a position-holding multirotor and of the rigs). The yaw error is wrapped to [-pi, pi).
"""

from __future__ import annotations

import math

from numba import njit

from flightstack.bundle import FRAME_JIT

from flightstack.control.pid import PidGains, pid_step
from flightstack.types import Vec3


@njit(**FRAME_JIT)
def wrap_pi(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@njit(**FRAME_JIT)
def attitude_step(
    setpoint: Vec3,
    angles: Vec3,
    rates: Vec3,
    integ: Vec3,
    gains: tuple[PidGains, PidGains, PidGains],
    dt: float,
    hold: tuple[bool, bool, bool],
) -> tuple[Vec3, Vec3, Vec3]:
    """(torque N m, new integrators, angle errors rad) for roll, pitch, yaw."""
    e = (setpoint[0] - angles[0], setpoint[1] - angles[1], wrap_pi(setpoint[2] - angles[2]))
    tr, ir = pid_step(e[0], rates[0], integ[0], gains[0], dt, hold[0])
    tp, ip = pid_step(e[1], rates[1], integ[1], gains[1], dt, hold[1])
    ty, iy = pid_step(e[2], rates[2], integ[2], gains[2], dt, hold[2])
    return (tr, tp, ty), (ir, ip, iy), e
