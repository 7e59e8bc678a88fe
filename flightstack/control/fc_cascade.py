"""The modern flight controller's attitude cascade (ArduPilot AC_AttitudeControl / PX4 mc_att_control +
mc_rate_control, as their documentation describes them), and the one rule that tunes it.

Angle loop (100 Hz, on the attitude the IMU fuses): rate set-point = K_ang (angle error), limited
to +/-rate_max per axis (PX4 MC_*RATE_MAX; ArduPilot ATC_RATE_*_MAX).
Rate loop (500 Hz, every DShot command frame, on the FC gyro low-passed): per axis
    torque = Kp e + I + FF r_sp - Kd d,   e = r_sp - w_f,   I += Ki e dt (held while the mixer
    saturates that axis, limited to +/-imax),   d = first-order low-pass of dw_f/dt
i.e. the D term on the measurement (no set-point kick: PX4's rate controller differentiates the
gyro, after its IMU_DGYRO_CUTOFF low-pass), feed-forward on the rate set-point (PX4 MC_*RATE_FF),
integrator and output limits (MC_*R_INT_LIM; the mixer's thrust limits bound the output).

The tuning rule (design, from the airframe model only): the rate loop's plant is J s (torque to
rate) behind the motor lag 1/(tau_m s + 1), the gyro low-pass, the D-term low-pass and the loop's
transport delay (1.5 loop periods: one period of sample age plus half of the zero-order hold).
    - the PD zero cancels the motor pole: Kd = Kp tau_m;
    - the integrator corner sits a factor 5 below the crossover the loop has with the motor
      pole cancelled and nothing else lagging (Kp / J): Ki = Kp (Kp / J) / 5;
    - Kp is the largest with the phase margin target pm at crossover (bisection on the full
      open loop's frequency response), and w_c is that crossover;
    - the angle loop's gain is a fixed fraction of it: K_ang = w_c / angle_ratio.
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import numpy as np
from numba import njit

from flightstack.bundle import FRAME_JIT


class RateGains(NamedTuple):
    kp: float  # N m s/rad
    ki: float  # N m/rad
    kd: float  # N m s^2/rad
    k_ang: float  # 1/s, angle loop
    w_c: float  # rad/s, the rate loop's crossover the rule gave
    pm_deg: float  # its phase margin


def open_loop(w, kp, ki, kd, inertia, tau_m, gyro_hz, dterm_hz, delay):
    """Rate loop's open-loop frequency response at w (rad/s, array)."""
    s = 1j * np.asarray(w, dtype=float)
    wg, wd = 2 * np.pi * gyro_hz, 2 * np.pi * dterm_hz
    gyro = wg**2 / (s**2 + math.sqrt(2.0) * wg * s + wg**2)  # 2nd-order Butterworth
    ctrl = kp + ki / s + kd * s * wd / (s + wd)
    return ctrl * gyro * np.exp(-s * delay) / (inertia * s * (tau_m * s + 1.0))


def phase_deg(w, kp, ki, kd, tau_m, gyro_hz, dterm_hz, delay):
    """The open loop's phase (deg) at w, summed factor by factor (no 360-degree ambiguity)."""
    s = 1j * w
    wg, wd = 2 * np.pi * gyro_hz, 2 * np.pi * dterm_hz
    ctrl = kp + ki / s + kd * s * wd / (s + wd)  # phase within (-90, 90) deg
    gyro = np.angle(wg**2 / (s**2 + math.sqrt(2.0) * wg * s + wg**2))  # within (-180, 0] deg
    return float(np.degrees(np.angle(ctrl) + gyro - w * delay - math.pi / 2 - math.atan(tau_m * w)))


def _margin(kp, inertia, tau_m, gyro_hz, dterm_hz, delay):
    """(crossover rad/s, phase margin deg) for the rule's gains at this Kp."""
    w = np.logspace(-1, 4, 4000)
    w_c0 = kp / inertia  # the crossover if the PD zero cancelled the motor exactly and nothing lagged
    L = open_loop(w, kp, kp * w_c0 / 5.0, kp * tau_m, inertia, tau_m, gyro_hz, dterm_hz, delay)
    above = np.abs(L) >= 1.0
    if not above.any():
        return w[0], 90.0  # crossover below the grid: a gain this small is never the limit
    if above[-1]:
        return w[-1], -180.0  # no crossover within the grid: far too much gain
    k = int(np.nonzero(above)[0][-1]) + 1  # the last downward crossing
    return w[k], 180.0 + phase_deg(w[k], kp, kp * w_c0 / 5.0, kp * tau_m, tau_m, gyro_hz, dterm_hz, delay)


# every controller built (one per run in a trial or sweep) designs three axes, ~70 ms each, on the
# same airframe: the rule is a pure function of its floats, so its answers are kept
@functools.lru_cache(maxsize=64)
def design(inertia: float, tau_m: float, gyro_hz: float, dterm_hz: float, delay: float, pm_deg: float,
           angle_ratio: float) -> RateGains:
    """The rule's gains for one axis (module docstring)."""
    for name, v in (("inertia", inertia), ("tau_m", tau_m), ("delay", delay), ("angle_ratio", angle_ratio)):
        if not (v > 0.0 and math.isfinite(v)):
            raise ValueError(f"FC design: {name} = {v!r} must be positive")
    if not 10.0 <= pm_deg <= 80.0:
        raise ValueError(f"FC design: phase margin {pm_deg} deg outside 10..80")
    lo, hi = 1e-6 * inertia, 1e4 * inertia  # Kp bracket: crossover 1e-6 .. 1e4 rad/s
    for _ in range(60):
        mid = math.sqrt(lo * hi)
        if _margin(mid, inertia, tau_m, gyro_hz, dterm_hz, delay)[1] > pm_deg:
            lo = mid
        else:
            hi = mid
    kp = lo
    w_c, pm = _margin(kp, inertia, tau_m, gyro_hz, dterm_hz, delay)
    w_c0 = kp / inertia
    return RateGains(kp, kp * w_c0 / 5.0, kp * tau_m, w_c / angle_ratio, float(w_c), float(pm))


@njit(**FRAME_JIT)
def angle_step(err, k_ang, rate_max):
    """Rate set-point (rad/s) for one axis' angle error (rad)."""
    r = k_ang * err
    return -rate_max if r < -rate_max else (rate_max if r > rate_max else r)


@njit(**FRAME_JIT)
def rate_step(r_sp, w_f, d_f, integ, kp, ki, kd, ff, imax, dt, hold):
    """(torque N m, new integrator) of one axis: r_sp set-point, w_f filtered gyro rate (rad/s),
    d_f its low-passed derivative (rad/s^2); hold freezes the integrator (mixer saturated)."""
    e = r_sp - w_f
    out = kp * e + integ + ff * r_sp - kd * d_f
    if not hold:
        integ += ki * e * dt
        integ = -imax if integ < -imax else (imax if integ > imax else integ)
    return out, integ


@njit(**FRAME_JIT)
def seed_integrator(torque, r_sp, w_f, d_f, kp, kd, ff, imax):
    """The integrator that makes rate_step output `torque` now (a bumpless handover), limited."""
    i = torque - (kp * (r_sp - w_f) + ff * r_sp - kd * d_f)
    return -imax if i < -imax else (imax if i > imax else i)
