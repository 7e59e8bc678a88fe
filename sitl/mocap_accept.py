"""The SITL's mocap input and gate, compiled, for one Optitrack ring row.

`accept` says whether the endpoint's input (flightstack/mavlink/mocap.py MocapInput.take: finite,
in range, a unit quaternion, news by EST_MOC_AGE, newer than the sender's last) and the gate
(flightstack/health/mocap.py MocapGate: not a jump beyond EST_MOC_GATE plus the estimate's speed
times the frame's age, not frozen) accept a frame beyond doubt, on the float32 values a bridge's
ATT_POS_MOCAP carries. sitl/lockstep.py `deliver_gated` runs it in the intake's merge; the state it
reads and the frames it accepted travel in the array `g` (sitl/mocap_intake.py GatedIntake fills and
reads it). No MAVLink import here: the input's limits come in through g.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from sitl.sensors.clock import STAMP
from sitl.sensors.mocap import RING_POS, RING_Q

MARGIN = 1e-9  # relative: a value this close to a limit goes to the Python path
# the gate array `g` (float64): what the Python side's state is before a call (in) and what the
# frames it accepted set (out)
G_ARMED, G_FUSED, G_LAST_T, G_PREV, G_MAX_AGE_MS, G_GATE_M = 0, 1, 2, 3, 6, 7  # in (G_FUSED, G_LAST_T, G_PREV: also out)
G_PREV_Q = 8  # in and out: the last pose's unit quaternion (with G_PREV its position: MocapGate._prev_pose)
G_N, G_INNOV = 12, 13  # out: frames accepted, the last one's innovation
G_NOW = 16  # in: the endpoint's time (Endpoint.t_us: its input's arrival time, the frame's start in Sitl.step)
G_RANGE_M, G_FOREIGN_US = 17, 18  # in: the input's position range (m) and the age from which a stamp is another clock's (us)
G_JUDGE = 19  # in: 1 if the gate judges jumps against the estimate (the quad; a rig's frames: as on the ground)
G_LEN = 20
DONE, STOPPED, OVERRUN = 0, 1, -1


@njit(cache=True)
def _f32(x):
    return np.float64(np.float32(x))


@njit(cache=True)
def accept(g, row, kx):
    """Whether the endpoint's input and gate accept this mocap ring row beyond doubt (then its
    pose (G_PREV, G_PREV_Q) and innovation are in g); False: the Python path must judge it."""
    x, y, z = _f32(row[RING_POS]), _f32(row[RING_POS + 1]), _f32(row[RING_POS + 2])
    qw, qx, qy, qz = _f32(row[RING_Q]), _f32(row[RING_Q + 1]), _f32(row[RING_Q + 2]), _f32(row[RING_Q + 3])
    limit = g[G_RANGE_M] * (1.0 - MARGIN)
    if not (abs(x) < limit and abs(y) < limit and abs(z) < limit):  # also false for NaN
        return False
    norm = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    if not (0.9 * (1.0 + MARGIN) < norm < 1.1 * (1.0 - MARGIN)):
        return False
    stamp = np.int64(row[STAMP])
    now_us = np.int64(g[G_NOW])
    age = now_us - stamp
    if not (stamp > 0 and 0 <= age < g[G_FOREIGN_US] and age <= g[G_MAX_AGE_MS] * 1000.0):
        return False  # another clock's stamp, or late: the input stamps or drops it
    if stamp <= g[G_LAST_T]:
        return False
    uw, ux, uy, uz = qw / norm, qx / norm, qy / norm, qz / norm  # MocapInput.take's unit quaternion
    if (x == g[G_PREV] and y == g[G_PREV + 1] and z == g[G_PREV + 2] and uw == g[G_PREV_Q] and ux == g[G_PREV_Q + 1]
            and uy == g[G_PREV_Q + 2] and uz == g[G_PREV_Q + 3]):
        return False  # a repeated pose (the frozen check counts repeats)
    px, py, pz = kx[0, 0], kx[1, 0], kx[2, 0]
    if g[G_ARMED] > 0.5 and g[G_FUSED] > 0.5 and g[G_JUDGE] > 0.5:  # the gate is armed
        vx, vy, vz = kx[0, 1], kx[1, 1], kx[2, 1]
        slack = math.sqrt(vx * vx + vy * vy + vz * vz) * max(0.0, (now_us - stamp) * 1e-6)
        dx, dy, dz = x - px, y - py, z - pz
        if not math.sqrt(dx * dx + dy * dy + dz * dz) < (g[G_GATE_M] + slack) * (1.0 - MARGIN):
            return False
    g[G_INNOV], g[G_INNOV + 1], g[G_INNOV + 2] = x - px, y - py, z - pz
    g[G_PREV], g[G_PREV + 1], g[G_PREV + 2] = x, y, z
    g[G_PREV_Q], g[G_PREV_Q + 1], g[G_PREV_Q + 2], g[G_PREV_Q + 3] = uw, ux, uy, uz
    g[G_LAST_T] = stamp
    g[G_FUSED] = 1.0
    g[G_N] += 1.0
    return True
