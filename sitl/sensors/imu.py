"""BNO055-style IMU: fused Euler angles, body rates and specific force at 100 Hz.

At each sample (exact 100 Hz clock) the true attitude quaternion becomes aerospace ZYX Euler angles
(the flight stack's roll/pitch/yaw; the BNO055's own register convention differs and is converted
on the real board), and every channel gets its per-seed bias, white noise and the BNO055's output
resolution; rates and specific force clip at the fusion-mode ranges (2000 deg/s, 4 g). Angles wrap
to [-pi, pi) (pitch stays within +/-pi/2). Samples are stamped with the
instant they describe and become visible `latency` later (fusion period plus bus read).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from flightstack.types import ImuSample, new_sample
from sitl.borrowed import NO_NRT
from sitl.config import Spec, load_config
from sitl.sensors.clock import N_HEADER, SampledSensor, check_rate, open_sample

SCHEMA = {
    "imu.rate": Spec("Hz", positive=True),
    "imu.latency": Spec("s", min=0.0, max=1.0),
    "imu.angle_noise": Spec("deg", min=0.0),
    "imu.yaw_noise": Spec("deg", min=0.0),
    "imu.angle_bias_std": Spec("deg", min=0.0),
    "imu.rate_noise": Spec("deg/s", min=0.0),
    "imu.rate_bias_std": Spec("deg/s", min=0.0),
    "imu.accel_noise": Spec("m/s^2", min=0.0),
    "imu.accel_bias_std": Spec("m/s^2", min=0.0),
    "imu.angle_resolution": Spec("deg", positive=True),
    "imu.rate_resolution": Spec("deg/s", positive=True),
    "imu.accel_resolution": Spec("m/s^2", positive=True),
    "imu.rate_range": Spec("deg/s", positive=True),
    "imu.accel_range": Spec("m/s^2", positive=True),
}

# parameters: rate, latency (us), per-channel noise (9: roll, pitch, yaw, p, q, r, ax, ay, az),
# per-channel bias std (9, used at construction), resolution (9), range (9; angles unbounded)
P_RATE, P_LATENCY_US, P_NOISE, P_BIAS_STD, P_RES, P_RANGE = 0, 1, 2, 11, 20, 29
N_PARAMS = 38
N_CH = 9

S_BIAS = N_HEADER  # per-channel bias (9), drawn at construction
N_STATE = S_BIAS + N_CH

RING_VALUES = 2  # ring row: stamp, visible, the 9 channels
RING_COLS = RING_VALUES + N_CH


def load_imu_params(name: str = "imu", overrides: dict | None = None) -> np.ndarray:
    """Parameter array (indices P_*) from an IMU parameter file (angles in the file in degrees)."""
    c = load_config(name, SCHEMA, overrides)
    d = math.radians
    p = np.zeros(N_PARAMS)
    p[P_RATE] = check_rate(name, "imu.rate", c["imu.rate"])
    p[P_LATENCY_US] = round(c["imu.latency"] * 1e6)
    p[P_NOISE : P_NOISE + N_CH] = [d(c["imu.angle_noise"])] * 2 + [d(c["imu.yaw_noise"])] + [
        d(c["imu.rate_noise"])
    ] * 3 + [c["imu.accel_noise"]] * 3
    p[P_BIAS_STD : P_BIAS_STD + N_CH] = [d(c["imu.angle_bias_std"])] * 3 + [d(c["imu.rate_bias_std"])] * 3 + [
        c["imu.accel_bias_std"]
    ] * 3
    p[P_RES : P_RES + N_CH] = [d(c["imu.angle_resolution"])] * 3 + [d(c["imu.rate_resolution"])] * 3 + [
        c["imu.accel_resolution"]
    ] * 3
    p[P_RANGE : P_RANGE + N_CH] = [math.inf] * 3 + [d(c["imu.rate_range"])] * 3 + [c["imu.accel_range"]] * 3
    return p


@njit(cache=True)
def _wrap(a):
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@njit(cache=True, **NO_NRT)
def imu_sample(state, params, noise, ring, t_us, q, rates, specific_force):
    """If an IMU sample is due at `t_us`, write it to the ring and return True.

    q               (4,) attitude quaternion w, x, y, z, body FRD -> NED (unit)
    rates           (3,) body rates p, q, r, rad/s
    specific_force  (3,) specific force in body FRD, m/s^2 (at rest about (0, 0, -g))
    Consumes one noise row (9 normals) per sample.
    """
    row, r = open_sample(state, params[P_RATE], params[P_LATENCY_US], noise, ring, t_us)
    if r < 0:
        return False
    # true values first, then bias, noise and resolution in place, indexed into the ring (a row
    # view would cost the compiled tick a reference count)
    v = RING_VALUES
    w, x, y, z = q[0], q[1], q[2], q[3]
    ring[r, v] = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    ring[r, v + 1] = math.asin(min(max(2.0 * (w * y - z * x), -1.0), 1.0))
    ring[r, v + 2] = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    for k in range(3):
        ring[r, v + 3 + k] = rates[k]
        ring[r, v + 6 + k] = specific_force[k]
    for k in range(N_CH):
        m = ring[r, v + k] + state[S_BIAS + k] + params[P_NOISE + k] * noise[row, k]
        if k == 1:
            m = min(max(m, -0.5 * math.pi), 0.5 * math.pi)
        elif k > 2:
            m = min(max(m, -params[P_RANGE + k]), params[P_RANGE + k])
        res = params[P_RES + k]
        m = math.floor(m / res + 0.5) * res
        ring[r, v + k] = _wrap(m) if k == 0 or k == 2 else m
    return True


class Imu(SampledSensor):
    """The IMU's state (per-seed biases drawn from `rng`), noise block and delivery ring."""

    def __init__(self, params: np.ndarray, rng: np.random.Generator, block_ticks: int = 1000):
        state = np.zeros(N_STATE)
        state[S_BIAS : S_BIAS + N_CH] = params[P_BIAS_STD : P_BIAS_STD + N_CH] * rng.standard_normal(N_CH)
        super().__init__(params, state, rng, params[P_RATE], params[P_LATENCY_US] * 1e-6, N_CH, RING_COLS, block_ticks)

    def samples(self, rows) -> list[ImuSample]:
        """Samples of ring rows, stamped with the instant they describe (fields by position: t_us,
        roll, pitch, yaw, rates, accel; flightstack.types.new_sample; the row unpacked in the
        loop's target, ~20 % less than indexing it)."""
        return [new_sample(ImuSample, (int(t), roll, pitch, yaw, (p, q, r), (ax, ay, az)))
                for t, _, roll, pitch, yaw, p, q, r, ax, ay, az in rows.tolist()]  # fmt: skip
