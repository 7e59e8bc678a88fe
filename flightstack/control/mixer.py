"""Mixers: body torque + collective thrust -> one thrust target per rotor, within rotor limits.

Quad X (ArduCopter order, FRD): rotor i at (x_i, y_i) = a (sx_i, sy_i), a = arm / sqrt(2), with
(sx, sy) = 0 (+,+) front-right, 1 (-,-) rear-left, 2 (+,-) front-left, 3 (-,+) rear-right. An upward
thrust T at (x, y) gives roll torque -y T and pitch torque x T; rotors 0 and 1 spin CCW seen from
above, so their drag reaction yaws the body clockwise (+yaw, NED) by k T (k = MOT_KQ / MOT_KT, m).

Saturation priority (so the attitude stays controllable): roll/pitch spread first (scaled down
if it exceeds the rotor range), then the collective is shifted to fit, then yaw gets what headroom
is left. Each reduced axis is reported so the loop above holds its integrator (no wind-up).

Rigs: rotors on a beam at signed positions x_i (rotor 0 at +arm, rotor 1 at -arm); the set-points are
complementary around the base thrust, T_i = base + x_i tau / sum(x_j^2), as in the paper.

Compiled (numba) scalar code: each mixer writes the per-rotor thrusts into `out` (float64, one per
rotor) and returns what the loops above need besides.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from numba import njit

from flightstack.bundle import FRAME_JIT

_SX = (1.0, -1.0, 1.0, -1.0)
_SY = (1.0, -1.0, -1.0, 1.0)
_SPIN = (1.0, 1.0, -1.0, -1.0)  # +1: CCW seen from above
N_ROTORS = {"quad": 4, "seesaw": 2, "single-rotor": 1}


def hub_positions(vehicle: str, arm: float) -> tuple[tuple[float, float], ...]:
    """Rotor hubs (x, y) in body FRD, the one geometry the mixers assume: quad X in ArduCopter order
    (a = arm / sqrt(2) on each axis), rig rotors on the beam's x axis (rotor 0 at +arm)."""
    if vehicle == "quad":
        a = arm / math.sqrt(2.0)
        return tuple((a * sx, a * sy) for sx, sy in zip(_SX, _SY))
    return ((arm, 0.0), (-arm, 0.0))[: N_ROTORS[vehicle]]


class MixResult(NamedTuple):
    base: float  # N, per-rotor collective actually applied (the bypass operating point)
    hold: tuple[bool, bool, bool]  # roll, pitch, yaw reduced by saturation
    hold_thrust: bool  # collective shifted by saturation


@njit(**FRAME_JIT)
def quad_x(torque, thrust, arm, yaw_k, t_min, t_max, out):
    """Rotor thrusts (N) into out[0:4] for body torque (roll, pitch, yaw; N m) and collective (N)."""
    a = arm / math.sqrt(2.0)
    kr = torque[0] / (4.0 * a)
    kp = torque[1] / (4.0 * a)
    for i in range(4):
        out[i] = -_SY[i] * kr + _SX[i] * kp  # roll/pitch share
    hi = max(max(out[0], out[1]), max(out[2], out[3]))
    lo = min(min(out[0], out[1]), min(out[2], out[3]))
    span = t_max - t_min
    sat_rp = hi - lo > span
    if sat_rp:
        s = span / (hi - lo)
        for i in range(4):
            out[i] *= s
        hi, lo = hi * s, lo * s
    c = thrust / 4.0
    c_fit = min(max(c, t_min - lo), t_max - hi)
    yaw = torque[2] / (4.0 * yaw_k)
    # the largest yaw share that keeps every rotor inside its limits
    room = math.inf
    for i in range(4):
        room = min(room, (t_max - c_fit - out[i]) if _SPIN[i] * yaw > 0 else (c_fit + out[i] - t_min))
    sat_y = abs(yaw) > room
    if sat_y:
        yaw = math.copysign(max(room, 0.0), yaw)
    for i in range(4):
        out[i] = c_fit + out[i] + _SPIN[i] * yaw
    return MixResult(c_fit, (sat_rp, sat_rp, sat_y), c_fit != c)


@njit(**FRAME_JIT)
def rig(pitch_torque, thrust, xs, t_min, t_max, out):
    """Rotor thrusts (N) into out[0:n] for rotors at signed beam positions xs (m, n of them)."""
    n = xs.shape[0]
    base = thrust / n
    sxx = 0.0
    for x in xs:
        sxx += x * x
    k = pitch_torque / sxx
    # largest scale of the differential that keeps every rotor inside its limits
    s = 1.0
    for x in xs:
        di = x * k
        if base + di > t_max:
            s = min(s, max(t_max - base, 0.0) / di)
        elif base + di < t_min:
            s = min(s, max(base - t_min, 0.0) / -di)
    for i in range(n):
        out[i] = min(max(base + s * (xs[i] * k), t_min), t_max)
    return MixResult(base, (False, s < 1.0, False), False)
