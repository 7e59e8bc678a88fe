"""Motor, ESC and battery: the paper's rotor equation, a PWM ESC, a battery with internal resistance.

Motor (paper, eq. 7):  (lambda/R) V = I_R wdot + (lambda^2/R) w + Q,  current I = (V - lambda w)/R,
so the motor torque lambda I drives the rotor against its aerodynamic torque Q (the paper's kQ w^2
in calm hover; with the inflow, sitl.physics.rotor.aero_torque), the same torque reacting on the
airframe. ESC: the averaged model of a PWM bridge, V_motor = throttle * V_bus and battery current
throttle * I (power in = power out), e.g. Mohan, Undeland, Robbins, "Power Electronics", ch. 7.
Battery: V_bus = EMF - R_int * I_batt. With the ESC model this is linear in V_bus, solved exactly.
"""

from __future__ import annotations

from numba import njit

from sitl.fastmath import FASTMATH
from sitl.physics.layout import P_EMF, P_IR, P_LAMBDA, P_RES, P_RINT, X_OMEGA


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def bus_voltage(p, throttle, x, n):
    """V_bus for throttles throttle[:n] and the rotor speeds (rad/s) of state x (x[X_OMEGA:][:n];
    read in place: a slice would cost the compiled tick a reference count)."""
    r = p[P_RINT] / p[P_RES]
    num = p[P_EMF]
    den = 1.0
    for i in range(n):
        num += r * p[P_LAMBDA] * throttle[i] * x[X_OMEGA + i]
        den += r * throttle[i] * throttle[i]
    return num / den


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def motor_current(p, volts, omega):
    return (volts - p[P_LAMBDA] * omega) / p[P_RES]


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def rotor_accel(p, volts, omega, drag):
    """wdot (rad/s^2) of a rotor at `omega` driven with `volts` against the aerodynamic torque
    `drag` (N m; sitl.physics.rotor.aero_torque, kQ w^2 in calm hover)."""
    return (p[P_LAMBDA] * motor_current(p, volts, omega) - drag) / p[P_IR]
