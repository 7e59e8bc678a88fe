"""The set-point trajectory ("carrot") the commander hands to the position loop.

Two pure steps per frame:

1. `shape`: the desired path p_d walks toward a goal (or at a commanded velocity) with bounded
   speed and acceleration; toward a goal it brakes on sqrt(2 a d), so it stops on the goal without
   passing it. Horizontal motion is one 2-D vector (straight lines), vertical is separate, as in
   ArduCopter's position controller.
2. `lead`: the position loop (flightstack/control/position.py) is a PID whose error obeys
   e''' + Kd e'' + Kp e' + Ki e = r''' for a set-point r with velocity feed-forward r'; fed p_d
   directly it lags during acceleration and overshoots when the path stops. Sending
   r = p_d + delta with Kp delta + Ki integral(delta) = p_d'' gives the loop exactly the acceleration
   the path needs, so the vehicle follows p_d (no overshoot) and delta decays to 0 once the path rests.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

from flightstack.types import Vec3

ZERO: Vec3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True, slots=True)
class Limits:
    speed_xy: float  # m/s
    speed_up: float  # m/s
    speed_dn: float  # m/s
    accel_xy: float  # m/s^2
    accel_z: float  # m/s^2


@dataclass(frozen=True, slots=True)
class Carrot:
    position: Vec3  # p_d, m NED
    velocity: Vec3 = ZERO  # p_d', m/s
    accel: Vec3 = ZERO  # p_d'' over the last step, m/s^2


@dataclass(frozen=True, slots=True)
class Lead:
    delta: Vec3 = ZERO  # m, added to p_d in the set-point
    integral: Vec3 = ZERO  # m s, integral of delta (the loop integrator's share of it)


def shape(c: Carrot, dt: float, lim: Limits, goal: Vec3 | None = None, velocity: Vec3 | None = None) -> Carrot:
    """One step of `dt` s toward `goal`, or at `velocity` (capped to the speed limits) if given."""
    if dt <= 0.0:
        return c
    p, v = c.position, c.velocity
    if velocity is not None:
        vx, vy = _cap_xy(velocity[0], velocity[1], lim.speed_xy)
        vz = min(max(velocity[2], -lim.speed_up), lim.speed_dn)
    else:
        dx, dy, dz = goal[0] - p[0], goal[1] - p[1], goal[2] - p[2]
        # the speeds for where this step will end (one step of lag would pass the goal)
        d_xy = math.hypot(dx, dy)
        ahead_xy = max(0.0, d_xy - math.hypot(v[0], v[1]) * dt)
        s_xy = _approach_speed(ahead_xy, lim.speed_xy, lim.accel_xy, dt)
        vx, vy = (dx / d_xy * s_xy, dy / d_xy * s_xy) if d_xy > 0.0 else (0.0, 0.0)
        ahead_z = max(0.0, abs(dz) - abs(v[2]) * dt)
        vz = math.copysign(_approach_speed(ahead_z, lim.speed_dn if dz > 0 else lim.speed_up, lim.accel_z, dt), dz)
    ax, ay = _cap_xy((vx - v[0]) / dt, (vy - v[1]) / dt, lim.accel_xy)
    az = min(max((vz - v[2]) / dt, -lim.accel_z), lim.accel_z)
    nv = (v[0] + ax * dt, v[1] + ay * dt, v[2] + az * dt)
    np_ = (p[0] + nv[0] * dt, p[1] + nv[1] * dt, p[2] + nv[2] * dt)
    if goal is not None and velocity is None:
        np_, nv = _no_pass(p, np_, nv, goal)
    return Carrot(np_, nv, ((nv[0] - v[0]) / dt, (nv[1] - v[1]) / dt, (nv[2] - v[2]) / dt))


def _approach_speed(d: float, v_max: float, a_max: float, dt: float) -> float:
    """Speed toward a point d away that can still stop on it at a_max: sqrt(2 a d) far out, k d in
    the last a/k^2 (a square-root controller, continuous in speed and acceleration), k = 1/(2 dt)."""
    k = 0.5 / dt
    linear = a_max / (k * k)
    v = k * d if d <= linear else math.sqrt(2.0 * a_max * (d - linear / 2.0))
    return min(v_max, v)


def _cap_xy(x: float, y: float, limit: float) -> tuple[float, float]:
    n = math.hypot(x, y)
    return (x, y) if n <= limit else (x * limit / n, y * limit / n)


def _no_pass(p: Vec3, np_: Vec3, nv: Vec3, goal: Vec3) -> tuple[Vec3, Vec3]:
    """Horizontal and vertical each stop on the goal instead of crossing it."""
    x, y, z = np_
    vx, vy, vz = nv
    if (goal[0] - p[0]) * (goal[0] - x) + (goal[1] - p[1]) * (goal[1] - y) <= 0.0:
        x, y, vx, vy = goal[0], goal[1], 0.0, 0.0
    if (goal[2] - p[2]) * (goal[2] - z) <= 0.0:
        z, vz = goal[2], 0.0
    return (x, y, z), (vx, vy, vz)


def same_bits(a: Carrot, b: Carrot) -> bool:
    """a and b hold the same numbers bit for bit (== alone takes -0.0 for 0.0)."""
    if not (a.position == b.position and a.velocity == b.velocity and a.accel == b.accel):
        return False
    return _BITS.pack(*a.position, *a.velocity, *a.accel) == _BITS.pack(*b.position, *b.velocity, *b.accel)


_BITS = struct.Struct("9d")


def lead(prev: Lead, accel: Vec3, dt: float, kp: Vec3, ki: Vec3) -> Lead:
    """delta = (p_d'' - Ki integral) / Kp per axis; the loop's P and I terms then add up to p_d''.
    (Spelled out per axis: it runs every frame, and a generator per axis costs more than the sums.)"""
    s = prev.integral
    d0 = (accel[0] - ki[0] * s[0]) / kp[0] if kp[0] > 0.0 else 0.0
    d1 = (accel[1] - ki[1] * s[1]) / kp[1] if kp[1] > 0.0 else 0.0
    d2 = (accel[2] - ki[2] * s[2]) / kp[2] if kp[2] > 0.0 else 0.0
    return Lead((d0, d1, d2), (s[0] + d0 * dt, s[1] + d1 * dt, s[2] + d2 * dt))


def stopping_point(position: Vec3, velocity: Vec3, lim: Limits) -> Vec3:
    """Where a path at `velocity` comes to rest braking at the acceleration limits."""
    return tuple(p + v * abs(v) / (2.0 * a) for p, v, a in
                 zip(position, velocity, (lim.accel_xy, lim.accel_xy, lim.accel_z)))


def distance(a: Vec3, b: Vec3) -> float:
    return math.sqrt((a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2 + (a[2] - b[2]) ** 2)
