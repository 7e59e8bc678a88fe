"""INA226 power monitor: bus voltage and current (through the shunt) at its register resolution.

At each sample (exact clock) the bus voltage and the shunt voltage I R_shunt get white noise, are
quantised to 1.25 mV and 2.5 uV (INA226 datasheet) and clipped to the input ranges; the current is
the quantised shunt voltage over R_shunt, as the board's firmware computes it. Samples are stamped
with the instant they describe and become visible after the conversion time.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from flightstack.types import PowerSample, new_sample
from sitl.borrowed import NO_NRT
from sitl.config import Spec, load_config
from sitl.sensors.clock import N_HEADER, SampledSensor, check_rate, open_sample

SCHEMA = {
    "ina226.rate": Spec("Hz", positive=True),
    "ina226.latency": Spec("s", min=0.0, max=1.0),
    "ina226.shunt_resistance": Spec("ohm", positive=True),
    "ina226.shunt_lsb": Spec("V", positive=True),
    "ina226.bus_lsb": Spec("V", positive=True),
    "ina226.shunt_full_scale": Spec("V", positive=True),
    "ina226.bus_full_scale": Spec("V", positive=True),
    "ina226.shunt_noise": Spec("V", min=0.0),
    "ina226.bus_noise": Spec("V", min=0.0),
}

P_RATE, P_LATENCY_US, P_SHUNT, P_SHUNT_LSB, P_BUS_LSB, P_SHUNT_FS, P_BUS_FS, P_SHUNT_NOISE, P_BUS_NOISE = range(9)
N_PARAMS = 9

N_STATE = N_HEADER
NOISE_COLS = 2
RING_V, RING_I = 2, 3  # ring row: stamp, visible, voltage, current
RING_COLS = 4


def load_power_params(name: str = "power", overrides: dict | None = None) -> np.ndarray:
    """Parameter array (indices P_*) from a power-monitor parameter file."""
    c = load_config(name, SCHEMA, overrides)
    p = np.zeros(N_PARAMS)
    p[P_RATE] = check_rate(name, "ina226.rate", c["ina226.rate"])
    p[P_LATENCY_US] = round(c["ina226.latency"] * 1e6)
    p[P_SHUNT] = c["ina226.shunt_resistance"]
    p[P_SHUNT_LSB], p[P_BUS_LSB] = c["ina226.shunt_lsb"], c["ina226.bus_lsb"]
    p[P_SHUNT_FS], p[P_BUS_FS] = c["ina226.shunt_full_scale"], c["ina226.bus_full_scale"]
    p[P_SHUNT_NOISE], p[P_BUS_NOISE] = c["ina226.shunt_noise"], c["ina226.bus_noise"]
    return p


@njit(cache=True)
def _quantise(v, lsb, lo, hi):
    return min(max(math.floor(v / lsb + 0.5) * lsb, lo), hi)


@njit(cache=True, **NO_NRT)
def power_sample(state, params, noise, ring, t_us, voltage, current):
    """If a reading is due at `t_us`, write (voltage V, current A) as measured to the ring; True then.

    Consumes one noise row (2 normals) per reading.
    """
    row, r = open_sample(state, params[P_RATE], params[P_LATENCY_US], noise, ring, t_us)
    if r < 0:
        return False
    fs = params[P_SHUNT_FS]
    ring[r, RING_V] = _quantise(voltage + params[P_BUS_NOISE] * noise[row, 0], params[P_BUS_LSB], 0.0, params[P_BUS_FS])
    shunt = _quantise(current * params[P_SHUNT] + params[P_SHUNT_NOISE] * noise[row, 1], params[P_SHUNT_LSB], -fs, fs)
    ring[r, RING_I] = shunt / params[P_SHUNT]
    return True


class PowerMonitor(SampledSensor):
    """The INA226's noise block and delivery ring."""

    def __init__(self, params: np.ndarray, rng: np.random.Generator, block_ticks: int = 1000):
        super().__init__(
            params, np.zeros(N_STATE), rng, params[P_RATE], params[P_LATENCY_US] * 1e-6, NOISE_COLS, RING_COLS, block_ticks
        )

    def samples(self, rows) -> list[PowerSample]:
        """Readings of ring rows, stamped with the instant they describe (fields by position: t_us,
        voltage, current)."""
        return [new_sample(PowerSample, (int(t), v, i)) for t, _, v, i in rows.tolist()]
