"""Rotor aerodynamics: thrust in axial flow (climb and descent), ground effect, torque, hub moment, H-force.

Axial flow, climb (the hub rises through the air; measured there): T = kT w^2 - kc w dv, the paper's
eq. 4 (after Pounds et al. 2010), dv the hub's axial climb speed relative to the local air. kc is the
slope of measured propeller CT(J) at J > 0 (rotor.toml), so it applies on the climb side only.

Axial flow, descent (air rising through the disc, as over the fan): constant-speed measurements of
4-6 in. rotors (Veismann, Dougherty & Gharib 2023, Flow 3 E7, Figs 5b/6/7) give the mean thrust
ratio T/T_h and its RMS against the descent ratio x = V_d / v_h, v_h = sqrt(kT w^2 / (2 rho A)) the
momentum-theory hover induced velocity at this rotor speed. The mean is flat (slightly above 1) to
x ~0.75, dips narrowly to its minimum at 1.2-1.3 (turbulent wake / vortex ring state), is back near
1 by ~1.75 and rises above 1 past it (windmill brake). Both curves are carried by their measured
points as knots in rotor.toml, joined by a monotone cubic (PCHIP: no overshoot, so the extremes are
the measured knots) and held at the last knot's value beyond it (`descent_curve`). The fluctuation
is T (1 + cv(x) n(t)): the measured sigma(T) / mean T (the figures' basis, rotor.toml `rms_ratio`)
times the mean thrust, n a unit-variance band-pass process whose half-power band is the measured f R /
v_h band (rotor.toml), so its frequencies scale with v_h / R as the measurements do (see
`fluctuation_step`). `axial_thrust_ratio` / `axial_thrust_rms` give the shipped curves to Python
(mean and RMS of T/T_h), `axial_thrust_cv` the measured sigma(T) / mean T.

Translational lift: edgewise airspeed V lowers the induced velocity to Glauert's momentum-theory
v_i = v_h^2 / sqrt(V^2 + v_i^2) (Leishman 2006, sec. 2.14); momentum theory halves a free-stream
change at the disc, so a change du of the disc's inflow is worth 2 kc w du: the inflow term carries
dv = max(climb, 0) - 2 (v_h - v_i).

Ground effect: Cheeseman & Bennett (1955) T_IGE/T_OGE = 1 / (1 - (R / 4z)^2), z the height of the
surface below the hub, clamped at z >= zmin R; a plate covering the share c of the disc (the rest
over the floor) gives c k(z_plate) + (1 - c) k(z_floor) (sitl.environment.plate.plate_cover).

Torque (momentum theory, Leishman 2006 ch. 2-3): the aerodynamic power is the induced and climb
power plus the profile power, P = T (V_c + v_i) + P_0, so Q = P / w. v_i is the disc's induced
velocity at the world's thrust T and axial climb V_c: in climb momentum theory,
v_i = -V_c/2 + sqrt((V_c/2)^2 + v_h'^2), v_h' = sqrt(T / (2 rho A)); in descent below V_d = 2 v_h'
(vortex ring / turbulent wake, where momentum theory has no solution) the empirical curve
v_i / v_h' = 1 + k1 x + k2 x^2 + k3 x^3 + k4 x^4, x = V_d / v_h' (rotor.toml descent_inflow);
beyond it the windmill-brake root v_i = V_d/2 - sqrt((V_d/2)^2 - v_h'^2). Edgewise flow lowers
v_i by the thrust model's Glauert drop. Ground effect leaves the power at a speed as it is: the
thrust takes Cheeseman & Bennett's T_IGE/T_OGE, which they derived at equal induced power, at equal
speed, so the induced power is the out-of-ground-effect thrust's, T / ge. The profile power is what the
identified hover torque leaves: P_0 = (kQ - kT g) w^3, g = v_h / w, so calm hover keeps Q = kQ w^2
and the hover figure of merit is kT g / kQ; P_0 is taken independent of the inflow.

Edgewise flow (stiff propeller): the thrust vector tilts away from the relative wind by a1s = A mu,
mu = |v_ip| / (w R) (the H-force, T a1s; Pounds, Mahony & Corke 2010), and the hub passes a nose-up
moment M = c(mu) T R into the relative wind, c(mu) through the measured small-rotor pitching moments
of NASA/TM-2018-219758 (rotor.toml; `hub_moment_ratio`).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from numba import njit

from sitl.borrowed import NO_NRT
from sitl.fastmath import FASTMATH
from sitl.physics.layout import (
    P_FL_W0,
    P_FL_ZETA,
    P_FLAP_A,
    P_FLAP_MAX,
    P_GE_ZMIN,
    P_HUB_CM_HI,
    P_HUB_CM_LO,
    P_HUB_MU_HI,
    P_HUB_MU_LO,
    P_INV_2RHOA,
    N_DESC,
    N_RMS,
    P_DESC,
    P_KC,
    P_KQ,
    P_KT,
    P_RADIUS,
    P_RMS,
    P_VH_GAIN,
    P_VRS,
    A_FL_V,
    A_FL_X,
    A_FLUCT,
)

MIN_VH = 0.5  # m/s: floor of v_h in the fluctuation's time scale (a stopped rotor has v_h = 0)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def larger(a, b):
    """max(a, b) as Python's (a NaN a is kept), written as a select: numba's builtin stays a call
    when LLVM's loop vectorizer runs, and a call keeps the rotors' loop scalar (rotors_aero)."""
    return b if a < b else a


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def smaller(a, b):
    """min(a, b) as Python's, a select (see `larger`)."""
    return b if b < a else a


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def hover_induced(p, omega):
    """Momentum-theory hover induced velocity v_h = w sqrt(kT / (2 rho A)) (m/s) at speed omega."""
    return omega * p[P_VH_GAIN]


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def descent_curve(p, k, n, x):
    """The monotone cubic (PCHIP) through the n knots at p[k:] (layout.curve_size): abscissae
    p[k:k+n], values p[k+n:k+2n], then per segment j its coefficients c0..c3 in u = x - x_j;
    held at the end values outside the knots. (Inlined: its callers pass the knots' offsets as
    literal constants, and each pair of literals would compile it once more.) A knot search with
    branches: the rotors' vector loops leave it to a scalar loop between them (dynamics.rotors_aero)."""
    if x <= p[k]:
        return p[k + n]
    if x >= p[k + n - 1]:
        return p[k + 2 * n - 1]
    j = 0
    while x > p[k + j + 1]:
        j += 1
    u = x - p[k + j]
    c = k + 2 * n + 4 * j
    return p[c] + u * (p[c + 1] + u * (p[c + 2] + u * p[c + 3]))


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def descent_ratio(p, omega, climb):
    """x = V_d / v_h (0 in climb) for axial climb speed `climb` (m/s) through the air."""
    vh = hover_induced(p, omega)
    # computed either way, then picked (branch-free for the rotors' vector loop); a denominator
    # not used is 1.0, so that the readable path (NUMBA_DISABLE_JIT) does not divide by 0
    x = -climb / (vh if vh > 1e-6 else 1.0)
    return 0.0 if (climb >= 0.0 or vh <= 1e-6) else x


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def mean_ratio(p, x):
    """Measured mean T/T_h at descent ratio x >= 0 (1 at hover; in climb the kc term acts instead)."""
    return descent_curve(p, P_DESC, N_DESC, x)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def rms_ratio(p, x):
    """Measured sigma(T) / mean T at descent ratio x >= 0 (its hover value in climb)."""
    return descent_curve(p, P_RMS, N_RMS, x)


@lru_cache(maxsize=1)
def _shipped():
    from sitl.physics.vehicle import load_vehicle  # (here: vehicle imports segment_coefficients from here)

    return load_vehicle("single-rotor").params


def _axial(curve, x):
    p = _shipped()
    climb_share = p[P_KC] * p[P_VH_GAIN] / p[P_KT]  # kc v_h / (kT w): T/T_h lost per unit V_c / v_h
    xs = np.asarray(x, dtype=np.float64)
    out = np.array([curve(p, v, climb_share) for v in xs.ravel()]).reshape(xs.shape)
    return float(out) if out.ndim == 0 else out


def axial_thrust_ratio(x):
    """Mean T/T_h of the shipped rotor (sitl/config/rotor.toml) at constant speed in axial flow, x =
    V_d / v_h (negative: climb, the paper's kc term; positive: the measured descent curve); a float
    or an array like x. No fluctuation drawn."""
    return _axial(lambda p, v, s: 1.0 + s * v if v < 0.0 else mean_ratio(p, v), x)


def axial_thrust_cv(x):
    """sigma(T) / mean T of the shipped rotor at constant speed in axial flow, x = V_d / v_h (in
    climb: the hover value), the measured quantity; a float or an array like x."""
    return _axial(lambda p, v, s: rms_ratio(p, max(v, 0.0)), x)


def axial_thrust_rms(x):
    """RMS of T/T_h of the shipped rotor at constant speed in axial flow, x = V_d / v_h: the
    measured sigma(T) / mean T times the mean T/T_h; a float or an array like x."""
    return axial_thrust_cv(x) * axial_thrust_ratio(x)


def _pchip_end_slope(h0, h1, m0, m1):
    """The PCHIP's slope at an end knot: the one-sided three-point estimate, kept to the curve's shape."""
    d = ((2.0 * h0 + h1) * m0 - h0 * m1) / (h0 + h1)
    if np.sign(d) != np.sign(m0):
        return 0.0
    if np.sign(m0) != np.sign(m1) and abs(d) > 3.0 * abs(m0):
        return 3.0 * m0
    return d


def segment_coefficients(x, y):
    """Per segment j of the PCHIP through knots (x, y) (Fritsch-Carlson slopes), the coefficients
    c0..c3 of its cubic in (x - x_j): scipy.interpolate.PchipInterpolator's, by its operations in
    its order, so to the bit (tests/sitl/test_pchip_coefficients.py), without importing
    scipy.interpolate (~0.2 s of CPU in every process that builds a world: a sweep's workers)."""
    x, y = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise ValueError(f"PCHIP knots must be finite, got {x.tolist()}, {y.tolist()}")
    h = x[1:] - x[:-1]
    m = (y[1:] - y[:-1]) / h
    d = np.zeros_like(y)
    if y.size == 2:  # a line
        d[:] = m[0]
    else:
        s = np.sign(m)
        flat = (s[1:] != s[:-1]) | (m[1:] == 0) | (m[:-1] == 0)  # an extremum or a flat side: slope 0
        w1, w2 = 2 * h[1:] + h[:-1], h[1:] + 2 * h[:-1]
        with np.errstate(divide="ignore", invalid="ignore"):  # where m is 0: flat, not used
            mean = (w1 / m[:-1] + w2 / m[1:]) / (w1 + w2)  # the weighted harmonic mean's reciprocal
        d[1:-1][~flat] = 1.0 / mean[~flat]
        d[0] = _pchip_end_slope(h[0], h[1], m[0], m[1])
        d[-1] = _pchip_end_slope(h[-1], h[-2], m[-1], m[-2])
    t = (d[:-1] + d[1:] - 2 * m) / h
    return np.stack((y[:-1], d[:-1], (m - d[:-1]) / h - t, t / h), axis=1).ravel()


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def translational_inflow_drop(p, omega, v_inplane):
    """v_h - v_i (m/s): how far edgewise airspeed `v_inplane` lowers the induced velocity (Glauert)."""
    vh = hover_induced(p, omega)
    v2 = v_inplane * v_inplane
    vh4 = vh * vh * vh * vh
    # the stable root of v_i^4 + V^2 v_i^2 = v_h^4, 0 for a stopped rotor: picked, not branched (the
    # rotors' vector loop), and no 0 / 0 computed (inlined into a caller of Python's error model,
    # sitl/world.py, it would raise)
    spinning = vh4 > 0.0
    den = v2 + math.sqrt(v2 * v2 + 4.0 * vh4)
    vi2 = 2.0 * vh4 / (den if spinning else 1.0)
    return vh - math.sqrt(vi2 if spinning else 0.0)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def ground_effect(p, height):
    """Cheeseman-Bennett thrust ratio at hub height `height` (m) above the surface (1 if none below)."""
    if height <= 0.0:
        return 1.0
    z = max(height, p[P_GE_ZMIN] * p[P_RADIUS])
    k = p[P_RADIUS] / (4.0 * z)
    return 1.0 / (1.0 - k * k)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def covered_ground_effect(p, cover, plate_height, floor_height):
    """Thrust ratio with the share `cover` of the disc over a plate `plate_height` below the hub and
    the rest over the floor `floor_height` below it (heights <= 0: no surface)."""
    # a share of 0 or 1 gives the other surface's term exactly 0 (each ratio is finite): not
    # computed, two divisions a rotor fewer in each of the tick's two hold_inputs
    if cover == 0.0:
        return ground_effect(p, floor_height)
    if cover == 1.0:
        return ground_effect(p, plate_height)
    return cover * ground_effect(p, plate_height) + (1.0 - cover) * ground_effect(p, floor_height)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def thrust(p, omega, climb, x, drop, fluct, ge):
    """Rotor thrust (N, positive up along the rotor axis).

    climb: axial climb speed through the air (m/s, negative in descent); x: the descent ratio at
    this climb (descent_ratio); drop: v_h - v_i from edgewise flow (m/s); fluct: the unit-variance
    fluctuation sample; ge: the ground-effect ratio.
    """
    return curve_thrust(p, omega, climb, mean_ratio(p, x), rms_ratio(p, x), drop, fluct, ge)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def curve_thrust(p, omega, climb, mean, rms, drop, fluct, ge):
    """`thrust` with the descent curves' values at its descent ratio given: mean T/T_h (mean_ratio)
    and sigma(T) / mean T (rms_ratio)."""
    dv = larger(climb, 0.0) - 2.0 * drop
    t = p[P_KT] * omega * omega * mean - p[P_KC] * omega * dv
    t *= (1.0 + rms * fluct) * ge  # sigma(T) = the measured sigma / mean x the mean
    return larger(t, 0.0)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def induced_velocity(p, t, climb):
    """Axial induced velocity v_i (m/s, down through the disc) of a rotor making thrust t (N) at
    axial climb speed `climb` (m/s, negative in descent): momentum theory in climb and in the
    windmill brake, the measured curve between (module docstring)."""
    # all three branches computed, then picked (branch-free for the rotors' vector loop); a branch
    # not taken divides by 1.0 and takes the root of 0.0 (the readable path, NUMBA_DISABLE_JIT,
    # would raise), a branch taken computes exactly its formula
    vh2 = t * p[P_INV_2RHOA]
    climbing = -0.5 * climb + math.sqrt(0.25 * climb * climb + vh2)
    vh = math.sqrt(vh2)
    x = -climb / (vh if vh2 > 0.0 else 1.0)
    braking = 0.25 * climb * climb - vh2
    windmill = -0.5 * climb - math.sqrt(braking if x >= 2.0 else 0.0)
    vrs = vh * (1.0 + x * (p[P_VRS] + x * (p[P_VRS + 1] + x * (p[P_VRS + 2] + x * p[P_VRS + 3]))))
    descending = windmill if x >= 2.0 else vrs
    return 0.0 if vh2 <= 0.0 else (climbing if climb >= 0.0 else descending)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def aero_torque(p, omega, t, climb, drop, ge):
    """Aerodynamic drag torque (N m) at speed omega with thrust t (N), axial climb `climb` (m/s),
    edgewise inflow drop (m/s, translational_inflow_drop) and ground-effect ratio ge: the power
    T (V_c + v_i) + P_0 over the speed (module docstring)."""
    t_oge = t / ge  # (exactly t at ge = 1)
    u = climb + induced_velocity(p, t_oge, climb) - drop
    q = t_oge * u / (omega if omega > 1e-6 else 1.0) + (p[P_KQ] - p[P_KT] * p[P_VH_GAIN]) * omega * omega
    return 0.0 if omega <= 1e-6 else q


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def flapping_angle(p, omega, v_inplane):
    """Thrust-vector tilt a1s (rad) away from the relative wind for in-plane airspeed `v_inplane` (m/s)."""
    tip = larger(omega * p[P_RADIUS], 1.0)
    return smaller(p[P_FLAP_A] * v_inplane / tip, p[P_FLAP_MAX])


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def hub_moment_ratio(p, mu):
    """Measured nose-up hub moment / (T R) at advance ratio mu: through the two reported points of
    the measured range, proportional to mu below it (0 at mu = 0), held above it."""
    lo, hi, cm_lo, cm_hi = p[P_HUB_MU_LO], p[P_HUB_MU_HI], p[P_HUB_CM_LO], p[P_HUB_CM_HI]
    below = cm_lo * mu / lo
    between = cm_lo + (cm_hi - cm_lo) * (mu - lo) / (hi - lo)
    return below if mu <= lo else (cm_hi if mu >= hi else between)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def hub_moment(p, t, omega, v_inplane):
    """Nose-up hub moment (N m) into in-plane airspeed `v_inplane` (m/s) at thrust t."""
    mu = v_inplane / larger(omega * p[P_RADIUS], 1.0)
    return hub_moment_ratio(p, mu) * t * p[P_RADIUS]


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def rotor_inflow_state(p, omega, climb, ux, uy):
    """The first part of rotor_aero: (edgewise airspeed m/s, descent ratio, Glauert's inflow drop m/s)."""
    speed = math.sqrt(ux * ux + uy * uy)
    return speed, descent_ratio(p, omega, climb), translational_inflow_drop(p, omega, speed)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def rotor_loads(p, omega, climb, ux, uy, speed, drop, mean, rms, fluct, ge, eff):
    """The last part of rotor_aero, from rotor_inflow_state's speed and drop and the descent curves'
    mean and rms at its descent ratio: (thrust, drag torque, tilt, unit direction (2), hub moment)."""
    t = curve_thrust(p, omega, climb, mean, rms, drop, fluct, ge)
    q = aero_torque(p, omega, t, climb, drop, ge)
    t *= eff
    moving = speed > 1e-9
    s = speed if moving else 1.0  # (not 0: the readable path would raise)
    dx, dy = ux / s, uy / s
    tilt = flapping_angle(p, omega, speed)
    hub = hub_moment(p, t, omega, speed)
    return t, q, tilt, dx if moving else ux, dy if moving else uy, hub


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def rotor_aero(p, omega, climb, ux, uy, fluct, ge, eff):
    """One rotor's aerodynamics from its inflow: speed omega (rad/s), axial climb `climb` and
    in-plane velocity (ux, uy) through the air (m/s), fluctuation sample `fluct`, ground-effect
    ratio ge and the propeller's share of its thrust eff (a chipped propeller's torque is kept the
    intact one's). Returns (thrust N, drag torque N m, descent ratio, thrust-vector tilt rad, the
    relative wind's unit in-plane direction (2; the velocity itself below 1e-9 m/s), nose-up hub
    moment N m).

    In three parts, as dynamics.rotors_aero runs them for all rotors: rotor_inflow_state and
    rotor_loads are branch-free (their callees pick by selects), so that a loop of either over the
    rotors compiles to one vector instruction per square root and division for all four; the
    descent curves' knot search between them branches."""
    speed, xd, drop = rotor_inflow_state(p, omega, climb, ux, uy)
    t, q, tilt, dx, dy, hub = rotor_loads(p, omega, climb, ux, uy, speed, drop, mean_ratio(p, xd), rms_ratio(p, xd), fluct, ge, eff)
    return t, q, xd, tilt, dx, dy, hub


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, **NO_NRT)
def fluctuation_step(p, omega, a, i, normal, dt):
    """Advance rotor i's unit-variance band-pass fluctuation by dt (aux A_FL_V, A_FL_X -> A_FLUCT).

    x'' + 2 zeta w0 x' + w0^2 x = q w(t), output n = 2 zeta w0 x': the band-pass whose half-power
    edges are w0 (sqrt(1 + zeta^2) -+ zeta); stationary var(n) = zeta w0 q^2, so q = 1/sqrt(zeta w0)
    gives unit variance. w0 = 2 pi St0 v_h / R (St0 the band's geometric centre; P_FL_W0 = 2 pi St0
    / R). Semi-implicit Euler (w0 dt ~ 0.02-0.03 at the rigs' speeds).
    """
    w0 = p[P_FL_W0] * max(hover_induced(p, omega), MIN_VH)
    z = p[P_FL_ZETA]
    v = a[i, A_FL_V] + dt * (-2.0 * z * w0 * a[i, A_FL_V] - w0 * w0 * a[i, A_FL_X]) + math.sqrt(dt / (z * w0)) * normal
    a[i, A_FL_V] = v
    a[i, A_FL_X] += dt * v
    a[i, A_FLUCT] = 2.0 * z * w0 * v
