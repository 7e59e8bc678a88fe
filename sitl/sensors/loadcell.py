"""Load cells under each motor, read by NAU7802 24-bit ADCs at 320 Hz (one ADC per cell).

Per base tick (`loadcell_update`, per rotor) the analog side advances: the force on the cell is the
rotor thrust minus the inertial force of the moving mass above it, F = T - m f_axial (f_axial: the
specific force along the rotor axis, +g at rest, so at rest the cell reads -m g until tared),
through the cell's optional first-order analog filter; the rotor phase integrates the rotor speed.

At each conversion (`loadcell_convert`, 320 Hz exact clock) every cell reads
    v = (1 + gain error) clip(F_filtered + vibration, +/-rating) + offset + drift + noise,
with the vibration evaluated at the conversion's exact stamp (its phase taken back from the tick): the imbalance force U w^2 sin(phase) times
the cell's axial coupling, plus a two-per-revolution blade-pass ripple, both through the analog
filter's gain and phase at their frequencies (a 1 kHz tick cannot carry them, so the filter's
steady-state response is applied analytically). Sampled at 320 Hz they alias, as on the rig. The
drift is a random walk; the offset and gain error are drawn per cell at construction. v is
quantised to the ADC's 24-bit code over +/-VREF/(2 gain) (NAU7802 datasheet) and clipped to its
code range; the tared reading is code * LSB - tare. A reading that hit the rating or the code
limits is flagged unhealthy. No conversion latency is modelled (the ESP32 reads each result at
data-ready, well inside one 3.1 ms conversion).

Tare: `LoadCells.start_tare(n)` averages the next n untared readings per cell into the tare.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from flightstack.types import LoadCellSample, new_sample
from sitl.borrowed import NO_NRT
from sitl.config import Spec, load_config
from sitl.fastmath import FASTMATH
from sitl.sensors.clock import N_HEADER, STAMP, SampledSensor, check_rate, open_sample

MAX_ROTORS = 4

CELL_SCHEMA = {
    "cell.rating": Spec("N", positive=True),
    "cell.sensitivity": Spec("mV/V", positive=True),
    "cell.noise": Spec("N", min=0.0),
    "cell.zero_offset_std": Spec("N", min=0.0),
    "cell.drift": Spec("N/s^0.5", min=0.0),
    "cell.gain_error_std": Spec("", min=0.0, max=0.5),
    "cell.filter_time_constant": Spec("s", min=0.0, max=1.0),
    "vibration.imbalance": Spec("kg m", min=0.0),
    "vibration.axial_coupling": Spec("", min=0.0, max=1.0),
    "vibration.blade_pass": Spec("", min=0.0, max=1.0),
}
ADC_SCHEMA = {
    "adc.rate": Spec("Hz", positive=True),
    "adc.bits": Spec("", min=8.0, max=32.0),
    "adc.pga_gain": Spec("", positive=True, max=128.0),
    "adc.reference": Spec("V", positive=True),
    "adc.noise": Spec("V", min=0.0),
}

# parameters
P_RATE, P_RATING, P_LSB, P_CODE_MAX, P_NOISE, P_DRIFT, P_IMB, P_COUPLING, P_BLADE, P_TAU = range(10)
P_OFFSET_STD, P_GAIN_STD = 10, 11
N_PARAMS = 12

# state: sensor header, tare bookkeeping, then one block per rotor
S_N, S_TARE_LEFT, S_TARE_TOTAL = N_HEADER, N_HEADER + 1, N_HEADER + 2
S_ROTORS = N_HEADER + 3
# per rotor: filtered force, rotor phase, speed and thrust (for the vibration), drift, offset,
# gain, moving mass, tare, tare accumulator, saturated at the last conversion (1.0 / 0.0)
R_FORCE, R_PHASE, R_OMEGA, R_THRUST, R_DRIFT, R_OFFSET, R_GAIN, R_MASS, R_TARE, R_TARE_ACC, R_SAT = range(11)
NR = 11
# loadcell_update's filter gain 1 - exp(-dt / tau), computed for the tick length S_ALPHA_DT (NaN: not
# yet): an exp per cell a tick otherwise
S_ALPHA_DT = S_ROTORS + NR * MAX_ROTORS
S_ALPHA = S_ALPHA_DT + 1
N_STATE = S_ALPHA + 1
TWO_PI = 2.0 * math.pi

# ring row: stamp, visible, thrust (MAX_ROTORS), healthy (MAX_ROTORS, 1.0 / 0.0)
RING_THRUST = 2
RING_HEALTHY = RING_THRUST + MAX_ROTORS
RING_COLS = RING_HEALTHY + MAX_ROTORS
NOISE_COLS = 2 * MAX_ROTORS  # white noise and drift increment per cell


def load_loadcell_params(cell: str = "loadcell_column", adc: str = "nau7802", overrides: dict | None = None) -> np.ndarray:
    """Parameter array (indices P_*) for a cell type ("loadcell_beam" | "loadcell_column") on the ADC.

    `overrides` keys starting "adc." go to the ADC file, the others to the cell file.
    """
    overrides = overrides or {}
    c = load_config(cell, CELL_SCHEMA, {k: v for k, v in overrides.items() if not k.startswith("adc.")})
    a = load_config(adc, ADC_SCHEMA, {k: v for k, v in overrides.items() if k.startswith("adc.")})
    p = np.zeros(N_PARAMS)
    p[P_RATE] = check_rate(adc, "adc.rate", a["adc.rate"])
    p[P_RATING] = c["cell.rating"]
    volts_per_newton = c["cell.sensitivity"] * 1e-3 * a["adc.reference"] / c["cell.rating"]
    full_scale = a["adc.reference"] / a["adc.pga_gain"]  # differential span, -VREF/2G .. +VREF/2G
    p[P_LSB] = full_scale / 2.0 ** a["adc.bits"] / volts_per_newton
    p[P_CODE_MAX] = 2.0 ** (a["adc.bits"] - 1)
    p[P_NOISE] = math.hypot(c["cell.noise"], a["adc.noise"] / volts_per_newton)
    p[P_DRIFT] = c["cell.drift"] / math.sqrt(p[P_RATE])  # per conversion
    p[P_IMB], p[P_COUPLING], p[P_BLADE] = c["vibration.imbalance"], c["vibration.axial_coupling"], c["vibration.blade_pass"]
    p[P_TAU] = c["cell.filter_time_constant"]
    p[P_OFFSET_STD], p[P_GAIN_STD] = c["cell.zero_offset_std"], c["cell.gain_error_std"]
    return p


@njit(cache=True, fastmath=FASTMATH, **NO_NRT)
def loadcell_update(state, params, rotor, thrust, f_axial, omega, dt):
    """Advance cell `rotor`'s analog side over one tick of `dt` s (in place).

    thrust   N, rotor thrust along its axis, positive up
    f_axial  m/s^2, specific force of the motor mount along the rotor axis (+g at rest upright)
    omega    rad/s, rotor speed (>= 0)
    """
    i = S_ROTORS + NR * rotor
    force = thrust - state[i + R_MASS] * f_axial
    tau = params[P_TAU]
    if tau > 0.0:
        if state[S_ALPHA_DT] != dt:
            state[S_ALPHA] = 1.0 - math.exp(-dt / tau)
            state[S_ALPHA_DT] = dt
        state[i + R_FORCE] += state[S_ALPHA] * (force - state[i + R_FORCE])
    else:
        state[i + R_FORCE] = force
    # the phase mod 2 pi: a rotor turns less than a revolution a tick (omega dt < 2 pi), where
    # subtracting 2 pi once is exact (Sterbenz) and equals fmod's exact result, without its call
    phase = state[i + R_PHASE] + omega * dt
    if phase >= TWO_PI:
        phase = phase - TWO_PI if phase < 2.0 * TWO_PI else phase % TWO_PI
    state[i + R_PHASE] = phase
    state[i + R_OMEGA] = omega
    state[i + R_THRUST] = thrust


@njit(cache=True, fastmath=FASTMATH)
def vibration(tau, w, imbalance, blade, phase):
    """Steady response of the first-order analog stage (time constant tau, s) to the rotor's
    vibration `imbalance` sin(phase) + `blade` sin(2 phase) at `w` rad/s: harmonic k passes as
    a_k / sqrt(1 + u^2) sin(k phase - atan u), u = k w tau, here in the equal form
    a_k (sin(k phase) - u cos(k phase)) / (1 + u^2) (sin(x - atan u) = (sin x - u cos x) / sqrt(1 + u^2)),
    both harmonics from one sin and cos of the phase (sin 2p = 2 s c, cos 2p = c^2 - s^2): 2
    transcendental calls a cell where the first form took 2 sin, 2 atan and 2 sqrt."""
    s, c = math.sin(phase), math.cos(phase)
    u1 = w * tau
    u2 = 2.0 * u1
    return (imbalance * (s - u1 * c) / (1.0 + u1 * u1)
            + blade * (2.0 * s * c - u2 * (c * c - s * s)) / (1.0 + u2 * u2))  # fmt: skip


@njit(cache=True, fastmath=FASTMATH, **NO_NRT)
def loadcell_convert(state, params, noise, ring, t_us, out):
    """If a conversion is due at `t_us`, read every cell into `out` (N, tared) and the ring; True then.

    Consumes one noise row per conversion. `out` needs state[S_N] elements.
    """
    row, r = open_sample(state, params[P_RATE], 0.0, noise, ring, t_us)  # delivered on conversion
    if r < 0:
        return False
    n = int(state[S_N])
    rating, lsb, code_max, tau = params[P_RATING], params[P_LSB], params[P_CODE_MAX], params[P_TAU]
    taring = state[S_TARE_LEFT] > 0.0
    late = (t_us - ring[r, STAMP]) * 1e-6  # the ADC samples at its stamp, up to a tick before now
    for k in range(n):
        i = S_ROTORS + NR * k
        w = state[i + R_OMEGA]
        phase = state[i + R_PHASE] - w * late
        vib = vibration(tau, w, params[P_IMB] * params[P_COUPLING] * w * w, params[P_BLADE] * state[i + R_THRUST], phase)
        f = state[i + R_FORCE] + vib
        sat = abs(f) >= rating
        f = min(max(f, -rating), rating)
        state[i + R_DRIFT] += params[P_DRIFT] * noise[row, 2 * k + 1]
        v = state[i + R_GAIN] * f + state[i + R_OFFSET] + state[i + R_DRIFT] + params[P_NOISE] * noise[row, 2 * k]
        code = math.floor(v / lsb + 0.5)
        if code >= code_max or code < -code_max:
            sat = True
            code = min(max(code, -code_max), code_max - 1.0)
        raw = code * lsb
        if taring:
            state[i + R_TARE_ACC] += raw
        reading = raw - state[i + R_TARE]
        state[i + R_SAT] = 1.0 if sat else 0.0
        out[k] = reading
        ring[r, RING_THRUST + k] = reading
        ring[r, RING_HEALTHY + k] = 0.0 if sat else 1.0
    if taring:
        state[S_TARE_LEFT] -= 1.0
        if state[S_TARE_LEFT] == 0.0:
            for k in range(n):
                i = S_ROTORS + NR * k
                state[i + R_TARE] = state[i + R_TARE_ACC] / state[S_TARE_TOTAL]
    return True


class LoadCells(SampledSensor):
    """The cells of one vehicle: per-cell offset and gain drawn from `rng`, tare, delivery ring.

    `moving_mass` (kg, per rotor) is the motor, rotor and mount mass the cell carries (from the
    vehicle's parameter file). The World calls `loadcell_update` for every rotor each tick and
    `loadcell_convert` once per tick with `state`, `params`, `noise.noise`, `ring`.
    """

    def __init__(self, params: np.ndarray, moving_mass, rng: np.random.Generator, block_ticks: int = 1000):
        mass = np.atleast_1d(np.asarray(moving_mass, dtype=np.float64))
        if not 1 <= mass.size <= MAX_ROTORS or np.any(~np.isfinite(mass)) or np.any(mass < 0):
            raise ValueError(f"moving_mass needs 1..{MAX_ROTORS} finite values >= 0 kg, got {moving_mass!r}")
        state = np.zeros(N_STATE)
        self.n = mass.size
        state[S_N] = self.n
        state[S_ALPHA_DT] = math.nan
        for k in range(self.n):
            i = S_ROTORS + NR * k
            state[i + R_MASS] = mass[k]
            state[i + R_OFFSET] = params[P_OFFSET_STD] * rng.standard_normal()
            state[i + R_GAIN] = 1.0 + params[P_GAIN_STD] * rng.standard_normal()
        super().__init__(params, state, rng, params[P_RATE], 0.0, NOISE_COLS, RING_COLS, block_ticks)

    def settle(self, f_axial: float) -> None:
        """Start every cell's analog stage settled at its static load, the rotor stopped (a cell is
        powered up under its load): a tare begun while the stage still rose from 0 would be biased
        by m f_axial tau / (tare period), 1.5 % of a rotor's hover thrust on the column cell."""
        for k in range(self.n):
            i = S_ROTORS + NR * k
            self.state[i + R_FORCE] = -self.state[i + R_MASS] * f_axial

    def start_tare(self, n_samples: int) -> None:
        """Average the next `n_samples` conversions (vehicle at rest) into each cell's tare."""
        if n_samples < 1:
            raise ValueError(f"tare needs at least one sample, got {n_samples!r}")
        for k in range(self.n):
            self.state[S_ROTORS + NR * k + R_TARE_ACC] = 0.0
        self.state[S_TARE_TOTAL] = self.state[S_TARE_LEFT] = float(n_samples)

    @property
    def tared(self) -> bool:
        return self.state[S_TARE_TOTAL] > 0.0 and self.state[S_TARE_LEFT] == 0.0

    @property
    def healthy(self) -> tuple[bool, ...]:
        """Per cell: False if its last conversion hit the rating or the ADC's code range."""
        return tuple(self.state[S_ROTORS + NR * k + R_SAT] == 0.0 for k in range(self.n))

    def samples(self, rows) -> list[LoadCellSample]:
        return [self._sample(row) for row in rows.tolist()]

    def poll_health(self, now_us: int) -> tuple[bool, ...] | None:
        """`poll` for a reader that needs only the newest sample's `healthy` (None: no new sample):
        the same rows consumed, without building a sample per row."""
        rows = self.delivery.rows(now_us)
        return self.healthy_of(rows[-1]) if rows else None

    def healthy_of(self, row) -> tuple[bool, ...]:
        """A ring row's (a list's, as `Delivery.rows` gives it) per-cell ADC health flags."""
        return tuple([v != 0.0 for v in row[RING_HEALTHY : RING_HEALTHY + self.n]])

    def _sample(self, row: list[float]) -> LoadCellSample:
        return new_sample(LoadCellSample, (int(row[0]), tuple(row[RING_THRUST : RING_THRUST + self.n]), self.healthy_of(row)))
