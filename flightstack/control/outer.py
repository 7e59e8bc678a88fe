"""The 100 Hz outer path compiled: sample intake (IMU, mocap, power) and position -> attitude -> mixer.

The laws stay the pure functions of flightstack/control and flightstack/estimation; this module only
composes them over the controller's arrays, so the compiled lockstep frame (sitl/lockstep.py) runs
the whole outer path without Python, and FlightController's methods are thin typed wrappers around
the same functions. With NUMBA_DISABLE_JIT=1 it all runs as plain Python (the readable path).

This is the one place that documents the arrays of the outer path:

outer state `o`: one record of OUTER (the fields, their units and meanings are listed there; the
    controller holds an array of one, new_outer(), and every function here takes its record o)
outer parameters `q` (float64, N_OUTER_PARAM), written from the parameter table on every change
    Q_QUAD                   1 quad (estimator, position loop, quad-X mixer), 0 rig
    Q_ATT (3 x 4)            ATT_{R,P,Y}_{P,I,D,IMAX}, in PidGains order per axis
    Q_POS_XY (4), Q_POS_Z (4)   POS_XY_{P,I,D} / POS_Z_{P,I,D}, POS_IMAX
    Q_LIM (5)                PositionLimits: POS_MASS, EST_GRAVITY, POS_TILT_MAX, n MIX_T_MIN, n MIX_T_MAX
    Q_MIX (4)                MIX_ARM, MOT_KQ / MOT_KT, MIX_T_MIN, MIX_T_MAX
    Q_THR_DEF                ATT_THR_DEF, N: collective before any attitude set-point
    Q_CELL_MASS              TFB_CELL_MASS, kg: the moving mass on each load cell
    Q_POS_VAR, Q_ACC_VAR     Kalman noise: EST_MOC_STD^2 m^2, EST_ACC_STD^2 (m/s^2)^2
    Q_BIAS_VAR               EST_ABIAS_RW^2 (m/s^2)^2/s, the acceleration bias's random walk
    Q_HUB (MAX_ROTORS x 2)   rotor hubs (x, y) in body FRD, m
    Q_RIG_X (MAX_RIG)        rig rotors' signed beam positions, m
    Q_FR_ON                  FRC_ENABLE: 1 the failed-rotor law flies a quad whose motor failed
    Q_FR_POS (5)             FRC_XY_P 1/s^2, FRC_XY_D 1/s, FRC_Z_P 1/s^2, FRC_Z_D 1/s, FRC_TILT_MAX rad
    Q_MOT (6)                MOT_FS_FR, MOT_FS_N, MOT_FS_AFR, MOT_FS_TMIN N, FRC_IXX kg m^2, the motor
                             time constant s (modes_design.motor_lag) (motor check)
    Q_FR_TAB (MAX_ROTORS x failed_rotor.N_TABLE)   the law's design schedule per failed rotor
The Kalman filter's own arrays (x: current p, v, b per NED axis; P: covariance at the fusion
horizon; clock: times, horizon state, IMU buffer: flightstack/estimation/kalman.py), the per-rotor thrust
targets and base thrusts (N), the inertial-force array (N) and the thrust loops' parameter array
(flightstack/control/thrust_loop.py, whose P_VBUS and P_ARMED the intake and arming write) complete it.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from flightstack.bundle import FRAME_JIT, records
from flightstack.control import failed_rotor as fr
from flightstack.control import thrust_loop as tl
from flightstack.control.attitude import attitude_step
from flightstack.control.mixer import quad_x, rig
from flightstack.control.pid import PidGains
from flightstack.control.position import PositionLimits, position_step
from flightstack.estimation.kalman import fuse_at, propagate_to, reset_at

MAX_ROTORS = 4
MAX_RIG = 2

F8 = np.float64
# the outer path's state between calls (vectors as sub-arrays: o.att[1] is the pitch)
OUTER = np.dtype(
    [
        ("armed", F8),  # 1 armed, 0 disarmed
        ("t", F8),  # us, time of the last outer step
        ("vbus", F8),  # V, latest bus voltage from the power monitor (0: none yet)
        ("imu", F8),  # 1 once an IMU sample arrived
        ("imu_t", F8),  # us, the latest IMU sample's stamp
        ("att", F8, 3),  # its roll, pitch, yaw, rad
        ("rates", F8, 3),  # its body rates, rad/s FRD
        ("acc", F8, 3),  # its specific force, m/s^2 FRD
        ("pos_sp", F8),  # 1 while a position set-point governs (quad)
        ("sp_pos", F8, 3),  # that set-point: m NED
        ("sp_vel", F8, 3),  # m/s NED
        ("sp_yaw", F8),  # rad
        ("att_sp", F8),  # 1 once an attitude set-point was given
        ("asp", F8, 4),  # that set-point: roll, pitch, yaw rad, collective thrust N
        ("att_i", F8, 3),  # attitude integrators, N m per axis
        ("pos_i", F8, 3),  # position integrators, m/s^2 per NED axis
        ("att_hold", F8, 3),  # integrators to hold next step (saturation): roll, pitch, yaw
        ("pos_hold", F8, 2),  # the same for the position loop: xy, z
        ("torque", F8, 3),  # the last step's torque, N m
        ("coll", F8),  # its collective, N
        ("att_err", F8, 3),  # its attitude error, rad
        ("pos_err", F8, 3),  # its position error, m
        ("alpha", F8, 2),  # rad/s^2, roll/pitch angular acceleration from the last two gyro samples
        ("failed", F8),  # 0, or 1 + the rotor whose motor failed (the fault manager, flightstack/health/faults.py):
        #                  the quad then flies the failed-rotor law (flightstack/control/failed_rotor.py)
        ("fr_law", fr.LAW),  # that law's state
        ("mot_n", F8, MAX_ROTORS),  # successive load-cell readings consistent with a dead motor, per rotor
        ("mot_u", F8, MAX_ROTORS),  # the commanded throttle through the motor's lag, per rotor (motor check)
        ("mot_t", F8),  # us, the motor check's last round (0: none yet)
    ],
    align=True,
)


def new_outer() -> np.ndarray:
    """The outer state: an array of one record (flightstack/bundle.py records)."""
    return records(1, OUTER)


Q_QUAD, Q_ATT, Q_POS_XY, Q_POS_Z, Q_LIM, Q_MIX = 0, 1, 13, 17, 21, 26
Q_THR_DEF, Q_CELL_MASS, Q_POS_VAR, Q_ACC_VAR, Q_HUB = 30, 31, 32, 33, 34
Q_RIG_X = Q_HUB + 2 * MAX_ROTORS
Q_BIAS_VAR = Q_RIG_X + MAX_RIG
Q_FR_ON = Q_BIAS_VAR + 1
Q_FR_POS = Q_FR_ON + 1
Q_MOT = Q_FR_POS + 5
Q_FR_TAB = Q_MOT + 6
N_OUTER_PARAM = Q_FR_TAB + MAX_ROTORS * fr.N_TABLE


@njit(cache=True, inline="always")
def _t3(a):
    return (a[0], a[1], a[2])


@njit(cache=True, inline="always")
def _v3(a, i):
    return (a[i], a[i + 1], a[i + 2])


@njit(cache=True, inline="always")
def _col(kx, j):
    """Column j of the Kalman state kx (3 x 3, rows NED axes): 0 position, 1 velocity, 2 bias."""
    return (kx[0, j], kx[1, j], kx[2, j])


@njit(cache=True, inline="always")
def _finite(total):
    """A sum is finite only if every term is (a NaN or an infinity in any makes it non-finite;
    opposite infinities make NaN)."""
    return math.isfinite(total)


@njit(cache=True, inline="always")
def _gains(q, i):
    return PidGains(q[i], q[i + 1], q[i + 2], q[i + 3])


@njit(**FRAME_JIT)
def reset_integrators(o):
    for k in range(3):
        o.att_i[k] = 0.0
        o.pos_i[k] = 0.0
        o.att_hold[k] = 0.0
    o.pos_hold[0] = 0.0
    o.pos_hold[1] = 0.0


@njit(**FRAME_JIT)
def imu_in(outer, q, kx, kp, clock, inertial, t_us, roll, pitch, yaw, rates, accel):
    """An IMU sample (us, rad, rad/s and m/s^2 FRD tuples): the load cells' inertial correction,
    then the Kalman prediction to its time stamp (quad).

    Each cell reads T - m (f_axial - g) once tared at rest, f_axial being the specific force along
    the rotor axis at its hub: the body's (from the IMU) plus the angular acceleration (from
    successive gyro samples) times the hub's lever arm. Adding m (f_axial - g) back gives the
    rotor's thrust; without it the loop would take the airframe's own rotational acceleration for a
    thrust error and feed it back (a destabilising coupling). A sample with a non-finite value is
    dropped (the last one holds, as for a sample that never came)."""
    o, kclock = outer[0], clock[0]  # the arrays of one: a record from Python costs ~1.3 us more to pass
    if not _finite(roll + pitch + yaw + rates[0] + rates[1] + rates[2] + accel[0] + accel[1] + accel[2] + t_us):
        return
    if o.imu > 0.5 and t_us > o.imu_t:
        dt = (t_us - o.imu_t) * 1e-6
        ax = (rates[0] - o.rates[0]) / dt
        ay = (rates[1] - o.rates[1]) / dt
        lin = -accel[2] - q[Q_LIM + 1]
        m = q[Q_CELL_MASS]
        for i in range(inertial.shape[0]):
            x = q[Q_HUB + 2 * i]
            y = q[Q_HUB + 2 * i + 1]
            inertial[i] = m * (lin + ay * x - ax * y)
        o.alpha[0], o.alpha[1] = ax, ay
    o.imu = 1.0
    o.imu_t = t_us
    o.att[0], o.att[1], o.att[2] = roll, pitch, yaw
    for k in range(3):
        o.rates[k] = rates[k]
        o.acc[k] = accel[k]
    if q[Q_QUAD] > 0.5 and kclock.on > 0.5:
        propagate_to(kx, kp, kclock, t_us, (roll, pitch, yaw), accel, q[Q_LIM + 1], q[Q_ACC_VAR], q[Q_BIAS_VAR])


@njit(**FRAME_JIT)
def mocap_in(outer, q, kx, kp, clock, t_us, position):
    """A mocap position (quad): starts the filter at the first frame, else fuses it at its exposure
    time t_us (kalman.fuse_at: on the filter's delayed horizon, the IMU samples since replayed; a
    frame newer than the latest sample holds its acceleration); one older than the filter's age
    limit (EST_MOC_AGE, the kalman clock's max_age) is dropped, as is one with a non-finite value."""
    kclock = clock[0]
    if q[Q_QUAD] < 0.5 or not _finite(position[0] + position[1] + position[2] + t_us):
        return
    if kclock.on < 0.5:
        reset_at(kx, kclock, position, t_us)
        return
    fuse_at(kx, kp, kclock, position, t_us, q[Q_POS_VAR], q[Q_ACC_VAR], q[Q_BIAS_VAR])


@njit(**FRAME_JIT)
def power_in(outer, p, voltage):
    """A bus reading: the thrust loops' static map uses the measured voltage from now on (a
    non-positive or non-finite one is dropped)."""
    o = outer[0]
    if voltage > 0.0 and math.isfinite(voltage):
        o.vbus = voltage
        p[tl.P_VBUS] = voltage


@njit(**FRAME_JIT)
def _failed_rotor(o, q, kx, targets, base):
    """The failed-rotor law in place of position -> attitude -> mixer: it holds the position
    set-point (or, without one, the estimate's position with zero velocity) loosely."""
    k = int(o.failed) - 1
    pos, vel = _col(kx, 0), _col(kx, 1)
    sp_pos, sp_vel = (_t3(o.sp_pos), _t3(o.sp_vel)) if o.pos_sp > 0.5 else (pos, (0.0, 0.0, 0.0))
    tab = q[Q_FR_TAB + k * fr.N_TABLE : Q_FR_TAB + (k + 1) * fr.N_TABLE]
    out = fr.failed_rotor_step(
        tab, o.fr_law, _t3(o.att), _t3(o.rates), pos, vel, sp_pos, sp_vel,
        q[Q_FR_POS], q[Q_FR_POS + 1], q[Q_FR_POS + 2], q[Q_FR_POS + 3], q[Q_FR_POS + 4], q[Q_LIM], q[Q_LIM + 1],
        q[Q_MIX + 2], q[Q_MIX + 3], targets,
    )
    for i in range(targets.shape[0]):
        base[i] = targets[i]  # the bypass then gives the static map's throttle for each target
    for k3 in range(3):
        o.torque[k3] = 0.0
        o.pos_err[k3] = (sp_pos[k3] - pos[k3])
        o.att_err[k3] = 0.0
    o.att_err[0] = out.n_err
    o.coll = out.thrust


@njit(**FRAME_JIT)
def outer_step(o, q, kx, kclock, targets, base, t_us, dt):
    """One 100 Hz step: position (quad, with a set-point) -> attitude -> mixer; writes the per-rotor
    thrust targets and base thrusts (N) and the step's signals into `o`."""
    o.t = t_us
    if o.armed < 0.5 or o.imu < 0.5:
        targets[:] = 0.0
        base[:] = 0.0
        return
    att = _t3(o.att)
    if o.failed > 0.5 and q[Q_QUAD] > 0.5 and q[Q_FR_ON] > 0.5 and kclock.on > 0.5:
        _failed_rotor(o, q, kx, targets, base)
        return
    if o.pos_sp > 0.5 and kclock.on > 0.5:
        lim = PositionLimits(q[Q_LIM], q[Q_LIM + 1], q[Q_LIM + 2], q[Q_LIM + 3], q[Q_LIM + 4])
        po = position_step(
            _t3(o.sp_pos), _t3(o.sp_vel), o.sp_yaw, att[2], _col(kx, 0), _col(kx, 1), _t3(o.pos_i),
            _gains(q, Q_POS_XY), _gains(q, Q_POS_Z), lim, dt,
            o.pos_hold[0] > 0.5, o.pos_hold[1] > 0.5,
        )
        for k in range(3):
            o.pos_i[k] = po.integ[k]
            o.pos_err[k] = po.error[k]
        att_sp = (po.roll, po.pitch, po.yaw)
        collective = po.thrust
        hold_xy, hold_z = po.tilt_limited, po.thrust_limited
    else:
        if o.att_sp > 0.5:
            att_sp = _t3(o.asp)
            collective = o.asp[3]
        else:
            att_sp = (0.0, 0.0, att[2])
            collective = q[Q_THR_DEF]
        for k in range(3):
            o.pos_err[k] = 0.0
        hold_xy = hold_z = False
    gains = (_gains(q, Q_ATT), _gains(q, Q_ATT + 4), _gains(q, Q_ATT + 8))
    hold = (o.att_hold[0] > 0.5, o.att_hold[1] > 0.5, o.att_hold[2] > 0.5)
    torque, integ, err = attitude_step(att_sp, att, _t3(o.rates), _t3(o.att_i), gains, dt, hold)
    if q[Q_QUAD] > 0.5:
        mix = quad_x(torque, collective, q[Q_MIX], q[Q_MIX + 1], q[Q_MIX + 2], q[Q_MIX + 3], targets)
    else:
        n = targets.shape[0]
        mix = rig(torque[1], collective, q[Q_RIG_X : Q_RIG_X + n], q[Q_MIX + 2], q[Q_MIX + 3], targets)
    for k in range(3):
        o.att_i[k] = integ[k]
        o.att_err[k] = err[k]
        o.torque[k] = torque[k]
        o.att_hold[k] = 1.0 if mix.hold[k] else 0.0
    o.pos_hold[0] = 1.0 if (hold_xy or mix.hold[0]) else 0.0
    o.pos_hold[1] = 1.0 if (hold_z or mix.hold_thrust) else 0.0
    o.coll = collective
    base[:] = mix.base
