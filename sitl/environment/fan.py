"""The disturbance fan: a round turbulent jet whose axis and outlet are placed in the world.

Mean field: the two-zone round jet of Albertson, Dai, Jensen & Rouse, "Diffusion of submerged
jets", Trans. ASCE 115 (1950) 639-664, which derives the whole mean flow from momentum conservation
and one measured constant, the mixing rate C = sigma / x (fan.toml). With U_j the exit speed, d the
outlet diameter and x the distance from the outlet:
- zone of flow establishment (x < x_c = d / (2 C), the potential core): a top-hat core of radius
  r_c(x) at U_j, flanked by a shear layer whose speed falls off as the normal-probability function
  U = U_j exp(-(r - r_c)^2 / (2 sigma^2)), sigma = C x; r_c follows from conserving the exit momentum
  flux, pi r_c^2 + pi^1.5 r_c sigma + pi sigma^2 = pi d^2 / 4 (r_c = d/2 at the outlet, 0 at x_c);
- zone of established flow (x >= x_c): the self-similar Gaussian U = U_c exp(-r^2 / (2 sigma^2)),
  U_c = U_j x_c / x, again with sigma = C x; then U_c^2 pi sigma^2 = U_j^2 pi d^2 / 4 for all x.
So the rho U^2 flux is the exit's at every distance, the centreline decay constant is B = 1 / (2 C),
the virtual origin sits at the outlet, and the half-width r_half = r_c + sqrt(2 ln2) sigma.
Throttle maps linearly to the speed at the test position (test_distance on the axis): 0-100 % ->
0-test_speed (the paper's anemometer shape is not given beyond its end points); the exit velocity
follows the command with a first-order spin-up lag.

Over a rotor disc (`fan_disc_wind`) the field is averaged with Radon's 7-point disc quadrature
(centre weight 1/4, six points at sqrt(2/3) R weight 1/8 each; exact for polynomials to degree 5;
Abramowitz & Stegun 25.4.61), so a rotor in a jet narrower than its disc feels the area average,
not the centreline speed.

Crosswind past a rotor (the dual rig's far rotor behind the exposed one): the near rotor's wake turns
the jet. Momentum balance: the part of the jet's axial momentum flux that passes the near disc,
the share phi of the profile's rho U^2 flux inside the disc's radius (`flux_share`), leaves with
the momentum-theory far-wake velocity 2 v_i along the wake (Leishman 2006, ch. 2), so downstream of
the near disc the jet axis bends by the slope phi 2 v_i / U (small angle). `fan_set_deflection` holds that slope
(the World updates it each tick from the near rotor); points beyond the bend see the jet shifted.

Turbulence: three unit-variance first-order (Ornstein-Uhlenbeck) processes, exact discretisation,
one time scale (the corner of their spectrum at the jet's preferred-mode frequency), scaled at each
point by the local axial rms speed u'(x, r) (`rms_speed`); spatially coherent over the vehicle (a
rotor-sized vehicle sits well inside one eddy of a jet this size), so over a disc the rms is
averaged with the same rule as the mean. u' is the larger of two measured parts (fan.toml):
- the axis's: u'/U_c = I_a(x) profile(x, r), I_a growing from the exit intensity I_0 to the
  self-similar I_inf as I_inf - (I_inf - I_0) exp(-(x / (L d))^2) (`axis_intensity`): quiet in the
  potential core, the far-field value from x ~ 15-20 d;
- the shear layer's: the mixing layer's peak I_s U_c at the half-speed radius r_half, falling off
  across the layer as exp(-(r - r_half)^2 / (2 w^2)), w = W delta_omega, a measured multiple W of
  the mean flank's vorticity thickness delta_omega = U_j / max|dU/dr| = sqrt(e) C x.

The step schedule (ascending 10 %..100 %, top held, descending 90 %..10 %, then 0 % settled air) is
a pure function of the integer microseconds since the schedule started.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from sitl.borrowed import NO_NRT
from sitl.config import load_config
from sitl.environment.fan_params import (N_PARAMS, P_AZ, P_C, P_COEF_DT, P_D, P_DECAY, P_DRIVE, P_GAIN, P_INV_SHEAR_W,
                                         P_INV_TIL_D, P_L, P_TAU, P_TI, P_TI0, P_TIL, P_TIS, P_TSW, P_TT, P_UEXIT, P_UT,
                                         SCHEMA, schedule_duration_us, schedule_throttle, set_schedule)
from sitl.environment.noise import NoiseBlock, take_row
from sitl.fastmath import FASTMATH

LN2 = math.log(2.0)
SQRT_PI = math.sqrt(math.pi)
SQRT_E = math.sqrt(math.e)  # the normal-probability flank's vorticity thickness, in sigma

# state array indices (state[0] is the noise cursor, see sitl.environment.noise)
S_CURSOR, S_CMD, S_LEVEL, S_SCHED_T0 = range(4)
S_TURB = 4  # 3 unit-variance turbulence components: axial, lateral 1, lateral 2
S_OUTLET = 7  # outlet centre, NED (3)
S_AXIS = 10  # unit jet axis, NED (3)
S_LAT1 = 13  # unit lateral axes completing (axis, lat1, lat2) (3 + 3)
S_LAT2 = 16
S_BEND_X = 19  # axial distance of the bend (the near rotor's disc) from the outlet, m (+inf: none)
S_BEND = 20  # bend slope vector, perpendicular to the axis (3)
S_BEND_ROTOR = 23  # index of the rotor whose wake bends the jet (-1: none)
N_STATE = 24
NOISE_COLS = 3


def load_fan_params(name: str = "fan", overrides: dict | None = None) -> np.ndarray:
    """Parameter array (indices P_*, fan_params) from a fan parameter file."""
    c = load_config(name, SCHEMA, overrides)
    p = set_schedule(np.zeros(N_PARAMS), c, name)
    p[P_D], p[P_L], p[P_UT] = c["jet.diameter"], c["jet.test_distance"], c["jet.test_speed"]
    p[P_C] = c["jet.mixing_rate"]
    p[P_TI], p[P_TAU] = c["jet.turbulence_intensity"], c["jet.spinup_time"]
    p[P_TI0], p[P_TIL], p[P_TIS] = c["jet.exit_intensity"], c["jet.intensity_length"], c["jet.shear_intensity"]
    p[P_TSW] = c["jet.shear_width"]
    p[P_AZ] = c["jet.crosswind_azimuth"]
    p[P_INV_SHEAR_W] = 1.0 / (p[P_TSW] * SQRT_E)
    p[P_INV_TIL_D] = 1.0 / (p[P_TIL] * p[P_D])
    p[P_UEXIT] = p[P_UT] / centreline_ratio(p, p[P_L])
    # one time scale for the turbulence: the spectrum's corner at the jet's preferred-mode frequency
    # f = St U_j / d at full throttle, T = 1 / (2 pi f)
    p[P_TT] = p[P_D] / (2.0 * math.pi * c["jet.turbulence_strouhal"] * p[P_UEXIT])
    p[P_COEF_DT] = math.nan  # fan_step's constants: not yet computed
    return p


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def core_length(params):
    """Length x_c (m) of the potential core: where the top-hat core closes, d / (2 C)."""
    return params[P_D] / (2.0 * params[P_C])


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def core_radius(params, x):
    """Radius r_c (m) of the top-hat core at axial distance x >= 0: the root of the momentum balance
    pi r_c^2 + pi^1.5 r_c sigma + pi sigma^2 = pi d^2 / 4 (module doc), 0 from x_c on."""
    d = params[P_D]
    sigma = params[P_C] * x
    if sigma >= 0.5 * d:
        return 0.0
    return 0.5 * (math.sqrt(d * d - (4.0 - math.pi) * sigma * sigma) - SQRT_PI * sigma)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def centreline_ratio(params, x):
    """U_c / U_j at axial distance x >= 0: 1 in the potential core, x_c / x beyond."""
    return min(1.0, core_length(params) / x) if x > 0.0 else 1.0


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _profile(rc, sigma, r):
    """`profile` of a section with core radius rc and flank width sigma (m)."""
    if r <= rc:
        return 1.0
    if sigma <= 0.0:  # the outlet plane: a top-hat, nothing outside it
        return 0.0
    q = (r - rc) / sigma
    return math.exp(-0.5 * q * q)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def profile(params, x, r):
    """U / U_c at axial distance x >= 0 and radius r: 1 inside the core, the normal-probability
    flank exp(-(r - r_c)^2 / (2 sigma^2)) outside it (module doc)."""
    return _profile(core_radius(params, x), params[P_C] * x, r)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def jet_speed(params, level, x, r):
    """Mean jet speed (m/s) at axial distance `x` (m) from the outlet and radius `r` (m).

    `level` is the fraction 0..1 of full throttle the jet currently runs at; at the test position
    (x = test_distance, r = 0) the speed is level * test_speed. Zero behind the outlet plane.
    """
    return jet_speeds(params, level, x, r)[0]


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def _half_width(params, rc, x):
    """`half_width` with the core radius rc (m) at x given."""
    return rc + math.sqrt(2.0 * LN2) * params[P_C] * x


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def half_width(params, x):
    """Half-width r_half (m) at axial distance x >= 0, where U = U_c / 2: r_c + sqrt(2 ln2) sigma."""
    return _half_width(params, core_radius(params, x), x)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def axis_intensity(params, x):
    """u' / U_c on the axis at axial distance x >= 0: from the exit intensity to the far field's."""
    q = x * params[P_INV_TIL_D]
    return params[P_TI] - (params[P_TI] - params[P_TI0]) * math.exp(-q * q)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def rms_speed(params, level, x, r):
    """Axial rms speed u' (m/s) at axial distance `x` (m) and radius `r` (m) at throttle fraction
    `level`: the larger of the axis's part and the shear layer's (module doc). Zero behind the outlet."""
    return jet_speeds(params, level, x, r)[1]


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def jet_speeds(params, level, x, r):
    """(jet_speed, rms_speed) at one point, their common terms (core radius, centreline speed,
    profile) computed once: the held disc averages take both at 28 points every 4th tick, and
    LLVM did not merge the repeated square roots and exponentials (~40 % of the cost). The
    centreline ratio x_c / x = (d / 2) / sigma and the two profiles' normalised radii share the one
    division 1 / sigma (the others' reciprocals are parameters: P_INV_SHEAR_W, P_INV_TIL_D)."""
    if x < 0.0 or level <= 0.0:
        return 0.0, 0.0
    rc = core_radius(params, x)
    sigma = params[P_C] * x
    axis = axis_intensity(params, x)
    if sigma <= 0.0:  # the outlet plane: a top-hat at the exit speed, no shear layer yet
        uc = level * params[P_UEXIT]
        shape = 1.0 if r <= rc else 0.0
        return uc * shape, uc * axis * shape
    inv_sigma = 1.0 / sigma
    uc = level * params[P_UEXIT] * min(1.0, 0.5 * params[P_D] * inv_sigma)  # centreline_ratio: x_c / x = (d / 2) / sigma
    shape = 1.0
    if r > rc:  # _profile's flank
        q = (r - rc) * inv_sigma
        shape = math.exp(-0.5 * q * q)
    # the mixing layer's rms profile, its width a multiple of the mean flank's vorticity thickness
    q = (r - _half_width(params, rc, x)) * inv_sigma * params[P_INV_SHEAR_W]
    shear = params[P_TIS] * math.exp(-0.5 * q * q)
    return uc * shape, uc * max(axis * shape, shear)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def flux_share(params, x, radius):
    """Share of the jet's rho U^2 flux at axial distance x >= 0 that passes within `radius` (m) of
    the axis: the core's pi min(R, r_c)^2 plus the flank's integral out to R, over the whole."""
    rc = core_radius(params, x)
    sigma = params[P_C] * x
    whole = math.pi * (rc * rc + SQRT_PI * rc * sigma + sigma * sigma)
    if radius <= rc or sigma <= 0.0:
        return min(1.0, math.pi * radius * radius / whole)
    a = (radius - rc) / sigma
    inside = math.pi * (rc * rc + SQRT_PI * rc * sigma * math.erf(a) + sigma * sigma * (1.0 - math.exp(-a * a)))
    return inside / whole


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def _jet_speeds(state, params, level, px, py, pz):
    """(mean, rms) jet speed (m/s) at the point (px, py, pz) (NED) at throttle fraction `level`, the bend included."""
    dx = px - state[S_OUTLET]
    dy = py - state[S_OUTLET + 1]
    dz = pz - state[S_OUTLET + 2]
    x = dx * state[S_AXIS] + dy * state[S_AXIS + 1] + dz * state[S_AXIS + 2]
    bent = max(0.0, x - state[S_BEND_X])  # distance past the bend (0 before it, or with none)
    rx = dx - x * state[S_AXIS] - bent * state[S_BEND]
    ry = dy - x * state[S_AXIS + 1] - bent * state[S_BEND + 1]
    rz = dz - x * state[S_AXIS + 2] - bent * state[S_BEND + 2]
    r = math.sqrt(rx * rx + ry * ry + rz * rz)
    return jet_speeds(params, level, x, r)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, **NO_NRT)
def fan_compose(state, u, s, out):
    """Wind vector for mean speed u and rms speed s: along the axis plus the turbulence scaled by s."""
    ua = u + s * state[S_TURB]
    u1 = s * state[S_TURB + 1]
    u2 = s * state[S_TURB + 2]
    for i in range(3):
        out[i] = ua * state[S_AXIS + i] + u1 * state[S_LAT1 + i] + u2 * state[S_LAT2 + i]


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def fan_wind(state, params, point, out):
    """Wind velocity (m/s, NED) the fan produces at `point` (NED, m), written into `out` (3).

    Mean jet velocity along the axis plus turbulence (the local rms speed, components along the
    axis and the two lateral axes). Does not change `state`.
    """
    u, s = _jet_speeds(state, params, state[S_LEVEL], point[0], point[1], point[2])
    fan_compose(state, u, s, out)


# Radon's 7-point disc rule: centre weight 1/4, six points at sqrt(2/3) R, 60 deg apart, 1/8 each
DISC_RING = math.sqrt(2.0 / 3.0)
DISC_W_CENTRE = 0.25
DISC_W_RING = 0.125
DISC_COS = tuple(DISC_RING * math.cos(j * math.pi / 3.0) for j in range(6))
DISC_SIN = tuple(DISC_RING * math.sin(j * math.pi / 3.0) for j in range(6))


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, **NO_NRT)
def fan_disc_shape(state, params, hub, ex, ey, radius):
    """The jet's (mean, rms) speed at full throttle (m/s) averaged over the disc of `radius` (m)
    centred at `hub` (NED) spanned by the unit vectors `ex`, `ey` (NED). Both at throttle fraction
    L are L times these (linear in the level), so the World can hold this geometry-only part over a
    few ticks while the level and the turbulence change every tick."""
    u, rms = _jet_speeds(state, params, 1.0, hub[0], hub[1], hub[2])
    u *= DISC_W_CENTRE
    rms *= DISC_W_CENTRE
    for j in range(6):
        c = DISC_COS[j] * radius
        s = DISC_SIN[j] * radius
        uj, sj = _jet_speeds(
            state, params, 1.0, hub[0] + c * ex[0] + s * ey[0], hub[1] + c * ex[1] + s * ey[1], hub[2] + c * ex[2] + s * ey[2]
        )
        u += DISC_W_RING * uj
        rms += DISC_W_RING * sj
    return u, rms


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def fan_disc_wind(state, params, hub, ex, ey, radius, out):
    """Fan wind (m/s, NED) averaged over the disc of `radius` (m) centred at `hub` (NED) spanned by
    the unit vectors `ex`, `ey` (NED), into `out` (3). The turbulence is coherent over the disc and
    the wind linear in the local mean and rms speeds, so the rule averages those two scalars."""
    if state[S_LEVEL] <= 0.0:  # fan off: no jet anywhere (the common case outside the fan trials)
        out[0] = out[1] = out[2] = 0.0
        return
    u, s = fan_disc_shape(state, params, hub, ex, ey, radius)
    fan_compose(state, state[S_LEVEL] * u, state[S_LEVEL] * s, out)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, **NO_NRT)
def fan_set_deflection(state, params, hub, wake, induced, radius):
    """Bend the jet at the disc centred at `hub` (NED) whose far wake leaves along the unit vector
    `wake` (NED) at 2 `induced` (m/s): slope phi 2 v_i / U perpendicular to the axis (module doc)."""
    dx = hub[0] - state[S_OUTLET]
    dy = hub[1] - state[S_OUTLET + 1]
    dz = hub[2] - state[S_OUTLET + 2]
    x = dx * state[S_AXIS] + dy * state[S_AXIS + 1] + dz * state[S_AXIS + 2]
    u = jet_speed(params, state[S_LEVEL], x, 0.0)
    state[S_BEND_X] = x
    if u <= 0.1:  # no jet to bend (and no division by a vanishing speed)
        for k in range(3):
            state[S_BEND + k] = 0.0
        return
    slope = flux_share(params, x, radius) * 2.0 * induced / u
    along = wake[0] * state[S_AXIS] + wake[1] * state[S_AXIS + 1] + wake[2] * state[S_AXIS + 2]
    for k in range(3):
        state[S_BEND + k] = slope * (wake[k] - along * state[S_AXIS + k])


# the schedule's integer-time functions, compiled here for the world from fan_params' plain ones
fan_schedule_throttle = njit(cache=True, error_model="numpy", fastmath=FASTMATH)(schedule_throttle)
fan_schedule_duration_us = njit(cache=True, error_model="numpy", fastmath=FASTMATH)(schedule_duration_us)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, **NO_NRT)
def fan_step(state, params, noise, t_us, dt):
    """Advance the fan by one tick of `dt` s ending at `t_us` (in place): schedule, spin-up, turbulence.

    While a schedule runs (state[S_SCHED_T0] >= 0) it sets the throttle command; after its end the
    command is 0 and the schedule stops. Consumes one noise row (3 normals).
    """
    if state[S_SCHED_T0] >= 0.0:
        elapsed = t_us - np.int64(state[S_SCHED_T0])
        if elapsed >= fan_schedule_duration_us(params):
            state[S_SCHED_T0] = -1.0
            state[S_CMD] = 0.0
        else:
            state[S_CMD] = fan_schedule_throttle(params, elapsed)
    if params[P_COEF_DT] != dt:
        params[P_GAIN] = 1.0 - math.exp(-dt / params[P_TAU])
        params[P_DECAY] = math.exp(-dt / params[P_TT])
        params[P_DRIVE] = math.sqrt(1.0 - params[P_DECAY] * params[P_DECAY])
        params[P_COEF_DT] = dt
    state[S_LEVEL] += params[P_GAIN] * (state[S_CMD] - state[S_LEVEL])
    a, b = params[P_DECAY], params[P_DRIVE]
    row = take_row(state, noise)
    for i in range(3):
        state[S_TURB + i] = a * state[S_TURB + i] + b * noise[row, i]


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    n = float(np.linalg.norm(v))
    if v.shape != (3,) or not np.isfinite(n) or n == 0.0:
        raise ValueError(f"expected a non-zero 3-vector, got {v!r}")
    return v / n


class Fan:
    """The fan's state, parameters and seeded turbulence; placement and throttle set from Python.

    `state`, `params` and `noise.noise` are the arrays the World hands to `fan_step` / `fan_wind`.
    The World must call `refill()` at least every `capacity_ticks` ticks.
    """

    def __init__(self, params: np.ndarray, rng: np.random.Generator, block_ticks: int = 4096):
        self.params = params
        self.state = np.zeros(N_STATE)
        self.state[S_SCHED_T0] = -1.0
        self.noise = NoiseBlock(rng, block_ticks, NOISE_COLS)
        # start the turbulence in its stationary distribution
        self.state[S_TURB : S_TURB + 3] = rng.standard_normal(3)
        self.state[S_BEND_X] = math.inf
        self.place(np.zeros(3), np.array([0.0, 0.0, -1.0]))

    @property
    def capacity_ticks(self) -> int:
        return self.noise.rows

    def refill(self) -> None:
        self.noise.refill(self.state)

    def place(self, test_point, axis) -> None:
        """Aim the jet along `axis` (NED) so that `test_point` (NED, m) is test_distance downstream."""
        a = _unit(axis)
        p = np.asarray(test_point, dtype=np.float64)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise ValueError(f"test point must be a finite 3-vector, got {test_point!r}")
        helper = np.array([0.0, 0.0, 1.0]) if abs(a[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
        l1 = _unit(np.cross(a, helper))
        self.state[S_OUTLET : S_OUTLET + 3] = p - self.params[P_L] * a
        self.state[S_AXIS : S_AXIS + 3] = a
        self.state[S_LAT1 : S_LAT1 + 3] = l1
        self.state[S_LAT2 : S_LAT2 + 3] = np.cross(a, l1)
        self.straighten()

    def straighten(self) -> None:
        """No rotor wake bends the jet (until fan_set_deflection is called)."""
        self.state[S_BEND_X] = math.inf
        self.state[S_BEND : S_BEND + 3] = 0.0
        self.state[S_BEND_ROTOR] = -1.0

    def bend_at(self, rotor: int) -> None:
        """Let rotor `rotor`'s wake bend the jet from now (the World updates the slope each tick)."""
        self.state[S_BEND_ROTOR] = float(rotor)

    def place_upward_below(self, point) -> None:
        """Blow straight up (NED -z) onto `point` (a rotor centre, or the quad's hover point)."""
        self.place(point, np.array([0.0, 0.0, -1.0]))

    def place_crosswind(self, point, towards) -> None:
        """Blow horizontally onto `point` along the horizontal direction `towards` (NED)."""
        t = np.asarray(towards, dtype=np.float64)
        self.place(point, np.array([t[0], t[1], 0.0]))

    def place_crosswind_on_beam(self, point) -> None:
        """Blow horizontally onto `point` (a rig's +x rotor) at jet.crosswind_azimuth from the beam
        (world x): 0 deg along the beam from beyond the +x end towards the pivot, 90 deg across it."""
        az = math.radians(self.params[P_AZ])
        self.place_crosswind(point, (-math.cos(az), math.sin(az), 0.0))

    def set_throttle(self, percent: float) -> None:
        """Command a constant throttle (0..100 %); stops a running schedule."""
        if not 0.0 <= percent <= 100.0:
            raise ValueError(f"fan throttle {percent!r} outside 0..100 %")
        self.state[S_SCHED_T0] = -1.0
        self.state[S_CMD] = percent / 100.0

    def start_schedule(self, t_us: int) -> None:
        """Run the step schedule from simulated time `t_us`."""
        self.state[S_SCHED_T0] = float(t_us)

    @property
    def schedule_duration_us(self) -> int:
        return int(fan_schedule_duration_us(self.params))

    @property
    def throttle_percent(self) -> float:
        return 100.0 * self.state[S_CMD]
