"""Quaternion helpers, (w, x, y, z) rotating body FRD vectors into NED, on slices of a state array.

`rotate` and `rotate_inverse` are inlined into their callers: they take the quaternion's offset, a
literal constant in some callers and an integer in others (numba's IR inlining), which compiled them
twice; `_rotate`, on floats only, compiles once.
"""

from __future__ import annotations

import math

from numba import njit

from sitl.fastmath import FASTMATH


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _rotate(w, x, y, z, vx, vy, vz):
    """(vx, vy, vz) rotated by the unit quaternion (w, x, y, z): v + 2 w (u x v) + 2 u x (u x v), u = (x, y, z)."""
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    return (
        vx + w * tx + (y * tz - z * ty),
        vy + w * ty + (z * tx - x * tz),
        vz + w * tz + (x * ty - y * tx),
    )


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def rotate(q, i, vx, vy, vz):
    """Body vector (vx, vy, vz) in NED, with the unit quaternion q[i:i+4]."""
    return _rotate(q[i], q[i + 1], q[i + 2], q[i + 3], vx, vy, vz)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def rotate_inverse(q, i, vx, vy, vz):
    """NED vector (vx, vy, vz) in body FRD (rotation by the conjugate quaternion)."""
    return _rotate(q[i], -q[i + 1], -q[i + 2], -q[i + 3], vx, vy, vz)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def euler(q, i):
    """ZYX Euler angles (roll, pitch, yaw), rad, of q[i:i+4]."""
    w, x, y, z = q[i], q[i + 1], q[i + 2], q[i + 3]
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    s = 2.0 * (w * y - z * x)
    pitch = math.asin(max(-1.0, min(1.0, s)))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def normalise(q, i):
    n = math.sqrt(q[i] ** 2 + q[i + 1] ** 2 + q[i + 2] ** 2 + q[i + 3] ** 2)
    for k in range(4):
        q[i + k] /= n
