"""Failed-rotor control of a quad-X (Mueller and D'Andrea, ICRA 2014, "Stability and control of a
quadrocopter despite the complete loss of one, two, or three propellers"; IJRR 2016, "Relaxed hover
solutions for multicopters"): the vehicle gives up yaw, spins about a body-fixed primary axis n and
points n where the position loop wants the thrust; total thrust holds the height.

Relaxed hover (all in body FRD, constant in the body frame): the angular velocity w is parallel to
n, n is the world's up seen from the body, and with the failed rotor k off, the two rotors beside
it at thrust f each and the opposite one at rho f (FRC_RHO, the designer's free ratio of the
paper's single-failure case; rho = 0 switches the opposite rotor off too, the paper's two-opposed
case):
    F n_up = m g                     F = (2 + rho) f, n_up = -n_z (thrust acts along -z)
    gamma r = kappa sum(s_i f_i)     yaw: net rotor reaction against the airframe's rotational drag
    w x (I w + h e_z) = tau(f)       roll/pitch: the opposite rotor's moment is carried gyroscopically
with h = -I_R sum(s_i w_i) the rotors' angular momentum along body z (s_i = +1 CCW seen from above),
w_i = sqrt(f_i / kT). For Ixx = Iyy: (p, q) = (-tau_y, tau_x) / c, c = (Izz - Ixx) r + h, solved by a
fixed point on f (n_z depends weakly on it). With rho = 0 (the default: docs/faults.md says why)
n is body z, p = q = 0 and r = kappa m g s / gamma.

Linearised about it (yaw rate r held, as in the paper), with the reduced-attitude state
s = (p - p_bar, q - q_bar, n_x - n_bar_x, n_y - n_bar_y), n the desired thrust direction seen from
the body (d n / dt = -w x n):
    dp = a dq + tau_x / Ixx,  dq = -a dp + tau_y / Ixx,   a = ((Ixx - Izz) r - h) / Ixx
    dn_x = -n_z dq + r dn_y + ...,  dn_y = n_z dp - r dn_x + ...
plus, beyond the paper, the rotors' thrust lag (first order, the stack's motor model: the body
torque is a state) and the IMU's one-step latency (the law predicts the state one step ahead with
its own last command). A discrete LQR (Bryson weights FRC_LQR_W rad/s, FRC_LQR_N, FRC_LQR_U N m) on
the zero-order-hold model gives the gain, on the torque axes the live rotors can push both ways (two
with three rotors, one with the opposite rotor off). The vehicle starts from rest and spins up
(Izz / gamma ~ 2 s), so the design is a schedule over spin levels (`LEVELS`, quasi-equilibria on the
way up: `equilibrium(spin < 1)`) that the law interpolates on the measured yaw rate.

The designs are computed in Python per failed rotor (`schedules`, cached) when a parameter changes;
`failed_rotor_step` is the compiled per-step law (samples + dt in, rotor thrusts out).
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import NamedTuple

import numpy as np
from numba import njit
from scipy.linalg import expm, solve_discrete_are

from flightstack.bundle import FRAME_JIT, records
from flightstack.control.mixer import _SPIN, hub_positions

# one failed rotor's design row
D_K = 0  # LQR gain (2 x 6), torque deviation N m per state
D_AD = 12  # discrete state matrix (6 x 6) over one step
D_BD = 48  # discrete input matrix (6 x 2)
D_W = 60  # equilibrium body rates p, q, r (rad/s)
D_N = 63  # equilibrium primary axis n (body FRD, unit)
D_TAU = 66  # equilibrium roll/pitch torque (N m)
D_ALLOC = 68  # (4 x 3): rotor thrusts per (total thrust N, roll torque, pitch torque); failed row 0
N_DESIGN = 80

# the law's state (a record, kept by the caller between steps: the outer state's fr_law; new_law)
LAW = np.dtype(
    [
        ("tau", np.float64, 2),  # predicted roll/pitch torque deviation, N m
        ("u", np.float64, 2),  # last commanded torque deviation, N m
    ],
    align=True,
)


def new_law():
    """A law state on its own (the tests'; the controller's is its outer state's fr_law)."""
    return records(1, LAW)[0]


class Airframe(NamedTuple):
    mass: float  # kg
    gravity: float  # m/s^2
    ixx: float  # kg m^2 (= Iyy)
    izz: float  # kg m^2
    arm: float  # m, hub distance from the centre of mass
    yaw_k: float  # m, rotor reaction torque per N of thrust (kQ / kT)
    rotor_i: float  # kg m^2, rotor + bell inertia
    kt: float  # N/(rad/s)^2
    gamma: float  # N m s/rad, rotational drag about body z
    mot_tau: float  # s, rotor thrust time constant


class Equilibrium(NamedTuple):
    rates: np.ndarray  # (3,) rad/s body FRD
    n: np.ndarray  # (3,) primary axis (world up in body)
    thrusts: np.ndarray  # (4,) N
    torque: np.ndarray  # (2,) N m, roll/pitch the rotors give at equilibrium
    c: float  # (Izz - Ixx) r + h, N m s


def opposite(k: int) -> int:
    """The rotor diagonally opposite rotor k in ArduCopter quad-X order (0-1, 2-3)."""
    return k ^ 1


def _quasi(af: Airframe, failed: int, share_opp: float, r: float | None) -> Equilibrium:
    """Thrusts, rates and axis with the opposite rotor at share_opp x its neighbours; r None: the
    yaw rate of the yaw balance (the relaxed hover), else that rate (a spin-up quasi-equilibrium)."""
    hubs = np.array(hub_positions("quad", af.arm))
    spins = np.array(_SPIN)
    share = np.ones(4)
    share[failed] = 0.0
    share[opposite(failed)] = share_opp
    n_up = 1.0
    for _ in range(60):  # fixed point on f: n_z depends on f only through the small tilt
        thrusts = af.mass * af.gravity / (n_up * share.sum()) * share
        rz = af.yaw_k * float(spins @ thrusts) / af.gamma if r is None else r
        h = -af.rotor_i * float(spins @ np.sqrt(thrusts / af.kt))
        tau = np.array([-(hubs[:, 1] @ thrusts), hubs[:, 0] @ thrusts])
        c = (af.izz - af.ixx) * rz + h
        if c == 0.0:  # no gyroscopic stiffness to carry the opposite rotor's moment: no equilibrium
            raise ValueError("failed-rotor equilibrium does not exist: (FRC_IZZ - FRC_IXX) x yaw rate + rotor momentum is 0")
        w = np.array([-tau[1] / c, tau[0] / c, rz])
        n = -math.copysign(1.0, rz) * w / np.linalg.norm(w) if rz != 0.0 else np.array([0.0, 0.0, -1.0])
        if abs(-n[2] - n_up) < 1e-14:
            break
        n_up = -n[2]
    return Equilibrium(w, n, thrusts, tau, c)


def equilibrium(af: Airframe, failed: int, rho: float, spin: float = 1.0) -> Equilibrium:
    """The relaxed hover (spin = 1) with rotor `failed` off and the opposite rotor at rho x its
    neighbours'. spin in [0, 1): the quasi-equilibrium the law schedules on while the vehicle spins
    up, at yaw rate spin x the final one. The gyroscopic stiffness c = (Izz - Ixx) r + h that carries
    the opposite rotor's moment starts at the rotors' own momentum h and passes through zero as the
    body's spin (opposite to the rotors') grows, so the opposite rotor's share there is
    rho spin^2 (c / c_final)^2: the primary axis stays along body z at rest and through c = 0."""
    final = _quasi(af, failed, rho, None)
    if spin == 1.0 or rho == 0.0:
        return final if spin == 1.0 else _quasi(af, failed, 0.0, spin * final.rates[2])
    share = rho * spin * spin
    for _ in range(60):  # c depends on the share through h
        eq = _quasi(af, failed, share, spin * final.rates[2])
        new = rho * spin * spin * (eq.c / final.c) ** 2
        if abs(new - share) < 1e-12:
            break
        share = new
    return eq


def continuous_model(af: Airframe, eq: Equilibrium) -> tuple[np.ndarray, np.ndarray]:
    """(A 6x6, B 6x2) of s = (dp, dq, dn_x, dn_y, dtau_x, dtau_y) with commanded torque deviation u."""
    p, q, r = eq.rates
    nx, ny, nz = eq.n
    h = eq.c - (af.izz - af.ixx) * r
    a = ((af.ixx - af.izz) * r - h) / af.ixx
    A = np.zeros((6, 6))
    A[0, 1], A[0, 4] = a, 1.0 / af.ixx
    A[1, 0], A[1, 5] = -a, 1.0 / af.ixx
    # n_z = -sqrt(1 - n_x^2 - n_y^2): d n_z = -(n_x dn_x + n_y dn_y) / n_z
    dnz = np.array([-nx / nz, -ny / nz])
    A[2, 1] = -nz
    A[2, 2:4] = -q * dnz
    A[2, 3] += r
    A[3, 0] = nz
    A[3, 2:4] = p * dnz
    A[3, 2] -= r
    A[4, 4] = A[5, 5] = -1.0 / af.mot_tau
    B = np.zeros((6, 2))
    B[4, 0] = B[5, 1] = 1.0 / af.mot_tau
    return A, B


def discretise(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order hold over dt."""
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n], M[:n, n:] = A, B
    E = expm(M * dt)
    return E[:n, :n], E[:n, n:]


def torque_directions(af: Airframe, failed: int, rho: float) -> np.ndarray:
    """(2 x m) body torque directions the live rotors can push both ways: both axes with three
    rotors (rho > 0); with the opposite rotor off only the axis the two neighbours' differential
    gives (perpendicular to their diagonal)."""
    if rho > 0.0:
        return np.eye(2)
    hubs = np.array(hub_positions("quad", af.arm))
    a = [i for i in range(4) if i not in (failed, opposite(failed))][0]
    e = np.array([-hubs[a, 1], hubs[a, 0]])
    return (e / np.linalg.norm(e)).reshape(2, 1)


def lqr_gain(Ad: np.ndarray, Bd: np.ndarray, w_max: float, n_max: float, u_max: float, dt: float) -> np.ndarray:
    """Discrete LQR, Bryson weights: rates w_max rad/s, axis n_max, torque u_max N m."""
    Q = np.diag([w_max**-2, w_max**-2, n_max**-2, n_max**-2, 0.0, 0.0]) * dt
    R = np.eye(Bd.shape[1]) * u_max**-2 * dt
    P = solve_discrete_are(Ad, Bd, Q, R)
    return np.linalg.solve(R + Bd.T @ P @ Bd, Bd.T @ P @ Ad)


def allocation(af: Airframe, failed: int, rho: float) -> np.ndarray:
    """(4 x 3): live rotors' thrusts for (total thrust, roll torque, pitch torque); the failed row
    is zero, and with rho = 0 the opposite rotor's too (least squares on the two neighbours: the
    torque component they cannot give is dropped)."""
    hubs = np.array(hub_positions("quad", af.arm))
    live = [i for i in range(4) if i != failed and (rho > 0.0 or i != opposite(failed))]
    M = np.array([np.ones(len(live)), -hubs[live, 1], hubs[live, 0]])
    out = np.zeros((4, 3))
    out[live] = np.linalg.pinv(M)
    return out


def design_row(af: Airframe, failed: int, rho: float, spin: float, w_max: float, n_max: float, u_max: float,
               dt: float) -> np.ndarray:
    """Everything the compiled law needs for one failed rotor at one spin level (layout D_*)."""
    eq = equilibrium(af, failed, rho, spin)
    A, B = continuous_model(af, eq)
    E = torque_directions(af, failed, rho)
    Ad, Bd = discretise(A, B, dt)
    row = np.zeros(N_DESIGN)
    row[D_K : D_K + 12] = (E @ lqr_gain(Ad, Bd @ E, w_max, n_max, u_max, dt)).ravel()
    row[D_AD : D_AD + 36] = Ad.ravel()
    row[D_BD : D_BD + 12] = Bd.ravel()
    row[D_W : D_W + 3] = eq.rates
    row[D_N : D_N + 3] = eq.n
    row[D_TAU : D_TAU + 2] = eq.torque
    row[D_ALLOC : D_ALLOC + 12] = allocation(af, failed, rho).ravel()
    if not np.all(np.isfinite(row)):
        raise ValueError(f"failed-rotor design for rotor {failed} at spin {spin:g} is not finite: check the FRC_ airframe")
    return row


LEVELS = (0.1, 0.25, 0.4, 0.55, 0.7, 0.85, 1.0)  # spin levels of the schedule (fractions of the final spin)
N_TABLE = len(LEVELS) * N_DESIGN


def design_table(af: Airframe, failed: int, rho: float, w_max: float, n_max: float, u_max: float,
                 dt: float) -> np.ndarray:
    """The schedule for one failed rotor: a design row per spin level (the law interpolates on the
    measured yaw rate; below the first level it uses the first: at rest the opposite-off vehicle
    has no second torque axis to linearise about)."""
    return np.concatenate([design_row(af, failed, rho, s, w_max, n_max, u_max, dt) for s in LEVELS])


@lru_cache(maxsize=8)
def schedules(af: Airframe, rho: float, w_max: float, n_max: float, u_max: float, dt: float) -> np.ndarray:
    """(4, N_TABLE): the design table of each rotor failing (cached: parameters change rarely)."""
    out = np.stack([design_table(af, k, rho, w_max, n_max, u_max, dt) for k in range(4)])
    out.setflags(write=False)
    return out


def motor_time_constant(thrust: float, kt: float, kq: float, lam: float, res: float, rotor_i: float) -> float:
    """s: the rotor speed's (and, linearised, its thrust's) time constant at `thrust` N from the
    paper's motor model, I_R w' = (lambda/R) V - (lambda^2/R) w - kQ w^2."""
    w = math.sqrt(thrust / kt)
    return rotor_i / (lam * lam / res + 2.0 * kq * w)


class FailedRotorOutput(NamedTuple):
    thrust: float  # N, total
    n_err: float  # rad, angle between the desired thrust direction and the primary axis


@njit(cache=True, inline="always")
def _body_from_ned(roll, pitch, yaw, v):
    """R^T v for R = Rz(yaw) Ry(pitch) Rx(roll) (body FRD -> NED)."""
    cr, sr, cp, sp, cy, sy = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch), math.cos(yaw), math.sin(yaw)
    x = cy * cp * v[0] + sy * cp * v[1] - sp * v[2]
    y = (cy * sp * sr - sy * cr) * v[0] + (sy * sp * sr + cy * cr) * v[1] + cp * sr * v[2]
    z = (cy * sp * cr + sy * sr) * v[0] + (sy * sp * cr - cy * sr) * v[1] + cp * cr * v[2]
    return x, y, z


@njit(cache=True, inline="always")
def _at(tab, lo, w, idx):
    """Design entry idx interpolated between spin levels lo and lo + 1 (weight w on lo + 1)."""
    return tab[lo * N_DESIGN + idx] * (1.0 - w) + tab[(lo + 1) * N_DESIGN + idx] * w


@njit(**FRAME_JIT)
def _predicted(tab, lo, w, law, s, i):
    """Component i (an int64: one specialisation for the six) of the state s (one step old) predicted
    to now with the model and the last command. Called, not inlined at numba's IR level: numba typed
    and lowered an inlined body (with its three `_at`) anew at each of its six call sites (~1 s of a
    cold compile); LLVM may inline the call still."""
    acc = _at(tab, lo, w, D_BD + 2 * i) * law.u[0] + _at(tab, lo, w, D_BD + 2 * i + 1) * law.u[1]
    for j in range(6):
        acc += _at(tab, lo, w, D_AD + 6 * i + j) * s[j]
    return acc


@njit(**FRAME_JIT)
def failed_rotor_step(tab, law, att, rates, pos, vel, sp_pos, sp_vel, kp_xy, kd_xy, kp_z, kd_z, tilt_max, mass,
                      gravity, t_min, t_max, out):  # fmt: skip
    """One step: `tab` the failed rotor's schedule (design_table), law state `law` (a LAW record, updated),
    IMU attitude (rad) and body rates (rad/s, one step old), position/velocity estimate and the
    position set-point (m, m/s NED) -> rotor thrusts (N) into out[0:4]."""
    # schedule on the measured spin
    last = len(LEVELS) - 1
    spin = rates[2] / tab[last * N_DESIGN + D_W + 2]
    lo, w = last - 1, 1.0
    if spin < LEVELS[last]:
        lo, w = 0, 0.0
        for k in range(last):
            if spin >= LEVELS[k]:
                lo, w = k, (spin - LEVELS[k]) / (LEVELS[k + 1] - LEVELS[k])
    # thrust direction the position loop wants (loosely: PD, tilt-limited), NED specific force
    ax = kp_xy * (sp_pos[0] - pos[0]) + kd_xy * (sp_vel[0] - vel[0])
    ay = kp_xy * (sp_pos[1] - pos[1]) + kd_xy * (sp_vel[1] - vel[1])
    az = kp_z * (sp_pos[2] - pos[2]) + kd_z * (sp_vel[2] - vel[2])
    fz = min(az - gravity, -0.2 * gravity)
    hmax = -fz * math.tan(tilt_max)
    hor = math.hypot(ax, ay)
    if hor > hmax:
        ax, ay = ax * hmax / hor, ay * hmax / hor
    norm = math.sqrt(ax * ax + ay * ay + fz * fz)
    nd = _body_from_ned(att[0], att[1], att[2], (ax / norm, ay / norm, fz / norm))
    # the state one step ago (the IMU's latency), predicted to now with the model and the last command
    # tuples, not arrays: no allocation on the compiled path (the frame's stages compile without NRT)
    s = (rates[0] - _at(tab, lo, w, D_W), rates[1] - _at(tab, lo, w, D_W + 1),
         nd[0] - _at(tab, lo, w, D_N), nd[1] - _at(tab, lo, w, D_N + 1), law.tau[0], law.tau[1])  # fmt: skip
    i0, i1, i2, i3, i4, i5 = np.int64(0), np.int64(1), np.int64(2), np.int64(3), np.int64(4), np.int64(5)
    x = (_predicted(tab, lo, w, law, s, i0), _predicted(tab, lo, w, law, s, i1), _predicted(tab, lo, w, law, s, i2),
         _predicted(tab, lo, w, law, s, i3), _predicted(tab, lo, w, law, s, i4), _predicted(tab, lo, w, law, s, i5))  # fmt: skip
    u0 = u1 = 0.0
    for j in range(6):
        u0 -= _at(tab, lo, w, D_K + j) * x[j]
        u1 -= _at(tab, lo, w, D_K + 6 + j) * x[j]
    law.tau[0], law.tau[1] = x[4], x[5]
    law.u[0], law.u[1] = u0, u1
    # total thrust: its component along the desired direction carries m |f|
    thrust = mass * norm / max(-nd[2], 0.5)
    tx, ty = _at(tab, lo, w, D_TAU) + u0, _at(tab, lo, w, D_TAU + 1) + u1
    for i in range(4):
        a0 = tab[D_ALLOC + 3 * i]
        f = a0 * thrust + tab[D_ALLOC + 3 * i + 1] * tx + tab[D_ALLOC + 3 * i + 2] * ty
        out[i] = min(max(f, t_min), t_max) if a0 != 0.0 else 0.0
    cosang = nd[0] * _at(tab, lo, w, D_N) + nd[1] * _at(tab, lo, w, D_N + 1) + nd[2] * _at(tab, lo, w, D_N + 2)
    return FailedRotorOutput(thrust, math.acos(max(-1.0, min(1.0, cosang))))
