"""One base tick of the plant: thrust fluctuation process, midpoint (RK2) step, ground contact, tick outputs.

The environment inputs in aux (local air velocity, surface height per rotor) are held over the
tick, and so are their body-frame forms (air in body axes, ground-effect ratio) from the tick's
start state; the outputs (thrust, current, hub position, axial specific force, bus voltage and current,
body specific force) are evaluated at the end-of-tick state, which is what the sensors sample.

The load cell's axial specific force is f = (dv_hub/dt - g) . u, the hub's acceleration vector (a
backward difference of the hub velocity vector over the tick) minus gravity, along the rotor axis u
at the tick's end. (Differencing the scalar v_hub . u instead would add v_hub . du/dt = v . (w x u),
a term that is not a force on the cell.)
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from sitl.borrowed import NO_NRT
from sitl.environment.noise import NoiseBlock, take_row

from sitl.fastmath import FASTMATH
from sitl.physics.dynamics import at_the_ground, ground_contact, hold_inputs, midpoint_step, rotors_aero
from sitl.physics.layout import (
    A_CLIMB,
    A_CURRENT,
    A_DESC,
    A_FAXIAL,
    A_HUB,
    A_PLATE,
    A_SURF,
    A_THRUST,
    A_TORQUE,
    A_VHUB,
    B_ACC,
    B_CONTACT,
    B_CURR,
    B_VOLT,
    B_VPREV,
    G_X,
    MAX_ROTORS,
    NA,
    NB,
    NW,
    NWC,
    P_DT,
    P_GRAV,
    R_CLIMB,
    R_Q,
    R_T,
    R_XD,
    W_ROT,
    X_OMEGA,
    X_POS,
    X_Q,
    X_RATE,
    X_VEL,
)
from sitl.physics.motor import bus_voltage, motor_current
from sitl.physics.quaternion import rotate, rotate_inverse
from sitl.physics.rotor import fluctuation_step
from sitl.physics.vehicle import Vehicle


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def plant_tick(x, throttle, p, g, a, b, work, vrs_noise, row):
    """Advance the plant by P_DT in place; vrs_noise[row, i] is rotor i's fresh standard normal."""
    n = g.shape[0]
    for i in range(n):
        fluctuation_step(p, x[X_OMEGA + i], a, i, vrs_noise[row, i], p[P_DT])
    for k in range(3):
        b[B_VPREV + k] = x[X_VEL + k]
    hold_inputs(x, p, g, a)
    midpoint_step(x, throttle, p, g, a, work)
    # (the call only when it has work: each call costs its array arguments' reference counts)
    b[B_CONTACT] = 1.0 if at_the_ground(x, p) and ground_contact(x, p, a, n) else 0.0
    plant_outputs(x, throttle, p, g, a, b, work, p[P_DT])


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, **NO_NRT)
def plant_outputs(x, throttle, p, g, a, b, work, dt):
    """Write the tick outputs of state x into aux and bus: the accelerations as finite differences
    over the tick `dt` (s), or none if dt is 0 (a float, not a bool flag: a literal True from
    compiled code and a bool from Python would compile it twice); work is the scratch
    (float64[NW, NWC], its row W_ROT the rotors' lanes: dynamics.rotors_aero)."""
    n = g.shape[0]
    differentiate = dt > 0.0
    inv_dt = 1.0 / dt if differentiate else 0.0  # one division for the 3 (n + 1) differences (fast-math's
    # arcp made that of each rotor's three already: the same bits)
    hold_inputs(x, p, g, a)
    vbus = bus_voltage(p, throttle, x, n)
    ibat = 0.0
    ux, uy, uz = rotate(x, X_Q, 0.0, 0.0, -1.0)  # rotor axis (up) in NED
    bvx, bvy, bvz = rotate_inverse(x, X_Q, x[X_VEL], x[X_VEL + 1], x[X_VEL + 2])
    rotors_aero(x, p, g, a, bvx, bvy, bvz, work)
    m = MAX_ROTORS
    for i in range(n):
        t, q, xd = work[W_ROT, R_T * m + i], work[W_ROT, R_Q * m + i], work[W_ROT, R_XD * m + i]
        climb = work[W_ROT, R_CLIMB * m + i]
        omega = x[X_OMEGA + i]
        current = motor_current(p, throttle[i] * vbus, omega)
        ibat += throttle[i] * current
        a[i, A_THRUST] = t
        a[i, A_TORQUE] = q
        a[i, A_CURRENT] = current
        a[i, A_CLIMB] = climb
        a[i, A_DESC] = xd
        rx, ry, rz = g[i, G_X], g[i, G_X + 1], g[i, G_X + 2]
        hx, hy, hz = rotate(x, X_Q, rx, ry, rz)
        a[i, A_HUB] = x[X_POS] + hx
        a[i, A_HUB + 1] = x[X_POS + 1] + hy
        a[i, A_HUB + 2] = x[X_POS + 2] + hz
        wp, wq, wr = x[X_RATE], x[X_RATE + 1], x[X_RATE + 2]
        vx, vy, vz = rotate(x, X_Q, wq * rz - wr * ry, wr * rx - wp * rz, wp * ry - wq * rx)
        vx += x[X_VEL]  # hub velocity NED
        vy += x[X_VEL + 1]
        vz += x[X_VEL + 2]
        ax = ay = az = 0.0
        if differentiate:
            ax = (vx - a[i, A_VHUB]) * inv_dt
            ay = (vy - a[i, A_VHUB + 1]) * inv_dt
            az = (vz - a[i, A_VHUB + 2]) * inv_dt
        a[i, A_FAXIAL] = ax * ux + ay * uy + (az - p[P_GRAV]) * uz
        a[i, A_VHUB], a[i, A_VHUB + 1], a[i, A_VHUB + 2] = vx, vy, vz
    b[B_VOLT] = vbus
    b[B_CURR] = ibat
    ax = ay = 0.0
    az = -p[P_GRAV]
    if differentiate:
        ax = (x[X_VEL] - b[B_VPREV]) * inv_dt
        ay = (x[X_VEL + 1] - b[B_VPREV + 1]) * inv_dt
        az = (x[X_VEL + 2] - b[B_VPREV + 2]) * inv_dt - p[P_GRAV]
    fx, fy, fz = rotate_inverse(x, X_Q, ax, ay, az)
    b[B_ACC], b[B_ACC + 1], b[B_ACC + 2] = fx, fy, fz


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def run_plant(x, throttle, p, g, a, b, work, vrs_noise, vrs_state, n_ticks):
    """n_ticks plant ticks at constant throttle (environment inputs in aux held), for the tests."""
    for _ in range(n_ticks):
        plant_tick(x, throttle, p, g, a, b, work, vrs_noise, take_row(vrs_state, vrs_noise))


class Plant:
    """The plant's arrays for one vehicle: state, parameters, geometry, aux, bus, scratch, VRS noise.

    The thrust fluctuation normals come from `rng` in blocks (sitl.environment.noise.NoiseBlock);
    `vrs_state[0]` is the block's cursor.
    """

    def __init__(self, vehicle: Vehicle, rng: np.random.Generator, block_ticks: int = 4096):
        self.vehicle = vehicle
        self.x = vehicle.state0.copy()
        self.p = vehicle.params
        self.g = vehicle.rotors
        n = vehicle.n_rotors
        self.a = np.zeros((n, NA))
        self.a[:, A_SURF] = 0.0  # the ground, until the environment says otherwise
        self.a[:, A_PLATE] = math.inf  # no plate
        self.b = np.zeros(NB)
        self.work = np.zeros((NW, NWC))
        self.vrs_state = np.zeros(1)
        self.vrs = NoiseBlock(rng, block_ticks, n)
        self.throttle = np.zeros(n)
        plant_outputs(self.x, self.throttle, self.p, self.g, self.a, self.b, self.work, 0.0)

    def run(self, n_ticks: int, throttle) -> None:
        """n_ticks at constant throttle (clipped to 0..1), refilling the noise block as needed."""
        self.throttle[:] = np.clip(np.asarray(throttle, dtype=np.float64), 0.0, 1.0)
        left = n_ticks
        while left > 0:
            k = min(left, self.vrs.rows)
            run_plant(self.x, self.throttle, self.p, self.g, self.a, self.b, self.work,
                      self.vrs.noise, self.vrs_state, k)
            self.vrs.refill(self.vrs_state)
            left -= k
