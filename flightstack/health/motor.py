"""Dead-motor detection (quad), per load-cell round, fast enough to hand over to the failed-rotor law
before the attitude is lost.

A motor that stops (ESC or motor failure) brakes its rotor within tens of ms; with one rotor's thrust
gone the airframe rolls/pitches towards it at ~50 rad/s^2 and passes 90 deg in ~0.2 s. Two signs
together, each on what the stack measures:
- the rotor's load cell (inertial force added back) reads below MOT_FS_FR of the thrust the motor
  can have made: the controller's static map applied to the commanded throttle through the motor's
  lag (first order, the identified motor's time constant at the operating thrust, ~43 ms, the one
  the attitude-law rules use: flightstack/control/modes_design.motor_lag), while that model thrust
  is above MOT_FS_TMIN (a motor at idle on the ground is not checked). Against the throttle
  commanded now, the FC cascade's and INDI's fast throttle swings, which the motor follows only
  through that lag, read as missing thrust;
- the IMU's angular acceleration (successive gyro samples, flightstack/control/outer.imu_in) points
  the way the missing thrust turns the body: its projection on alpha_e = (y dT, -x dT) / Ixx, the
  acceleration a thrust deficit dT (model - reading) at the hub (x, y) gives, is at least MOT_FS_AFR
  of |alpha_e|^2 (Ixx: FRC_IXX).
- where the ESC reports the rotor's speed (bidirectional DShot eRPM, read while a rotor-speed or power
  loop or INDI flies: flightstack/control/modes.py ROTOR w), that speed says the motor does not turn
  the rotor as commanded: its thrust on the same static map, kT w^2, is below MOT_FS_FR of the model
  too (the same fraction, as a speed: below sqrt(MOT_FS_FR) of the speed the lagged throttle gives).
  A dead motor or ESC loses its speed with its thrust (the rotor brakes on its drag); a dip of the
  air at held speed does not: over the fan's jet under the rotor-speed loop a turbulence dip took
  55 % of a rotor's thrust for ~20 ms at the speed the loop held (kT w^2 0.83 of the model where the
  cell read 0.50; tests/flightstack/test_health_motor_rpm_dip.py replays it). A shortfall at the
  commanded speed is the air's or the propeller's (a blade lost in part: the rotor keeps its speed),
  and only its duration tells them apart: it gives the verdict once the rounds meeting both signs
  above span MOT_FS_HELD_T, the turbulence time scale of the paper's fan jet at full speed (12 ms,
  4 rounds; the recorded dip met them 2 rounds in a row). A speed older than one outer step (the
  ESC silent for five replies, a dropout of 1e-10 at 1 % per reply) is none: the check judges as
  without telemetry.
A rotor is judged only while it alone reads low: a touchdown's impact loads every cell at once with
the motors' inertial force, which the inertial correction removes only from the IMU's next sample
(100 Hz, the cells 320 Hz), and reads on all four as missing thrust; a dead motor takes one rotor's.
MOT_FS_N successive rounds meeting both give the MOTOR verdict in the load-cell detector's row
(the same latched verdict flightstack/health/loadcell.py's slower residual check gives, below the
same MOT_FS_FR); the fault manager (flightstack/health/faults.py) then drops the rotor to bypass and
hands the quad to the failed-rotor law from the next outer step, whichever check found it.
A cell that reads zero (or stuck low) while the rotor still pushes fails the IMU test: in feedback
the loop raises the throttle and the body turns the other way, in bypass it does not turn; the
load-cell checks then find the cell. Compiled scalar code over the controller's arrays.
"""

from __future__ import annotations

import math

from numba import njit

from flightstack import scheduler
from flightstack.bundle import FRAME_JIT
from flightstack.control import outer as ol
from flightstack.control import thrust_loop as tl
from flightstack.control.thrust_map import thrust_for_throttle
from flightstack.health import loadcell as lc

# indices into outer_params' Q_MOT block
M_FR, M_N, M_AFR, M_TMIN, M_IXX, M_TAU = range(6)
# an ESC speed at most this old (us; its reply's stamp) says what the rotor does now: the hand-over is
# judged once an outer step, and a silent ESC must not hold a dead motor's verdict back longer
SPEED_FRESH_US = float(scheduler.FRAME_US)


@njit(**FRAME_JIT)
def reads_low(model, meas, q_mot):
    """True when a reading `meas` (N, inertial force added) is below MOT_FS_FR of a `model` thrust
    (N) above MOT_FS_TMIN."""
    return model >= q_mot[M_TMIN] and meas < q_mot[M_FR] * model


@njit(**FRAME_JIT)
def consistent(model, meas, alpha, hub, q_mot):
    """True when a reading `meas` (N, inertial force added) against the lagged model thrust `model`
    (N) and the latest angular acceleration alpha (rad/s^2 roll, pitch) both say the rotor at hub
    (x, y; m, FRD) lost its thrust."""
    if not reads_low(model, meas, q_mot):
        return False
    deficit = model - meas
    ex = hub[1] * deficit / q_mot[M_IXX]
    ey = -hub[0] * deficit / q_mot[M_IXX]
    return alpha[0] * ex + alpha[1] * ey >= q_mot[M_AFR] * (ex * ex + ey * ey)


@njit(**FRAME_JIT)
def speed_lost(model, w, stamp, seen, kt, fr, t_us):
    """True unless the rotor's ESC speed w (rad/s, its reply stamped `stamp` us; `seen` 1 once read)
    is fresh at t_us and its thrust on the static map, kT w^2, reaches MOT_FS_FR (`fr`) of the
    lagged `model` thrust (N): then the motor turns the rotor as commanded and a low cell is the air
    or the propeller. Without a fresh speed it cannot say (True: judged as a lost speed)."""
    if seen < 0.5 or t_us - stamp > SPEED_FRESH_US:
        return True
    return kt * w * w < fr * model


@njit(**FRAME_JIT)
def lag_throttles(o, tau, throttle, t_us):
    """Each rotor's commanded throttle through the motor's first-order lag `tau` (s; 0: none) over
    the time since the last round (the first round starts from rest, as the motors do). Every round,
    armed or not (a motor spins down after a disarm with the same lag), before any check reads it:
    both dead-motor paths (this module's and flightstack/health/loadcell.py's residual) compare
    the cell with the static map at this throttle."""
    dt = (t_us - o.mot_t) * 1e-6 if o.mot_t > 0.0 else 0.0
    if tau <= 0.0:
        a = 1.0
    elif dt > 0.0:
        a = 1.0 - math.exp(-dt / tau)
    else:
        a = 0.0
    for i in range(throttle.shape[0]):
        o.mot_u[i] += a * (throttle[i] - o.mot_u[i])
    o.mot_t = t_us


@njit(**FRAME_JIT)
def check_round(o, q, det, p, readings, inertial, rs, held_t, t_us):
    """A load-cell round (N; NaN: that ADC did not answer) of an armed quad: counts each rotor's
    successive consistent readings; at MOT_FS_N the rotor gets the MOTOR verdict. Returns that
    rotor, or -1. One failed rotor at most (a quad cannot fly on two). The model thrust is the
    static map at o.mot_u (lag_throttles, run first in the round); rs the rotor loops' records
    (flightstack/control/modes.py ROTOR: the ESC's speed, its stamp, whether read); held_t
    MOT_FS_HELD_T (s)."""
    if q[ol.Q_QUAD] < 0.5 or p[tl.P_ARMED] < 0.5 or o.failed > 0.5:
        return -1
    # scalars, not a slice: a view costs each per-rotor call a reference-count pair
    q_mot = (q[ol.Q_MOT], q[ol.Q_MOT + 1], q[ol.Q_MOT + 2], q[ol.Q_MOT + 3], q[ol.Q_MOT + 4])
    alpha = (o.alpha[0], o.alpha[1])
    low, n_low, model_low = -1, 0, 0.0
    for i in range(readings.shape[0]):
        if not math.isfinite(readings[i]) or det[i].fault != lc.OK:
            continue
        model = thrust_for_throttle(o.mot_u[i], p[tl.P_KT], p[tl.P_KQ], p[tl.P_LAM], p[tl.P_RES], p[tl.P_VBUS])
        if reads_low(model, readings[i] + inertial[i], q_mot):
            low, n_low, model_low = i, n_low + 1, model
    for i in range(readings.shape[0]):
        if i != low or n_low != 1:
            o.mot_n[i] = 0.0
    # more than one rotor low at once is a shock along the body's z (a touchdown), not a motor
    if n_low != 1:
        return -1
    hub = (q[ol.Q_HUB + 2 * low], q[ol.Q_HUB + 2 * low + 1])
    if not consistent(model_low, readings[low] + inertial[low], alpha, hub, q_mot):
        o.mot_n[low] = 0.0
        return -1
    o.mot_n[low] += 1.0
    r = rs[low]
    if speed_lost(model_low, r.w, r.stamp, r.wseen, p[tl.P_KT], q_mot[M_FR], t_us):
        dead = o.mot_n[low] >= q_mot[M_N]
    else:  # at the commanded speed: the rounds in a row must span the air's dips
        dead = o.mot_n[low] >= max(q_mot[M_N], held_t * scheduler.LOADCELL_HZ)
    if dead:
        lc.latch(det, low, lc.MOTOR, t_us)
        return low
    return -1
