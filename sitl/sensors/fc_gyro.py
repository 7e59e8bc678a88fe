"""The flight controller's MEMS gyro (ICM-42688-P class): body rates at its ODR, for the FC cascade and INDI.

At each sample (exact clock) the true body rates get the per-seed residual bias and white noise of
the datasheet's noise density over the Nyquist band (sigma = ND sqrt(ODR / 2): the part's
anti-alias filter bounds the noise to the band it samples), are clipped to the full scale and
quantised to the 16-bit output. Samples are stamped with the instant they describe and become
visible `latency` later; the flight stack takes them in as GyroSample (FlightController.on_gyro;
the lockstep's deliver_fast reads the ring into the same intake).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from flightstack.types import GyroSample, new_sample
from sitl.borrowed import NO_NRT
from sitl.config import Spec, load_config
from sitl.sensors.clock import N_HEADER, SampledSensor, check_rate, open_sample

SCHEMA = {
    "gyro.rate": Spec("Hz", positive=True),
    "gyro.latency": Spec("s", min=0.0, max=0.1),
    "gyro.noise_density": Spec("deg/s/sqrt(Hz)", min=0.0),
    "gyro.bias_std": Spec("deg/s", min=0.0),
    "gyro.resolution": Spec("deg/s", positive=True),
    "gyro.range": Spec("deg/s", positive=True),
}

P_RATE, P_LATENCY_US, P_SIGMA, P_BIAS_STD, P_RES, P_RANGE = range(6)
N_PARAMS = 6
S_BIAS = N_HEADER  # per-axis bias (3), drawn at construction
N_STATE = S_BIAS + 3
RING_RATES = 2  # ring row: stamp, visible, p, q, r (rad/s)
RING_COLS = RING_RATES + 3


def load_fc_gyro_params(name: str = "fc_gyro", overrides: dict | None = None) -> np.ndarray:
    """Parameter array (indices P_*; rad/s) from a gyro parameter file (degrees in the file)."""
    c = load_config(name, SCHEMA, overrides)
    d = math.radians
    p = np.zeros(N_PARAMS)
    p[P_RATE] = check_rate(name, "gyro.rate", c["gyro.rate"])
    p[P_LATENCY_US] = round(c["gyro.latency"] * 1e6)
    p[P_SIGMA] = d(c["gyro.noise_density"]) * math.sqrt(p[P_RATE] / 2.0)
    p[P_BIAS_STD] = d(c["gyro.bias_std"])
    p[P_RES] = d(c["gyro.resolution"])
    p[P_RANGE] = d(c["gyro.range"])
    return p


@njit(cache=True, error_model="numpy", **NO_NRT)
def fc_gyro_sample(state, params, noise, ring, t_us, wp, wq, wr):
    """If a sample is due at `t_us`, write the measured rates (rad/s FRD) to the ring; True then."""
    row, r = open_sample(state, params[P_RATE], params[P_LATENCY_US], noise, ring, t_us)
    if r < 0:
        return False
    lim, res = params[P_RANGE], params[P_RES]
    for k in range(3):
        w = wp if k == 0 else (wq if k == 1 else wr)
        m = min(max(w + state[S_BIAS + k] + params[P_SIGMA] * noise[row, k], -lim), lim)
        ring[r, RING_RATES + k] = math.floor(m / res + 0.5) * res
    return True


class FcGyro(SampledSensor):
    """The gyro's state (per-seed biases drawn from `rng`), noise block and ring."""

    def __init__(self, params: np.ndarray, rng: np.random.Generator, block_ticks: int = 1000):
        state = np.zeros(N_STATE)
        state[S_BIAS : S_BIAS + 3] = params[P_BIAS_STD] * rng.standard_normal(3)
        super().__init__(params, state, rng, params[P_RATE], params[P_LATENCY_US] * 1e-6, 3, RING_COLS, block_ticks)

    def samples(self, rows) -> list[GyroSample]:
        """Samples of ring rows, stamped with the instant they describe."""
        return [new_sample(GyroSample, (int(t), (p, q, r))) for t, _, p, q, r in rows.tolist()]

