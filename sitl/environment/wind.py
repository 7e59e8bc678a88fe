"""Steady wind plus Dryden gusts (MIL-F-8785C sec. 3.7.2; MIL-HDBK-1797 App. A, low altitude).

Low-altitude forms, h in feet (h >= 10 ft): L_w = h, L_u = L_v = h / (0.177 + 0.000823 h)^1.2,
sigma_w / sigma_u = (0.177 + 0.000823 h)^0.4 with sigma_u = sigma_v the settable turbulence
intensity. Shaping filters (8785C): H_u = 1 / (1 + T_u s), H_v,w = (1 + sqrt(3) T s) / (1 + T s)^2,
T = L / V, each output gain set so that the stationary RMS equals its sigma exactly.

Discretisation: exact for white-noise-driven linear systems (Van Loan, IEEE TAC 23, 1978): the
state transition e^(A dt) and the noise covariance integral are computed once per setting in
Python; the compiled step is x <- A_d x + chol(Q_d) z. The gust field is uniform over the vehicle,
u along the mean wind, v to its right, w down.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from numba import njit
from scipy.linalg import cholesky, expm, solve_discrete_lyapunov

from sitl.borrowed import NO_NRT
from sitl.config import Spec, load_config
from sitl.environment.noise import NoiseBlock, take_row

SCHEMA = {
    "dryden.altitude": Spec("m", min=3.048, max=304.8),
    "dryden.min_airspeed": Spec("m/s", positive=True),
    "initial.speed": Spec("m/s", min=0.0),
    "initial.direction": Spec("deg", min=-360.0, max=360.0),
    "initial.turbulence": Spec("m/s", min=0.0),
}

FT = 0.3048

# coefficient array: mean wind (3, NED), gust axes u and v (3 each, NED), u filter (a, b, c),
# v and w filters: A_d (4, row-major), chol(Q_d) (l11, l21, l22), output gains (2)
C_MEAN, C_UAX, C_VAX = 0, 3, 6
C_U = 9
C_V = 12
C_W = 21
N_COEF = 30
F_A, F_L, F_C = 0, 4, 7  # offsets inside a second-order filter block

S_CURSOR, S_U, S_V, S_W = 0, 1, 2, 4  # state: noise cursor, u (1), v (2), w (2)
N_STATE = 6
NOISE_COLS = 5  # u (1), v (2), w (2)


def load_wind_params(name: str = "wind", overrides: dict | None = None) -> dict[str, float]:
    """The wind file's values (altitude, minimum airspeed, initial setting)."""
    return load_config(name, SCHEMA, overrides)


def dryden_scales(altitude_m: float, sigma_u: float) -> tuple[float, float, float, float]:
    """(L_u = L_v, L_w) in m and (sigma_u = sigma_v, sigma_w) in m/s at `altitude_m` (low altitude)."""
    h = altitude_m / FT
    k = 0.177 + 0.000823 * h
    return h / k**1.2 * FT, h * FT, sigma_u, sigma_u * k**0.4


@lru_cache(maxsize=64)
def _second_order(t: float, sigma: float, dt: float) -> np.ndarray:
    """[A_d (4), chol(Q_d) (3), C (2)] of (1 + sqrt3 T s)/(1 + T s)^2 scaled to RMS `sigma`
    (read-only: kept per (t, sigma, dt), as a sweep builds a world per flight and expm costs ~10 ms)."""
    a = np.array([[0.0, 1.0], [-1.0 / t**2, -2.0 / t]])
    b = np.array([[0.0], [1.0 / t**2]])
    # Van Loan: expm([[-A, B B^T], [0, A^T]] dt) holds A_d^T and A_d^-1 Q_d in its blocks
    m = expm(np.block([[-a, b @ b.T], [np.zeros((2, 2)), a.T]]) * dt)
    ad = m[2:, 2:].T
    qd = ad @ m[:2, 2:]
    qd = 0.5 * (qd + qd.T)
    p = solve_discrete_lyapunov(ad, qd)
    c = np.array([1.0, math.sqrt(3.0) * t])
    c *= sigma / math.sqrt(float(c @ p @ c))
    lo = cholesky(qd, lower=True)
    out = np.concatenate([ad.ravel(), [lo[0, 0], lo[1, 0], lo[1, 1]], c])
    out.setflags(write=False)
    return out


def dryden_coefficients(speed, direction_deg, turbulence, altitude_m, min_airspeed, dt) -> np.ndarray:
    """Coefficient array (C_* layout) for a steady wind `speed` from `direction_deg` (compass, the
    direction it comes from) with horizontal RMS gust `turbulence`, stepped every `dt` s."""
    for name, v in (("speed", speed), ("turbulence", turbulence)):
        if not (math.isfinite(v) and v >= 0.0):
            raise ValueError(f"wind {name} must be finite and >= 0, got {v!r}")
    if not math.isfinite(direction_deg):
        raise ValueError(f"wind direction must be finite, got {direction_deg!r}")
    if not dt > 0.0:
        raise ValueError(f"wind step dt must be > 0, got {dt!r}")
    l_uv, l_w, s_uv, s_w = dryden_scales(altitude_m, turbulence)
    v_air = max(speed, min_airspeed)
    psi = math.radians(direction_deg)
    to = np.array([-math.cos(psi), -math.sin(psi), 0.0])  # the wind blows towards -from
    c = np.zeros(N_COEF)
    c[C_MEAN : C_MEAN + 3] = speed * to
    c[C_UAX : C_UAX + 3] = to
    c[C_VAX : C_VAX + 3] = (-to[1], to[0], 0.0)  # 90 deg to the right of the flow, seen from above
    a = math.exp(-dt * v_air / l_uv)
    c[C_U : C_U + 3] = a, math.sqrt(1.0 - a * a), s_uv
    c[C_V : C_V + 9] = _second_order(l_uv / v_air, s_uv, dt)
    c[C_W : C_W + 9] = _second_order(l_w / v_air, s_w, dt)
    return c


@njit(cache=True, error_model="numpy", inline="always")  # (its literal offsets would compile it twice)
def _filter2(state, i, coef, j, z1, z2):
    """One exact step of a second-order shaping filter: x <- A_d x + chol(Q_d) (z1, z2)."""
    x1, x2 = state[i], state[i + 1]
    state[i] = coef[j] * x1 + coef[j + 1] * x2 + coef[j + F_L] * z1
    state[i + 1] = coef[j + 2] * x1 + coef[j + 3] * x2 + coef[j + F_L + 1] * z1 + coef[j + F_L + 2] * z2


@njit(cache=True, error_model="numpy", **NO_NRT)
def wind_step(state, coef, noise):
    """Advance the gust filters by one step of the dt the coefficients were made for (in place),
    consuming one noise row (5 normals)."""
    row = take_row(state, noise)
    state[S_U] = coef[C_U] * state[S_U] + coef[C_U + 1] * noise[row, 0]
    _filter2(state, S_V, coef, C_V, noise[row, 1], noise[row, 2])
    _filter2(state, S_W, coef, C_W, noise[row, 3], noise[row, 4])


@njit(cache=True, error_model="numpy", **NO_NRT)
def wind_gusty(coef):
    """True while the gusts have a non-zero RMS. In calm turbulence the World does not step the gust
    filters (their output is 0 either way): their noise is not drawn, and the held state is still a
    sample of the stationary distribution when gusts are switched on."""
    return coef[C_U + 2] > 0.0


@njit(cache=True, error_model="numpy", **NO_NRT)
def wind_velocity(state, coef, out):
    """Air velocity (m/s, NED): steady wind plus the current gusts, written into `out` (3)."""
    gu = coef[C_U + 2] * state[S_U]
    gv = coef[C_V + F_C] * state[S_V] + coef[C_V + F_C + 1] * state[S_V + 1]
    gw = coef[C_W + F_C] * state[S_W] + coef[C_W + F_C + 1] * state[S_W + 1]
    for k in range(3):
        out[k] = coef[C_MEAN + k] + gu * coef[C_UAX + k] + gv * coef[C_VAX + k]
    out[2] += gw


class Wind:
    """Steady wind and Dryden gusts with their own seeded generator; settable at run time.

    `state`, `coef` and `noise.noise` are the arrays the World hands to `wind_step` /
    `wind_velocity`, stepped once per `dt`; call `refill()` at least every `capacity_ticks` steps.
    """

    def __init__(self, config: dict[str, float], rng: np.random.Generator, dt: float, block_ticks: int = 4096):
        self.altitude = config["dryden.altitude"]
        self.min_airspeed = config["dryden.min_airspeed"]
        self.dt = dt
        self.state = np.zeros(N_STATE)
        self.coef = np.zeros(N_COEF)
        self.noise = NoiseBlock(rng, block_ticks, NOISE_COLS)
        self.set(config["initial.speed"], config["initial.direction"], config["initial.turbulence"])
        self._start_stationary(rng)

    def _start_stationary(self, rng: np.random.Generator) -> None:
        """Draw the filter states from their stationary distribution (gusts statistically steady
        from t = 0): u has unit variance, v and w the solution of the discrete Lyapunov equation."""
        self.state[S_U] = rng.standard_normal()
        for s, j in ((S_V, C_V), (S_W, C_W)):
            ad = self.coef[j : j + 4].reshape(2, 2)
            lo = np.array([[self.coef[j + F_L], 0.0], [self.coef[j + F_L + 1], self.coef[j + F_L + 2]]])
            p = solve_discrete_lyapunov(ad, lo @ lo.T)
            self.state[s : s + 2] = cholesky(0.5 * (p + p.T), lower=True) @ rng.standard_normal(2)

    @property
    def capacity_ticks(self) -> int:
        return self.noise.rows

    def refill(self) -> None:
        self.noise.refill(self.state)

    def set(self, speed: float, direction_deg: float, turbulence: float) -> None:
        """Steady `speed` (m/s) from `direction_deg` (compass, from), RMS gust `turbulence` (m/s).
        Bad values raise and leave the wind unchanged; the gust states carry over."""
        self.coef[:] = dryden_coefficients(
            float(speed), float(direction_deg), float(turbulence), self.altitude, self.min_airspeed, self.dt
        )
