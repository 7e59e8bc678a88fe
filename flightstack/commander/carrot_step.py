"""`trajectory.shape` toward a goal, compiled, equal to the Python step to the bit (the quiet frames'
moving carrot: flightstack/commander/hold.py).

The step's arithmetic is written in the same order as trajectory.py's; Python's builtins are spelled
out as their rule (max(0.0, x) keeps 0.0 unless x is greater, min(a, b) keeps a unless b is
smaller), and `math.hypot` is CPython's own algorithm (Modules/mathmodule.c `vector_norm`: the
arguments scaled by a power of two, their squares and sum carried exactly as a double-length
number, a square root and one differential correction), not the C library's `hypot`, which differs
in the last bit for about one pair in 170 (tests/flightstack/test_carrot_step.py).
"""

from __future__ import annotations

import math

from numba import njit

_SPLIT = 134217729.0  # 2**27 + 1: Veltkamp's split of a double into two 26-bit halves


@njit(cache=True)
def _square(x):
    """(x * x, its rounding error), exact (Dekker's product: no FMA needed)."""
    z = x * x
    c = _SPLIT * x
    hi = c - (c - x)
    lo = x - hi
    return z, ((hi * hi - z) + hi * lo + lo * hi) + lo * lo


@njit(cache=True)
def hypot(a, b):
    """CPython's math.hypot(a, b) for finite a, b whose larger is a normal number (or zero)."""
    x, y = abs(a), abs(b)
    big = y if y > x else x
    if big == 0.0:
        return big
    _, e = math.frexp(big)
    scale = math.ldexp(1.0, -e)
    csum, frac1, frac2 = 1.0, 0.0, 0.0
    for v in (x * scale, y * scale):
        hi, lo = _square(v)
        s = csum + hi
        frac2 += (csum - s) + hi
        csum = s
        frac1 += lo
    h = math.sqrt(csum - 1.0 + (frac1 + frac2))
    hi, lo = _square(h)
    hi, lo = -hi, -lo  # the product -h * h
    s = csum + hi
    frac2 += (csum - s) + hi
    csum = s
    frac1 += lo
    x = csum - 1.0 + (frac1 + frac2)
    h += x / (2.0 * h)
    return h / scale


@njit(cache=True)
def _approach_speed(d, v_max, a_max, dt):
    k = 0.5 / dt
    linear = a_max / (k * k)
    v = k * d if d <= linear else math.sqrt(2.0 * a_max * (d - linear / 2.0))
    return v if v < v_max else v_max


@njit(cache=True)
def _cap_xy(x, y, limit):
    n = hypot(x, y)
    return (x, y) if n <= limit else (x * limit / n, y * limit / n)


@njit(cache=True)
def _clip(v, a):
    lo = -a if -a > v else v  # max(v, -a)
    return a if a < lo else lo  # min(., a)


@njit(cache=True)
def shape_to_goal(p0, p1, p2, v0, v1, v2, g0, g1, g2, speed_xy, speed_up, speed_dn, accel_xy, accel_z, dt):
    """trajectory.shape(Carrot(p, v), dt, Limits(...), goal) for dt > 0: (position, velocity, accel)."""
    dx, dy, dz = g0 - p0, g1 - p1, g2 - p2
    d_xy = hypot(dx, dy)
    ahead_xy = d_xy - hypot(v0, v1) * dt
    ahead_xy = ahead_xy if ahead_xy > 0.0 else 0.0
    s_xy = _approach_speed(ahead_xy, speed_xy, accel_xy, dt)
    vx, vy = (dx / d_xy * s_xy, dy / d_xy * s_xy) if d_xy > 0.0 else (0.0, 0.0)
    ahead_z = abs(dz) - abs(v2) * dt
    ahead_z = ahead_z if ahead_z > 0.0 else 0.0
    vz = math.copysign(_approach_speed(ahead_z, speed_dn if dz > 0 else speed_up, accel_z, dt), dz)
    ax, ay = _cap_xy((vx - v0) / dt, (vy - v1) / dt, accel_xy)
    az = _clip((vz - v2) / dt, accel_z)
    n0, n1, n2 = v0 + ax * dt, v1 + ay * dt, v2 + az * dt
    x, y, z = p0 + n0 * dt, p1 + n1 * dt, p2 + n2 * dt
    if (g0 - p0) * (g0 - x) + (g1 - p1) * (g1 - y) <= 0.0:  # trajectory._no_pass
        x, y, n0, n1 = g0, g1, 0.0, 0.0
    if (g2 - p2) * (g2 - z) <= 0.0:
        z, n2 = g2, 0.0
    return (x, y, z), (n0, n1, n2), ((n0 - v0) / dt, (n1 - v1) / dt, (n2 - v2) / dt)


@njit(cache=True)
def same_bits(h, a, b):
    """trajectory.same_bits of the carrots stored at h[a:a+9] and h[b:b+9] (== and the zeros' signs)."""
    for i in range(9):
        x, y = h[a + i], h[b + i]
        if not (x == y and math.copysign(1.0, x) == math.copysign(1.0, y)):
            return False
    return True
