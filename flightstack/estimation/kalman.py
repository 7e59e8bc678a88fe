"""Position/velocity/accelerometer-bias Kalman filter fusing motion-capture position and IMU acceleration.

Per NED axis, state (p, v, b): b is the bias of the IMU-derived NED acceleration a_m (the specific
force rotated to NED by the IMU's Euler angles, gravity added back), a_m = a + b + noise. The
acceleration drives the prediction as a known input:
    x <- F x + B a_m,  F = [[1, dt, -dt^2/2], [0, 1, -dt], [0, 0, 1]],  B = [dt^2/2, dt, 0]
    Q = B B^T sigma_a^2 + diag(0, 0, sigma_b^2 dt)
(filterpy's Q_discrete_white_noise for the acceleration, piecewise white, plus the bias's random
walk, EST_ABIAS_RW^2 per second), and each mocap position updates with H = [1, 0, 0]
    K = P H^T / (H P H^T + sigma_p^2),   P <- (I - K H) P (I - K H)^T + K sigma_p^2 K^T
(the Joseph form filterpy's KalmanFilter.update uses).

Why a bias per NED axis rather than the accelerometer's body-frame bias rotated: the three axes stay
three decoupled 3-state filters (9-state coupled otherwise, several times the per-sample cost), and
the NED bias also takes up what a body-frame accelerometer bias cannot: the fused attitude's own
offset (imu.toml angle_bias_std 0.1 deg tilts gravity into 0.017 m/s^2 of horizontal error, as large
as a third of the accelerometer's 0.05 m/s^2). Both are fixed in the body; at the constant yaw the
position loop holds they are constant in NED. A yaw turn rotates the horizontal part, which the
filter then re-learns as its random walk allows; the vertical part, the one a blind landing needs,
does not depend on yaw (to first order in tilt it is the body-z bias).

Late frames (the mocap's latency): the filter fuses on a delayed horizon. Its covariance P and a
copy of its state live at the exposure time of the last fused frame; the NED accelerations of the
IMU samples since are kept (the clock array's buffer) and the current state x is the horizon state
predicted through them (the mean only; the covariance stays at the horizon). A frame exposed at t_s
advances the horizon through the buffered samples up to t_s (the sample spanning t_s split there,
its acceleration held, as an on-time frame splits it), is fused there with the plain update above,
and the current state is recomputed from the horizon. For frames arriving in exposure order this
is the exact Kalman filter with every frame fused at its exposure time: the same result as the
augmented-state (stochastic cloning) formulation, and what PX4's EKF2 does with its delayed fusion
horizon and output predictor. Larsen et al. 1998 ("Incorporation of time delayed measurements in a
discrete-time Kalman filter", IEEE CDC) compare such exact recalculation with cheaper approximate
methods, among them their own extrapolation; here the recalculation is cheap: one covariance
prediction per IMU sample, done when the frame comes instead of when the sample comes, and the
mean replayed over the latency (a few samples). A frame older than the mocap age limit (EST_MOC_AGE,
the one limit the bridge, the vehicle's input, this filter and the failsafe share:
flightstack/health/mocap.py; kept in the clock, CLOCK max_age) before the newest sample, or exposed
before the last fused frame, is not fused; samples older than that limit are folded into the horizon
(so with the mocap lost the horizon trails the current time by that much).

This is filterpy's KalmanFilter math written out as compiled scalar code over preallocated arrays:
filterpy's generic matrix version costs tens of microseconds per call from Python, too much for the
100 Hz per-frame budget; the tests check this filter against filterpy sample by sample.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from flightstack.bundle import FRAME_JIT, records
from flightstack.health.mocap import DEFAULT_MAX_AGE_MS


MAX_AGE_CAP_US = 500_000.0  # us: the largest age limit the buffer holds (EST_MOC_AGE's maximum)
DEFAULT_MAX_AGE_US = DEFAULT_MAX_AGE_MS * 1000.0
N_BUF = 64  # buffered IMU samples (500 ms at 100 Hz is 50); a full buffer folds its oldest into the horizon

F8 = np.float64
# the filter's clock: its times, the horizon state, the IMU samples since the horizon (one record;
# PosVelKalman holds an array of one, new_clock(), and the functions here take its record c)
CLOCK = np.dtype(
    [
        ("on", F8),  # 1 once the clock is set (the first propagate or reset)
        ("t", F8),  # us, the time stamp the current state x refers to
        ("th", F8),  # us, the horizon's time stamp (the covariance P refers to it)
        ("n", F8),  # buffered samples
        ("head", F8),  # ring index of the oldest buffered sample
        ("alast", F8, 3),  # NED acceleration of the newest sample, m/s^2 (held for a frame newer than it)
        ("xh", F8, 9),  # horizon state, per axis (p, v, b)
        ("max_age", F8),  # us, the age limit: a frame older than the newest sample by more is not fused
        ("buf", F8, (N_BUF, 4)),  # ring of samples: t us, NED acceleration (3) m/s^2
    ],
    align=True,
)


def new_clock() -> np.ndarray:
    return records(1, CLOCK)


@njit(**FRAME_JIT)
def ned_accel(att, f_body, gravity):
    """The NED acceleration (m/s^2) from the specific force f_body (FRD, m/s^2) at attitude
    att = (roll, pitch, yaw) rad; gravity (m/s^2) added back along NED z."""
    cr, sr = math.cos(att[0]), math.sin(att[0])
    cp, sp = math.cos(att[1]), math.sin(att[1])
    cy, sy = math.cos(att[2]), math.sin(att[2])
    fx, fy, fz = f_body[0], f_body[1], f_body[2]
    a0 = cy * cp * fx + (cy * sp * sr - sy * cr) * fy + (cy * sp * cr + sy * sr) * fz
    a1 = sy * cp * fx + (sy * sp * sr + cy * cr) * fy + (sy * sp * cr - cy * sr) * fz
    a2 = -sp * fx + cp * sr * fy + cp * cr * fz + gravity
    return (a0, a1, a2)


@njit(**FRAME_JIT)
def predict_mean(s, a, dt):
    """One axis's state s = (p, v, b) forward by dt with the measured acceleration a (m/s^2)."""
    u = a - s[2]
    s[0] += dt * s[1] + 0.5 * dt * dt * u
    s[1] += dt * u


@njit(**FRAME_JIT)
def predict_cov(P, k, dt, acc_var, bias_var):
    """Axis k's covariance P[k] (3x3) <- F P F^T + Q over dt (module docstring)."""
    h = 0.5 * dt * dt
    c = P[k]
    for j in range(3):  # rows of F P: row0 + dt row1 - h row2, row1 - dt row2, row2
        c[0, j] += dt * c[1, j] - h * c[2, j]
        c[1, j] -= dt * c[2, j]
    for i in range(3):  # columns of (F P) F^T, the same combination
        c[i, 0] += dt * c[i, 1] - h * c[i, 2]
        c[i, 1] -= dt * c[i, 2]
    c[0, 0] += h * h * acc_var
    c[0, 1] += h * dt * acc_var
    c[1, 0] += h * dt * acc_var
    c[1, 1] += dt * dt * acc_var
    c[2, 2] += bias_var * dt


@njit(**FRAME_JIT)
def update_axis(xh, P, k, z, pos_var):
    """Fuse a position z (m; variance pos_var m^2) into axis k of the horizon state xh (9: p, v, b per
    axis) and P[k], Joseph form."""
    c = P[k]
    s = c[0, 0] + pos_var
    k0, k1, k2 = c[0, 0] / s, c[1, 0] / s, c[2, 0] / s
    y = z - xh[3 * k]
    xh[3 * k] += k0 * y
    xh[3 * k + 1] += k1 * y
    xh[3 * k + 2] += k2 * y
    r0, r1, r2 = c[0, 0], c[0, 1], c[0, 2]
    for i in range(3):  # (I - K H) P: row i minus K_i row 0
        ki = k0 if i == 0 else (k1 if i == 1 else k2)
        c[i, 0] -= ki * r0
        c[i, 1] -= ki * r1
        c[i, 2] -= ki * r2
    for i in range(3):  # (.) (I - K H)^T + K R K^T: column j minus column 0 times K_j
        ki = k0 if i == 0 else (k1 if i == 1 else k2)
        a0 = c[i, 0]
        c[i, 0] += -a0 * k0 + ki * k0 * pos_var
        c[i, 1] += -a0 * k1 + ki * k1 * pos_var
        c[i, 2] += -a0 * k2 + ki * k2 * pos_var


@njit(**FRAME_JIT)
def _advance_horizon(P, clock, t_us, a, acc_var, bias_var):
    """Predict the horizon (state and covariance) to t_us with the acceleration a (3 scalars: a
    buffer row's slice and the record's field would be two types, two compiles)."""
    dt = (t_us - clock.th) * 1e-6
    if dt <= 0.0:
        return
    for k in range(3):
        predict_mean(clock.xh[3 * k : 3 * k + 3], a[k], dt)
        predict_cov(P, k, dt, acc_var, bias_var)
    clock.th = t_us


@njit(**FRAME_JIT)
def _fold_oldest(P, clock, acc_var, bias_var):
    """Move the oldest buffered sample into the horizon."""
    r = int(clock.head)
    _advance_horizon(P, clock, clock.buf[r, 0], (clock.buf[r, 1], clock.buf[r, 2], clock.buf[r, 3]), acc_var, bias_var)
    clock.head = (clock.head + 1) % N_BUF
    clock.n -= 1


@njit(**FRAME_JIT)
def propagate_to(x, P, clock, t_us, att, f_body, gravity, acc_var, bias_var):
    """An IMU sample at t_us (specific force f_body FRD m/s^2 at attitude att rad; gravity m/s^2):
    the current state predicted to it, the sample buffered (no-op for a time at or before the
    filter's clock); sets the clock."""
    if clock.on < 0.5:
        clock.t = clock.th = t_us
        clock.on = 1.0
        return
    if t_us <= clock.t:
        return
    a = ned_accel(att, f_body, gravity)
    dt = (t_us - clock.t) * 1e-6
    for k in range(3):
        predict_mean(x[k], a[k], dt)
        clock.alast[k] = a[k]
    if clock.n >= N_BUF:
        _fold_oldest(P, clock, acc_var, bias_var)
    r = int((clock.head + clock.n) % N_BUF)
    clock.buf[r, 0] = t_us
    clock.buf[r, 1], clock.buf[r, 2], clock.buf[r, 3] = a
    clock.n += 1
    clock.t = t_us
    while clock.n > 0 and clock.buf[int(clock.head), 0] < t_us - clock.max_age:
        _fold_oldest(P, clock, acc_var, bias_var)


@njit(**FRAME_JIT)
def fuse_at(x, P, clock, position, t_us, pos_var, acc_var, bias_var):
    """Fuse a position (NED, m) exposed at t_us at that time (module docstring); False, nothing
    fused, for a frame more than clock.max_age older than the clock or older than the horizon."""
    if clock.t - t_us > clock.max_age or t_us < clock.th:
        return False
    while clock.n > 0 and clock.buf[int(clock.head), 0] <= t_us:
        _fold_oldest(P, clock, acc_var, bias_var)
    if clock.n > 0:  # the next sample spans t_us: its acceleration up to t_us
        r = int(clock.head)
        _advance_horizon(P, clock, t_us, (clock.buf[r, 1], clock.buf[r, 2], clock.buf[r, 3]), acc_var, bias_var)
    else:  # newer than every sample: the newest acceleration held, the clock moves on to t_us
        _advance_horizon(P, clock, t_us, (clock.alast[0], clock.alast[1], clock.alast[2]), acc_var, bias_var)
        clock.t = max(clock.t, t_us)
    xh = clock.xh
    for k in range(3):
        update_axis(xh, P, k, position[k], pos_var)
    # the current state: the horizon predicted through the samples since
    for k in range(3):
        for j in range(3):
            x[k, j] = xh[3 * k + j]
    t = clock.th
    for n in range(int(clock.n)):
        r = int((clock.head + n) % N_BUF)
        dt = (clock.buf[r, 0] - t) * 1e-6
        for k in range(3):
            predict_mean(x[k], clock.buf[r, 1 + k], dt)
        t = clock.buf[r, 0]
    return True


@njit(**FRAME_JIT)
def current_cov(P, clock, acc_var, bias_var, out):
    """The covariance (3x3x3) of the current state x: the horizon's predicted through the buffer."""
    for k in range(P.shape[0]):  # element by element: a slice copy may take a temporary (an allocation)
        for i in range(P.shape[1]):
            for j in range(P.shape[2]):
                out[k, i, j] = P[k, i, j]
    t = clock.th
    for n in range(int(clock.n)):
        r = int((clock.head + n) % N_BUF)
        for k in range(3):
            predict_cov(out, k, (clock.buf[r, 0] - t) * 1e-6, acc_var, bias_var)
        t = clock.buf[r, 0]


@njit(**FRAME_JIT)
def restart_at(x, P, clock, position, t_us, pos_var, vel_var):
    """Re-acquire (the mocap gate's verdict after a lasting consistent rejection, EKF3's reset on
    innovation timeout): position onto the frame, velocity zero, their variances re-opened to the
    frame's (pos_var m^2) and vel_var (m/s)^2, cross terms dropped; the bias and its variance kept."""
    reset_at(x, clock, position, t_us)
    for k in range(3):
        c = P[k]
        for j in range(3):
            c[0, j] = c[j, 0] = c[1, j] = c[j, 1] = 0.0
        c[0, 0] = pos_var
        c[1, 1] = vel_var


@njit(**FRAME_JIT)
def reset_at(x, clock, position, t_us):
    """Start at a known position at rest (first mocap frame); the bias estimate is kept."""
    for k in range(3):
        x[k, 0] = position[k]
        x[k, 1] = 0.0
        for j in range(3):
            clock.xh[3 * k + j] = x[k, j]
    clock.t = clock.th = t_us
    clock.n = 0.0
    clock.head = 0.0
    clock.on = 1.0


class PosVelKalman:
    """The filter's arrays: current state x (3x3: p, v, b per NED axis), horizon covariance P
    (3x3x3), clock (an array of one CLOCK record: times, horizon state, IMU buffer)."""

    def __init__(self, pos_std: float, acc_std: float, bias_rw: float, bias_std: float,
                 init_pos_std: float = 1.0, init_vel_std: float = 1.0) -> None:  # fmt: skip
        self.x = np.zeros((3, 3))
        self.P = np.zeros((3, 3, 3))
        self.P[:, 0, 0] = init_pos_std**2
        self.P[:, 1, 1] = init_vel_std**2
        self.P[:, 2, 2] = bias_std**2
        self.clock = new_clock()
        self.c = self.clock[0]  # its record (a view), as the compiled functions take it
        self.init_vel_var = init_vel_std**2
        self.set_noise(pos_std, acc_std, bias_rw)
        self.set_max_age(DEFAULT_MAX_AGE_US)

    @property
    def t_us(self) -> int | None:
        """The time stamp the state refers to (us), None before the first propagate or reset."""
        return int(self.c["t"]) if self.c["on"] > 0.5 else None

    @property
    def horizon(self) -> tuple[int, np.ndarray]:
        """(time us, state 3x3) of the fusion horizon, the time P refers to."""
        return int(self.c["th"]), self.c["xh"].reshape(3, 3).copy()

    def covariance(self) -> np.ndarray:
        """The current state's covariance (3x3x3), predicted from the horizon."""
        out = np.empty((3, 3, 3))
        current_cov(self.P, self.c, self.acc_var, self.bias_var, out)
        return out

    def set_noise(self, pos_std: float, acc_std: float, bias_rw: float) -> None:
        """pos_std m, acc_std m/s^2, bias_rw m/s^2/sqrt(s) (1 sigma)."""
        self.pos_var = pos_std * pos_std
        self.acc_var = acc_std * acc_std
        self.bias_var = bias_rw * bias_rw

    def set_max_age(self, max_age_us: float) -> None:
        """The mocap age limit (us, EST_MOC_AGE): a frame older than the newest sample by more is not fused."""
        if not 0.0 <= max_age_us <= MAX_AGE_CAP_US:
            raise ValueError(f"mocap age limit {max_age_us!r} us: expected 0..{MAX_AGE_CAP_US:g}")
        self.c["max_age"] = max_age_us

    def reset(self, position: tuple[float, float, float], t_us: int) -> None:
        reset_at(self.x, self.c, position, t_us)

    def restart(self, position: tuple[float, float, float], t_us: int) -> None:
        """Re-acquire at a frame (restart_at): the estimate jumps onto it, at rest."""
        restart_at(self.x, self.P, self.c, position, t_us, self.pos_var, self.init_vel_var)

    def propagate(self, t_us: int, att, f_body, gravity: float) -> None:
        propagate_to(self.x, self.P, self.c, t_us, att, f_body, gravity, self.acc_var, self.bias_var)

    def fuse(self, position) -> None:
        """Fuse a position exposed at the clock's time."""
        self.fuse_late(position, int(self.c["t"]))

    def fuse_late(self, position, t_us: int) -> bool:
        """Fuse a position exposed at t_us; False (nothing fused) for a frame older than the age
        limit or than the last fused one."""
        return fuse_at(self.x, self.P, self.c, position, t_us, self.pos_var, self.acc_var, self.bias_var)
