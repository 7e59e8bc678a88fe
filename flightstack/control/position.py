"""Position loop: PID on position (NED) -> desired acceleration -> attitude target + collective thrust.

    a = Kp (p* - p) + I - Kd (v - v*)            per axis, gains in 1/s^2, 1/s^3, 1/s
    F = m (a - g e_z)                            hover feed-forward: m g, from POS_MASS and EST_GRAVITY
    pitch = atan2(-f_x, -f_z), roll = atan2(f_y, sqrt(f_x^2 + f_z^2))   in the current yaw's frame
    thrust = |F|
(derived from the body z axis of R = Rz(yaw) Ry(pitch) Rx(roll); thrust acts along -z body). The
horizontal demand is limited so the tilt stays within POS_TILT_MAX and the collective within its
limits; a limited axis holds its integrator. Yaw is held at the set-point's yaw; the tilt is
resolved in the heading the body has now (the attitude loop tilts the body it has, not the one it
turns towards: resolved in the set-point's yaw, a 90 deg yaw step would push sideways).
"""

from __future__ import annotations

import math
from typing import NamedTuple

from numba import njit

from flightstack.bundle import FRAME_JIT

from flightstack.control.pid import PidGains, pid_step
from flightstack.types import Vec3


class PositionLimits(NamedTuple):
    mass: float  # kg
    gravity: float  # m/s^2
    tilt_max: float  # rad
    thrust_min: float  # N, collective
    thrust_max: float  # N, collective


class PositionOutput(NamedTuple):
    roll: float
    pitch: float
    yaw: float
    thrust: float  # N collective
    integ: Vec3
    error: Vec3  # m, set-point minus position
    tilt_limited: bool  # the caller holds the xy integrators next step
    thrust_limited: bool  # ... and the z integrator


@njit(**FRAME_JIT)
def position_step(
    sp_pos: Vec3,
    sp_vel: Vec3,
    sp_yaw: float,
    yaw: float,
    pos: Vec3,
    vel: Vec3,
    integ: Vec3,
    gains_xy: PidGains,
    gains_z: PidGains,
    lim: PositionLimits,
    dt: float,
    hold_xy: bool,
    hold_z: bool,
) -> PositionOutput:
    e = (sp_pos[0] - pos[0], sp_pos[1] - pos[1], sp_pos[2] - pos[2])
    ax, ix = pid_step(e[0], vel[0] - sp_vel[0], integ[0], gains_xy, dt, hold_xy)
    ay, iy = pid_step(e[1], vel[1] - sp_vel[1], integ[1], gains_xy, dt, hold_xy)
    az, iz = pid_step(e[2], vel[2] - sp_vel[2], integ[2], gains_z, dt, hold_z)
    m, g = lim.mass, lim.gravity
    fz = min(m * (az - g), -1e-3)  # never ask for downward thrust
    c, s = math.cos(yaw), math.sin(yaw)
    fx = m * (c * ax + s * ay)  # forward, in the current yaw's frame
    fy = m * (-s * ax + c * ay)  # right
    h = math.hypot(fx, fy)
    h_max = -fz * math.tan(lim.tilt_max)
    tilt_limited = h > h_max
    if tilt_limited:
        fx, fy = fx * h_max / h, fy * h_max / h
    pitch = math.atan2(-fx, -fz)
    roll = math.atan2(fy, math.hypot(fx, fz))
    thrust = math.sqrt(fx * fx + fy * fy + fz * fz)
    limited = min(max(thrust, lim.thrust_min), lim.thrust_max)
    return PositionOutput(roll, pitch, sp_yaw, limited, (ix, iy, iz), e, tilt_limited, limited != thrust)
