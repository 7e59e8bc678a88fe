"""Vehicle-level load-cell consistency (quad): the measured thrusts against what the IMU sees.

The per-rotor model check (loadcell.py, IMPLAUSIBLE) must tolerate everything that moves a rotor's
real thrust off its static map (the fan's inflow: 0.3 N at hover), so a slowly drifting cell is
found only after it has drifted past that (1.2 s at 0.5 N/s). The airframe's own accelerometer and
gyro measure the thrust the rotors really make, whatever the inflow; a drifting cell in feedback
makes its rotor deliver target minus drift while reading the target, so:

    sum residual     r_T   = sum_i T_i + m (f_z - b_z)                      (N)
    torque residual  r_tau = sum_i (-y_i, x_i) T_i - J omega_dot            (N m, roll and pitch)

with T_i the loops' measured thrusts (the load-cell readings, inertial force added back, through
the loops' Butterworth, TFB_FILT_*), m POS_MASS, f_z the IMU's specific force along body z (FRD,
about -g in hover), b_z the estimator's vertical acceleration bias (its NED z bias: the same axis
to first order in tilt), J = FRC_IXX (the airframe's roll and pitch inertia, the one the
failed-rotor law uses) and omega_dot the gyro rates differentiated (once, at the IMU intake:
the outer state's alpha, flightstack/control/outer.py);
thrust along -z at hub (x_i, y_i) gives the moment (-y_i T_i, x_i T_i). The IMU terms go through the
same Butterworth (designed for the frame rate, stepped once a frame), so both sides carry the same
lag (0.11 s at the paper's 2 Hz: unmatched, a take-off left 0.7 N in r_T). Sound cells leave r_T at
the forces that do not pass through the cells: airframe drag, which opposes climbs (and the fan's
up-flow, and a landing's ground push), all making r_T negative except a climb's or a downdraft's few
hundredths of a newton; the check is therefore one-sided, r_T > LC_FS_SUM_N (a cell reading high:
the SIM drift, +0.5 N/s) for LC_FS_SUM_T, counted only while the measured sum changes slower than
LC_FS_SUM_RATE (what is left of the two paths' timing difference scales with that rate; a drift in
feedback moves the sum by its own 0.5 N/s). A cell drifting low reads like ground contact and is
left to the per-rotor checks.

Attribution: a cell reading delta too high leaves r_tau = delta (-y_i, x_i) on its own arm; the
rotor whose arm vector times r_T lies nearest r_tau gets the verdict (SUM), if nearer than
LC_FS_SUM_ARM of that vector's length (the other arms are at least its length away on a quad X),
else no verdict yet. Runs only armed with every rotor in feedback and no verdict (a rotor in bypass
has no measured thrust the loop trusts; its cell may be the bad one). Pure: arrays and time in,
verdict out; compiled, once per outer frame.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from flightstack import scheduler
from flightstack.bundle import FRAME_JIT, records
from flightstack.control import butterworth
from flightstack.control import outer as ol
from flightstack.control import thrust_loop as tl
from flightstack.health import loadcell as lc
from flightstack.params import ParamTable

MAX_SECTIONS = 4  # TFB_FILT_ORD <= 8
N_CH = 3  # filtered IMU channels: m (f_z - b_z) N, Ixx alpha_x and Iyy alpha_y N m

# the detector's state
SUM = np.dtype(
    [
        ("t", np.float64),  # us, last IMU sample used (0: none yet, the filters start at the next)
        ("r_sum", np.float64),  # N, sum residual
        ("tau", np.float64, 2),  # N m, roll and pitch torque residuals
        ("t_on", np.float64),  # us, since when the sum residual is beyond its bound (-1: it is not)
        ("meas", np.float64),  # N, measured thrust sum at the last frame
        ("rate", np.float64),  # N/s, its rate of change
        ("zi", np.float64, (N_CH, MAX_SECTIONS, 2)),  # the IMU channels' Butterworth states
    ],
    align=True,
)

# its parameters: thresholds, then the frame-rate Butterworth
VQ_ENABLE, VQ_SUM_N, VQ_SUM_T, VQ_ARM, VQ_RATE, VQ_IXX, VQ_IYY = range(7)
# roll and pitch inertia: the quad's one airframe inertia FRC_IXX (a symmetric X)
VQ_NAMES = ("LC_FS_ENABLE", "LC_FS_SUM_N", "LC_FS_SUM_T", "LC_FS_SUM_ARM", "LC_FS_SUM_RATE", "FRC_IXX", "FRC_IXX")
VQ_NSEC = 7  # sections in use
VQ_SOS = 8  # (MAX_SECTIONS x 6)
N_VQ = VQ_SOS + MAX_SECTIONS * 6


def new_detector() -> np.ndarray:
    """The detector's state: a record array of one (SUM); the compiled functions take its record v."""
    v = records(1, SUM)
    v["t_on"] = -1.0
    return v


@njit(**FRAME_JIT)
def _reset(v):
    v.t = v.r_sum = v.meas = v.rate = 0.0
    v.tau[:] = 0.0
    v.zi[:] = 0.0
    v.t_on = -1.0


def thresholds(params: ParamTable, out: np.ndarray | None = None) -> np.ndarray:
    """The parameter array: LC_FS_ thresholds and the TFB_FILT_ Butterworth at the frame rate."""
    q = np.zeros(N_VQ) if out is None else out
    for i, name in enumerate(VQ_NAMES):
        q[i] = params[name]
    fs = 1.0 / scheduler.OUTER_DT  # a cut-off past the frame rate's Nyquist: as near it as designable
    sos = butterworth.design(int(params["TFB_FILT_ORD"]), min(params["TFB_FILT_HZ"], 0.45 * fs), fs)
    q[VQ_NSEC] = sos.shape[0]
    q[VQ_SOS : VQ_SOS + sos.size] = sos.ravel()
    return q


@njit(**FRAME_JIT)
def residuals(meas, hubs, imu):
    """(r_T N, r_roll N m, r_pitch N m): measured thrusts meas (N), hubs (x0, y0, x1, ... m FRD),
    the filtered IMU channels imu = (m (f_z - b_z), Ixx alpha_x, Iyy alpha_y)."""
    s, tr, tp = 0.0, 0.0, 0.0
    for i in range(meas.shape[0]):
        s += meas[i]
        tr -= hubs[2 * i + 1] * meas[i]
        tp += hubs[2 * i] * meas[i]
    return s + imu[0], tr - imu[1], tp - imu[2]


@njit(**FRAME_JIT)
def attribute(r_sum, tau, hubs, arm_fr):
    """The rotor whose arm (-y_i, x_i) (hubs flat as in residuals) times r_sum lies nearest the
    torque residual tau (2), -1 if none is within arm_fr of that vector's length."""
    best, best_e = -1, math.inf
    for i in range(hubs.shape[0] // 2):
        ex = tau[0] + hubs[2 * i + 1] * r_sum
        ey = tau[1] - hubs[2 * i] * r_sum
        e = math.sqrt(ex * ex + ey * ey)
        if e < best_e:
            best, best_e = i, e
    if best < 0:
        return -1
    length = abs(r_sum) * math.sqrt(hubs[2 * best] ** 2 + hubs[2 * best + 1] ** 2)
    return best if best_e <= arm_fr * length else -1


@njit(cache=True, inline="always")
def _filtered(v, sos, ns, c, x, start):
    """IMU channel c's value x through its Butterworth; start: from its steady state at x."""
    zi = v.zi[c, :ns]
    if start:
        butterworth.steady_state_into(sos, zi, x)
    return butterworth.sos_step(sos, zi, x)


@njit(**FRAME_JIT)
def _filtered_imu(v, vq, raw, start):
    """The IMU channels raw (N_CH = 3) through the Butterworth, as a tuple (no allocation: the frame's
    stages compile without NRT); start: from its steady state at raw."""
    ns = int(vq[VQ_NSEC])
    sos = vq[VQ_SOS : VQ_SOS + 6 * ns].reshape(ns, 6)
    return (_filtered(v, sos, ns, 0, raw[0], start), _filtered(v, sos, ns, 1, raw[1], start),
            _filtered(v, sos, ns, 2, raw[2], start))  # fmt: skip


@njit(**FRAME_JIT)
def check_thrust_sum(v, vq, d, p, st, enabled, hubs, mass, imu_t, alpha, f_z, bias_z, t_us):
    """One outer frame at t_us: v, vq this detector's arrays; d the per-rotor detector rows (a
    verdict latches there as lc.SUM; its action, the bypass, is the fault manager's); p the thrust loops' parameters (armed flag), st their states (thrust_loop.STATE records: meas), enabled the
    feedback flags; hubs (x0, y0, x1, ...) m; mass kg; the latest IMU sample: imu_t us, the angular
    acceleration alpha (roll, pitch) rad/s^2 from its gyro, f_z m/s^2 and the estimator's bias_z m/s^2. Returns the rotor given a
    verdict, or -1."""
    all_on = True
    for i in range(enabled.shape[0]):
        if enabled[i] < 0.5 or d[i].fault != lc.OK:
            all_on = False
    if vq[VQ_ENABLE] < 0.5 or p[tl.P_ARMED] < 0.5 or not all_on or imu_t <= 0.0:
        _reset(v)
        return -1
    start = v.t <= 0.0
    v.t = imu_t
    raw = (mass * (f_z - bias_z), vq[VQ_IXX] * alpha[0], vq[VQ_IYY] * alpha[1])
    meas = st["meas"]
    v.r_sum, v.tau[0], v.tau[1] = residuals(meas, hubs, _filtered_imu(v, vq, raw, start))
    total = np.sum(meas)
    v.rate = 0.0 if start else (total - v.meas) / scheduler.OUTER_DT
    v.meas = total
    if v.r_sum <= vq[VQ_SUM_N] or abs(v.rate) > vq[VQ_RATE]:
        v.t_on = -1.0
        return -1
    if v.t_on < 0.0:
        v.t_on = t_us
    if (t_us - v.t_on) * 1e-6 < vq[VQ_SUM_T]:
        return -1
    i = attribute(v.r_sum, (v.tau[0], v.tau[1]), hubs, vq[VQ_ARM])
    if i >= 0:
        lc.latch(d, i, lc.SUM, t_us)
    return i


@njit(**FRAME_JIT)
def check_frame(v, vq, d, p, st, enabled, o, q, kx, t_us):
    """check_thrust_sum on the controller's arrays (outer state o, outer parameters q, Kalman state
    kx: flightstack.control.outer's layouts); quad only."""
    if q[ol.Q_QUAD] < 0.5:
        return -1
    n = enabled.shape[0]
    return check_thrust_sum(
        v, vq, d, p, st, enabled, q[ol.Q_HUB : ol.Q_HUB + 2 * n], q[ol.Q_LIM], o.imu_t if o.imu > 0.5 else 0.0,
        (o.alpha[0], o.alpha[1]), o.acc[2], kx[2, 2], t_us,
    )
