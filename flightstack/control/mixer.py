"""Mixers: body torque + collective thrust -> one thrust target per rotor, within rotor limits.

Quad X (ArduCopter order, FRD): rotor i at (x_i, y_i) = a (sx_i, sy_i), a = arm / sqrt(2), with
(sx, sy) = 0 (+,+) front-right, 1 (-,-) rear-left, 2 (+,-) front-left, 3 (-,+) rear-right. An upward
thrust T at (x, y) gives roll torque -y T and pitch torque x T; rotors 0 and 1 spin CCW seen from
above, so their drag reaction yaws the body clockwise (+yaw, NED) by k T (k = MIX_YAW_K, m).

Saturation priority (so the attitude stays controllable): roll/pitch spread first (scaled down
if it exceeds the rotor range), then the collective is shifted to fit, then yaw gets what headroom
is left. Each reduced axis is reported so the loop above holds its integrator (no wind-up).

Rigs: rotors on a beam at signed positions x_i (rotor 0 at +arm, rotor 1 at -arm); the set-points are
complementary around the base thrust, T_i = base + x_i tau / sum(x_j^2), as in the paper.
"""

from __future__ import annotations

import math
from typing import NamedTuple

_SX = (1.0, -1.0, 1.0, -1.0)
_SY = (1.0, -1.0, -1.0, 1.0)
_SPIN = (1.0, 1.0, -1.0, -1.0)  # +1: CCW seen from above


class MixResult(NamedTuple):
    thrust: tuple[float, ...]  # N per rotor
    base: float  # N, per-rotor collective actually applied (the bypass operating point)
    hold: tuple[bool, bool, bool]  # roll, pitch, yaw reduced by saturation
    hold_thrust: bool  # collective shifted by saturation


def quad_x(torque: tuple[float, float, float], thrust: float, arm: float, yaw_k: float, t_min: float, t_max: float) -> MixResult:
    a = arm / math.sqrt(2.0)
    kr = torque[0] / (4.0 * a)
    kp = torque[1] / (4.0 * a)
    rp = [-_SY[i] * kr + _SX[i] * kp for i in range(4)]
    span = t_max - t_min
    hi, lo = max(rp), min(rp)
    sat_rp = hi - lo > span
    if sat_rp:
        s = span / (hi - lo)
        rp = [v * s for v in rp]
        hi, lo = hi * s, lo * s
    c = thrust / 4.0
    c_fit = min(max(c, t_min - lo), t_max - hi)
    yaw = torque[2] / (4.0 * yaw_k)
    # the largest yaw share that keeps every rotor inside its limits
    room = min((t_max - c_fit - rp[i]) if _SPIN[i] * yaw > 0 else (c_fit + rp[i] - t_min) for i in range(4))
    sat_y = abs(yaw) > room
    if sat_y:
        yaw = math.copysign(max(room, 0.0), yaw)
    out = tuple(c_fit + rp[i] + _SPIN[i] * yaw for i in range(4))
    return MixResult(out, c_fit, (sat_rp, sat_rp, sat_y), c_fit != c)


def rig(pitch_torque: float, thrust: float, xs: tuple[float, ...], t_min: float, t_max: float) -> MixResult:
    n = len(xs)
    base = thrust / n
    k = pitch_torque / sum(x * x for x in xs)
    d = [x * k for x in xs]
    # largest scale of the differential that keeps every rotor inside its limits
    s = 1.0
    for di in d:
        if base + di > t_max:
            s = min(s, max(t_max - base, 0.0) / di)
        elif base + di < t_min:
            s = min(s, max(base - t_min, 0.0) / -di)
    out = tuple(min(max(base + s * di, t_min), t_max) for di in d)
    return MixResult(out, base, (False, s < 1.0, False), False)
