"""Rotor-speed loop on ESC telemetry (bidirectional DShot eRPM), per rotor, and its tuning rule.

The thrust target goes through the identified map T = kT w^2 to a speed target, and that through
the motor's own lag to the reference the speed should have under the static map's throttle (the
same feed-forward the load-cell loop uses); a PI on the speed's error from it adds to that throttle:
    w* = sqrt(T* / kT),   tau_m w_r' = w* - w_r,   u = ff(T*) + Kp (w_r - w) + I,   I += Ki (w_r - w) dt
with the integrator limited and frozen while the output saturates in the error's direction (two
degrees of freedom: a command moves the rotor as the feed-forward alone does, as under the bypass;
the PI acts on what departs from that). Without the reference the loop drove the speed to each
command at the bandwidth w_b rather than 1 / tau_m, and with it the rotors' yaw reaction: the
motor torque lambda i = kQ w^2 + I_r w' then reacts to a yaw command tau_z w_b times the mixer's
kQ / kT (tau_z = I_r / 2 kQ w, flightstack/control/modes_design.py yaw_lead) instead of the
bypass's tau_z / tau_m, 2.6 times what the shared attitude gains were set on: at 60 rad/s the paper
PID's yaw limit-cycled at 21 Hz (throttles 0.07 <-> 1, 40 A in calm hover against 8 A). It
holds the speed the map says, so it rejects what changes throttle -> speed (battery sag, a weak
motor, ESC spread), not what changes speed -> thrust (the air).

Rule: the motor linearised at the operating speed w0 is K_m / (tau_m s + 1) from throttle to speed,
tau_m = I_r / (lambda^2 / R + 2 kQ w0), K_m = tau_m lambda V / (R I_r). The PI's zero cancels its
pole (Ki = Kp / tau_m) and Kp = w_b tau_m / K_m puts the loop's crossover at the chosen bandwidth
w_b: the loop gain is then w_b / s, and a speed error decays as exp(-w_b t).
"""

from __future__ import annotations

import math
from typing import NamedTuple

from numba import njit

from flightstack.bundle import FRAME_JIT


class SpeedGains(NamedTuple):
    kp: float  # throttle per rad/s
    ki: float  # throttle per rad
    tau_m: float  # s
    k_m: float  # rad/s per unit throttle


def motor_model(thrust: float, kt: float, kq: float, lam: float, res: float, rotor_i: float, vbus: float):
    """(tau_m s, K_m rad/s per throttle) of the motor at the speed that makes `thrust` N."""
    w0 = math.sqrt(thrust / kt)
    tau = rotor_i / (lam * lam / res + 2.0 * kq * w0)
    return tau, tau * lam * vbus / (res * rotor_i)


def design(bandwidth: float, thrust: float, kt: float, kq: float, lam: float, res: float, rotor_i: float,
           vbus: float) -> SpeedGains:
    if not bandwidth > 0.0:
        raise ValueError(f"rotor-speed loop bandwidth {bandwidth!r} rad/s must be positive")
    tau, k_m = motor_model(thrust, kt, kq, lam, res, rotor_i, vbus)
    kp = bandwidth * tau / k_m
    return SpeedGains(kp, kp / tau, tau, k_m)


@njit(**FRAME_JIT)
def speed_target(thrust, kt):
    return math.sqrt(max(thrust, 0.0) / kt)


@njit(**FRAME_JIT)
def reference_step(w_ref, w_target, a):
    """The reference one step on: the speed target through the motor's own lag (a = 1 - exp(-dt / tau_m))."""
    return w_ref + a * (w_target - w_ref)


@njit(**FRAME_JIT)
def pi_step(e, ff, integ, kp, ki, imax, omin, omax, dt):
    """(throttle, new integrator) of a feed-forward + PI stage with clamped, conditional integration."""
    raw = ff + kp * e + integ
    u = omin if raw < omin else (omax if raw > omax else raw)
    if not ((raw >= omax and e > 0.0) or (raw <= omin and e < 0.0)):
        integ += ki * e * dt
        integ = -imax if integ < -imax else (imax if integ > imax else integ)
    return u, integ
