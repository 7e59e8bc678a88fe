"""Per-ESC telemetry over bidirectional DShot: rotor speed from the electrical period, bus current and voltage.

At each reply (exact clock, one per command frame) and for each rotor:
- speed: the ESC reports its electrical revolution period in whole microseconds, packed as a 9-bit
  base and a 3-bit shift (period = base << shift, the low bits truncated); the flight stack
  decodes it back to rad/s with the motor's pole count. The resolution is therefore 1 us of period
  below 512 us and 2^shift us above: 0.3 % of speed at a 5-inch hover (~660 us). A motor slower
  than the largest period reads 0.
- current: the ESC's DC-side current (throttle x winding current, what a low-side shunt averaged
  over the PWM period measures), with white noise, quantised, negative readings truncated to 0
  as the telemetry format does;
- voltage: the bus voltage with white noise, quantised.
A reply is lost with probability drop_probability (its three values are NaN: the reader holds the
last). Samples are stamped with the instant they describe and visible `latency` later.
"""

from __future__ import annotations

import math
from statistics import NormalDist

import numpy as np
from numba import njit

from flightstack.types import EscSample, new_sample
from sitl.borrowed import NO_NRT
from sitl.config import ConfigError, Spec, load_config
from sitl.physics import layout as L
from sitl.sensors.clock import N_HEADER, SampledSensor, check_rate, open_sample

SCHEMA = {
    "erpm.rate": Spec("Hz", positive=True),
    "erpm.latency": Spec("s", min=0.0, max=0.1),
    "erpm.pole_count": Spec("", min=2.0, max=100.0),
    "erpm.mantissa_bits": Spec("", min=4.0, max=16.0),
    "erpm.max_shift": Spec("", min=0.0, max=15.0),
    "erpm.drop_probability": Spec("", min=0.0, max=1.0),
    "power.current_noise": Spec("A", min=0.0),
    "power.current_resolution": Spec("A", positive=True),
    "power.voltage_noise": Spec("V", min=0.0),
    "power.voltage_resolution": Spec("V", positive=True),
}

P_RATE, P_LATENCY_US, P_PAIRS, P_BASE_MAX, P_SHIFT_MAX, P_DROP = range(6)  # P_DROP: a normal quantile
P_I_NOISE, P_I_RES, P_V_NOISE, P_V_RES = range(6, 10)
N_PARAMS = 10
N_STATE = N_HEADER
CH = 3  # per rotor: speed rad/s, current A, voltage V
RING_VALUES = 2  # ring row: stamp, visible, then CH values per rotor (MAX_ROTORS)
RING_COLS = RING_VALUES + CH * L.MAX_ROTORS
NOISE_COLS = CH * L.MAX_ROTORS  # per rotor: dropout uniform, current, voltage


def load_esc_params(name: str = "esc", overrides: dict | None = None) -> np.ndarray:
    c = load_config(name, SCHEMA, overrides)
    poles = c["erpm.pole_count"]
    if poles != round(poles) or poles % 2:
        raise ConfigError(f"{name}: erpm.pole_count {poles!r} must be an even whole number")
    p = np.zeros(N_PARAMS)
    p[P_RATE] = check_rate(name, "erpm.rate", c["erpm.rate"])
    p[P_LATENCY_US] = round(c["erpm.latency"] * 1e6)
    p[P_PAIRS] = poles / 2
    p[P_BASE_MAX] = 2 ** round(c["erpm.mantissa_bits"]) - 1
    p[P_SHIFT_MAX] = round(c["erpm.max_shift"])
    drop = c["erpm.drop_probability"]
    # compared with the row's standard normal directly (the same event as its uniform < drop): no erf per reply
    p[P_DROP] = -math.inf if drop <= 0.0 else (math.inf if drop >= 1.0 else NormalDist().inv_cdf(drop))
    p[P_I_NOISE], p[P_I_RES] = c["power.current_noise"], c["power.current_resolution"]
    p[P_V_NOISE], p[P_V_RES] = c["power.voltage_noise"], c["power.voltage_resolution"]
    return p


@njit(cache=True, error_model="numpy")
def encoded_speed(params, omega):
    """The speed (rad/s) the flight stack decodes from the ESC's packed electrical period."""
    if omega <= 0.0:
        return 0.0
    pairs = params[P_PAIRS]
    period = math.floor(2.0 * math.pi * 1e6 / (omega * pairs) + 0.5)  # us per electrical revolution
    shift = 0
    scale = 1.0  # 2 ** shift, doubled with it (exact: two float powers per comparison were ~half a reply)
    while period > params[P_BASE_MAX] * scale + (scale - 1.0) and shift < params[P_SHIFT_MAX]:
        shift += 1
        scale *= 2.0
    base = math.floor(period / scale)
    if base > params[P_BASE_MAX]:
        return 0.0  # slower than the frame can carry: reads as stopped
    return 2.0 * math.pi * 1e6 / (base * scale * pairs)


@njit(cache=True, error_model="numpy", **NO_NRT)
def esc_sample(state, params, noise, ring, t_us, x, a, thr, vbus, n):
    """If a reply is due at `t_us`, write each rotor's (speed, current, voltage) as read to the ring."""
    row, r = open_sample(state, params[P_RATE], params[P_LATENCY_US], noise, ring, t_us)
    if r < 0:
        return False
    for i in range(n):
        c = RING_VALUES + CH * i
        if noise[row, CH * i] < params[P_DROP]:
            ring[r, c] = ring[r, c + 1] = ring[r, c + 2] = math.nan
            continue
        ring[r, c] = encoded_speed(params, x[L.X_OMEGA + i])
        cur = thr[i] * a[i, L.A_CURRENT] + params[P_I_NOISE] * noise[row, CH * i + 1]
        ring[r, c + 1] = max(math.floor(cur / params[P_I_RES] + 0.5) * params[P_I_RES], 0.0)
        v = vbus + params[P_V_NOISE] * noise[row, CH * i + 2]
        ring[r, c + 2] = math.floor(v / params[P_V_RES] + 0.5) * params[P_V_RES]
    return True


class EscTelemetry(SampledSensor):
    """The ESCs' noise block and telemetry ring (one row per reply, every rotor)."""

    def __init__(self, params: np.ndarray, rng: np.random.Generator, block_ticks: int = 1000,
                 n_rotors: int = L.MAX_ROTORS):
        super().__init__(
            params, np.zeros(N_STATE), rng, params[P_RATE], params[P_LATENCY_US] * 1e-6, NOISE_COLS, RING_COLS, block_ticks
        )
        self.n_rotors = n_rotors

    def samples(self, rows) -> list[EscSample]:
        """Reply rounds of ring rows, stamped with the instant they describe (lost: NaN)."""
        end = RING_VALUES + CH * self.n_rotors  # rotor-major: speed, current, voltage of rotor 0, ...
        return [new_sample(EscSample, (int(r[0]), tuple(r[RING_VALUES:end:CH]), tuple(r[RING_VALUES + 1 : end : CH]), tuple(r[RING_VALUES + 2 : end : CH])))
                for r in rows.tolist()]  # fmt: skip
