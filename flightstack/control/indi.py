"""Incremental nonlinear dynamic inversion of the attitude (Smeur, Chu & de Croon, JGCD 2016; with
rotor-speed actuator feedback as Tal & Karaman, IEEE T-CST 2021), and its tuning rule.

Per axis at the loop rate, with the same low-pass H(s) on the gyro rate and on the torque the
rotors make (from each rotor's measured speed through the identified kT map and the mixer's
geometry), so that both describe the same instant:
    alpha_f = d/dt H[w]                      (angular acceleration from the filtered gyro)
    tau_f   = H[tau(rotor speeds)]           (the torque acting on the body, filtered alike)
    nu      = K_w (K_eta (angle error) - H[w])   (the angular acceleration wanted)
    tau     = tau_f + J (nu - alpha_f)       (the increment that makes the body accelerate as nu)
Any torque the model misses (a rotor in the fan's inflow, a hub moment, the pendulum of a rig)
shows in alpha_f at once and is taken out within the actuator and filter lag, without a model of
it and without a load cell. The inversion assumes the body obeys J w' = tau, so the loop reduces to
w' = nu behind the actuator lag: the design closes w'' = K_w (K_eta e - w) on that.

The yaw axis inverts J / yaw_lead at the measured rotor speed: the torque a yaw increment makes
leads the motor (yaw_lead below). With J, the loop round the speed-based torque tau_f had the gain
yaw_lead H and limit-cycled at 43 Hz (throttles 0.29 <-> 0.94, 32 A in calm hover against 8 A).

Rule: the rate loop's crossover sits at the actuator bandwidth, K_w = 1 / tau_m (the inverted
plant is 1/s behind the motor lag 1/(tau_m s + 1): 45 deg of phase margin from that lag, less the
filter's residual lag), and the angle loop a fixed factor below it, K_eta = K_w / ratio.
"""

from __future__ import annotations

from typing import NamedTuple

from numba import njit

from flightstack.bundle import FRAME_JIT


class IndiGains(NamedTuple):
    k_rate: float  # K_w, 1/s
    k_angle: float  # K_eta, 1/s


def design(tau_m: float, ratio: float) -> IndiGains:
    if not (tau_m > 0.0 and ratio > 0.0):
        raise ValueError(f"INDI design: tau_m {tau_m!r} and ratio {ratio!r} must be positive")
    k_rate = 1.0 / tau_m
    return IndiGains(k_rate, k_rate / ratio)


@njit(**FRAME_JIT)
def yaw_lead(w, lam, kq, res):
    """The yaw control effectiveness above the motor pole over the steady one, at rotor speed w rad/s.
    A rotor reacts on the body with its motor torque lambda i = kQ w^2 + I_r w', which follows the
    throttle at once (Smeur, Chu & de Croon's yaw effectiveness G1 + G2 d/dt, G2 the rotors'
    inertia), so a torque increment asked of the mixer as kQ / kT per N makes tau_z / tau_m times
    that: tau_z = I_r / (2 kQ w), tau_m = I_r / (lambda^2 / R + 2 kQ w), their ratio
    1 + lambda^2 / (2 kQ R w) (quad hover 7.9; it grows as the rotors slow)."""
    return 1.0 + lam * lam / (2.0 * kq * res * w)


@njit(**FRAME_JIT)
def indi_step(err, w_f, alpha_f, tau_f, inertia, k_rate, k_angle):
    """Torque (N m) of one axis: err angle error (rad), w_f filtered rate (rad/s), alpha_f its
    derivative (rad/s^2), tau_f the filtered torque the rotors make (N m)."""
    nu = k_rate * (k_angle * err - w_f)
    return tau_f + inertia * (nu - alpha_f)
