"""Power-based thrust estimate (Bangura, Lim, Kim & Mahony, ICRA 2014 'Aerodynamic power control for
multirotor aerial vehicles'; Bangura & Mahony, IEEE T-RO 2017 'Thrust control for multirotor aerial
vehicles'), per rotor, from the ESC's speed, current and voltage telemetry.

Aerodynamic power from the motor's electrical side (mechanical power less the rotor's own
acceleration), over one reply interval dt:
    i_m = i_esc / u                      (winding current from the ESC's DC-side current: PWM averaging,
                                          u the throttle the reply's current was made under, the one
                                          before the last command; a zero reading, which the unsigned
                                          telemetry gives for a braking current, is the bound i <= 0,
                                          filled with the motor equation's (u V - lambda w) / R)
    P_a = (lambda (i_m + lambda w' dt / 2R) - I_r w') w
w' the speed's difference over the interval, so its torque is the interval's mean: the current, a
reply's end value, is brought to the interval's mean (at a held throttle it falls by (lambda / R) dw
as the back-EMF rises), and w is the interval's middle speed. These alignments matter because the
inversion below turns 1 % of power into -1.4 % of thrust at constant speed (and 1 % of speed into
+6 %): the end-of-interval current alone made the estimate lead the thrust by ~11 ms in a
throttle step, and the loop missed its design (tests/flightstack/test_modes_laws.py).
Momentum theory ties the induced part of it to thrust and the inflow v through the disc, and the
blade-element thrust is linear in that inflow (the paper's eq. 4 form, kc its slope):
    P_a - P_0(w) = T v,      T = (kT + kc g) w^2 - kc w v,      g = v_h / w = sqrt(kT / (2 rho A))
with P_0(w) = (kQ - kT g) w^3 the profile power (what the static stand's kQ leaves after the
hover's ideal induced power kT g w^3). Eliminating T gives kc w v^2 - (kT + kc g) w^2 v + (P_a - P_0) = 0;
its smaller root is the inflow that connects to hover (v = g w at P_a = kQ w^3, where T = kT w^2),
and T follows. A rising inflow at the same speed (a climb, the air of a fan from below read as a
descent of the air) shows as a change of power at that speed, which the estimate turns into thrust.

The loop regulates the estimate as the load-cell loop regulates its measurement: u = ff(T*) +
Kp (T* - T_f) + I, T_f the estimate low-passed. Rule: with the estimate fast (its low-pass well
above the loop), the plant from throttle to thrust is dT/du / (tau_m s + 1); the PI's zero cancels
the motor pole (Ki = Kp / tau_m) and Kp = w_b tau_m / (dT/du) puts crossover at the bandwidth w_b.
"""

from __future__ import annotations

import math

from numba import njit

from flightstack.bundle import FRAME_JIT


@njit(**FRAME_JIT)
def winding_current(i_esc, throttle, vbus, omega, lam, res):
    """A: the motor's winding current from the ESC's DC-side current at the throttle it was made
    under. The telemetry cannot report a negative (braking) current, so a zero reading is a bound,
    i <= 0: the winding current is then the motor equation's, (u V - lambda w) / R, at most 0."""
    if i_esc <= 0.0:
        return min((throttle * vbus - lam * omega) / res, 0.0)
    return i_esc / max(throttle, 0.02)  # below 2 % throttle the DC current says nothing


@njit(**FRAME_JIT)
def aero_power(omega, i_m, wdot, lam, rotor_i, res, interval):
    """W: aerodynamic power of one rotor from its speed, its winding current at the end of a reply
    interval (s) and its acceleration over that interval (the speed's difference): the current
    over the interval is i_m + (lambda / 2R) w' interval, since at a held throttle it falls by
    (lambda / R) dw as the back-EMF rises (module docstring)."""
    i_mean = i_m + lam / (2.0 * res) * wdot * interval
    return (lam * i_mean - rotor_i * wdot) * omega


@njit(**FRAME_JIT)
def thrust_from_power(omega, p_aero, kt, kq, kc, vh_gain):
    """N: thrust from speed (rad/s) and aerodynamic power (W) by momentum theory and linear inflow."""
    c0 = (kt + kc * vh_gain) * omega * omega
    if not (omega > 0.0 and c0 > 0.0):  # no speed (or NaN, or one whose square underflows): no thrust
        return 0.0
    p_ind = max(p_aero - (kq - kt * vh_gain) * omega * omega * omega, 0.0)
    a = kc * omega
    disc = c0 * c0 - 4.0 * a * p_ind
    if disc <= 0.0:  # more power than any inflow takes: the vertex v = c0 / 2a, T = c0 / 2
        return 0.5 * c0
    # the root that connects to hover, (c0 - sqrt(disc)) / 2a rationalised: no division by a,
    # which underflows to 0 at a tiny speed (a 0/0 that stopped a sweep)
    v = 2.0 * p_ind / (c0 + math.sqrt(disc))
    return c0 - a * v
