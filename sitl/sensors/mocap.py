"""Motion capture (OptiTrack Prime13 class): rigid-body pose at 120 Hz (or 240 Hz), seeded noise,
latency and dropped frames.

Each frame (exact clock) takes the true position plus isotropic white noise and the true attitude
rotated by a small random body-frame rotation (noise vector v, q <- q * exp(v / 2)). Frames are
stamped with their exposure instant and become visible `latency` later, plus the extra latency a
test or ground station sets in flight (SIM_MOCAP_LAT, `Mocap.set_extra_latency`, up to
MAX_EXTRA_LATENCY_S: a congested network or a starved host); a frame is dropped (never delivered)
with probability `drop_probability`, decided by the sample's own noise row.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from flightstack.types import MocapSample, new_sample
from sitl.borrowed import NO_NRT
from sitl.config import Spec, load_config
from sitl.environment.noise import normal_to_uniform, take_row
from sitl.sensors.clock import N_HEADER, SampledSensor, check_rate, due_stamp, stamp_row

SCHEMA = {
    "mocap.rate": Spec("Hz", positive=True),
    "mocap.latency": Spec("s", min=0.0, max=1.0),
    "mocap.position_noise": Spec("m", min=0.0),
    "mocap.attitude_noise": Spec("deg", min=0.0),
    "mocap.drop_probability": Spec("", min=0.0, max=1.0),
}

P_RATE, P_LATENCY_US, P_POS_NOISE, P_ATT_NOISE, P_DROP, P_EXTRA_US = range(6)
N_PARAMS = 6
MAX_EXTRA_LATENCY_S = 1.0  # SIM_MOCAP_LAT's range (the ring holds the frames that many seconds late)

N_STATE = N_HEADER
NOISE_COLS = 7  # position (3), rotation (3), drop decision (1)
RING_POS, RING_Q = 2, 5  # ring row: stamp, visible, position (3), q (4)
RING_COLS = 9


def load_mocap_params(name: str = "mocap", overrides: dict | None = None) -> np.ndarray:
    """Parameter array (indices P_*) from a motion-capture parameter file."""
    c = load_config(name, SCHEMA, overrides)
    p = np.zeros(N_PARAMS)
    p[P_RATE] = check_rate(name, "mocap.rate", c["mocap.rate"])
    p[P_LATENCY_US] = round(c["mocap.latency"] * 1e6)
    p[P_POS_NOISE] = c["mocap.position_noise"]
    p[P_ATT_NOISE] = math.radians(c["mocap.attitude_noise"])
    p[P_DROP] = c["mocap.drop_probability"]
    return p


@njit(cache=True, **NO_NRT)
def mocap_sample(state, params, noise, ring, t_us, position, q):
    """If a frame is due at `t_us`, expose it; write it to the ring unless dropped. True if written.

    position (3,) NED, m; q (4,) w, x, y, z body FRD -> NED. Consumes one noise row per frame.
    """
    stamp = due_stamp(state, params[P_RATE], t_us)
    if stamp < 0:
        return False
    row = take_row(state, noise)
    if normal_to_uniform(noise[row, 6]) < params[P_DROP]:
        return False
    r = stamp_row(state, ring, stamp, params[P_LATENCY_US] + params[P_EXTRA_US])
    for k in range(3):
        ring[r, RING_POS + k] = position[k] + params[P_POS_NOISE] * noise[row, k]
    vx = params[P_ATT_NOISE] * noise[row, 3]
    vy = params[P_ATT_NOISE] * noise[row, 4]
    vz = params[P_ATT_NOISE] * noise[row, 5]
    angle = math.sqrt(vx * vx + vy * vy + vz * vz)
    c = math.cos(0.5 * angle)
    s = 0.5 if angle == 0.0 else math.sin(0.5 * angle) / angle
    dw, dx, dy, dz = c, s * vx, s * vy, s * vz
    w, x, y, z = q[0], q[1], q[2], q[3]
    qw = w * dw - x * dx - y * dy - z * dz
    qx = w * dx + x * dw + y * dz - z * dy
    qy = w * dy - x * dz + y * dw + z * dx
    qz = w * dz + x * dy - y * dx + z * dw
    n = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    ring[r, RING_Q] = qw / n
    ring[r, RING_Q + 1] = qx / n
    ring[r, RING_Q + 2] = qy / n
    ring[r, RING_Q + 3] = qz / n
    return True


class Mocap(SampledSensor):
    """The motion-capture stream's noise block and delivery ring (dropped frames never appear)."""

    def __init__(self, params: np.ndarray, rng: np.random.Generator, block_ticks: int = 1000):
        super().__init__(
            params, np.zeros(N_STATE), rng, params[P_RATE], params[P_LATENCY_US] * 1e-6 + MAX_EXTRA_LATENCY_S,
            NOISE_COLS, RING_COLS, block_ticks,
        )

    def set_extra_latency(self, seconds: float) -> None:
        """Delay every frame exposed from now on by `seconds` more (0..MAX_EXTRA_LATENCY_S); frames
        already written keep theirs, so a lowered latency never delivers out of order (the ring is
        read in write order: a frame waits for the one before)."""
        if not 0.0 <= seconds <= MAX_EXTRA_LATENCY_S:
            raise ValueError(f"mocap extra latency {seconds!r} s: expected 0..{MAX_EXTRA_LATENCY_S:g}")
        self.params[P_EXTRA_US] = round(seconds * 1e6)

    def samples(self, rows) -> list[MocapSample]:
        """Frames of ring rows, stamped with their exposure time (fields by position: t_us, position, q)."""
        return [new_sample(MocapSample, (int(t), (x, y, z), (qw, qx, qy, qz)))
                for t, _, x, y, z, qw, qx, qy, qz in rows.tolist()]  # fmt: skip
