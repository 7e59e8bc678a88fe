"""The moving ground-effect plate: its position against time and the surface beneath a point.

Geometry (paper, Sec. ground effect): a horizontal plate `gap_below_rotor` below the exposed rotor
(at the rig's level attitude), its `length` side along the beam starting `gap_from_seesaw` out from
the pivot, its `width` side along the travel. The leading edge moves from `start_offset` to
`end_offset` relative to the rotor centre along the travel direction, waits, returns, waits, for
`repetitions` cycles (the file's default, or as started), then stays out.

Motion profile (documented choice; the paper gives only distance and duration): each translation
follows a half-cosine, s = s0 + (s1 - s0)(1 - cos(pi tau / T)) / 2, so the plate starts and stops
smoothly as a driven carriage does; peak speed is pi/2 times the mean (0.49 m/s for 50 cm in 1.6 s).

Covered share of a rotor disc (for the ground effect, sitl.physics.rotor.covered_ground_effect): the
disc (radius R, taken horizontal: the rig tilts by at most the stops' 30 deg, which the share
ignores) against the plate rectangle, as the product of its shares inside the two strips the
rectangle's edge pairs bound (exact while at most one edge of each pair crosses the disc, which the
60 x 50 cm plate against a 12.7 cm disc guarantees); each share is the circular-segment area
R^2 acos(d/R) - d sqrt(R^2 - d^2) over pi R^2.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from sitl.borrowed import NO_NRT
from sitl.config import ConfigError, Spec, load_config

SCHEMA = {
    "geometry.length": Spec("m", positive=True),
    "geometry.width": Spec("m", positive=True),
    "geometry.gap_below_rotor": Spec("m", positive=True),
    "geometry.gap_from_seesaw": Spec("m", min=0.0),
    "motion.start_offset": Spec("m"),
    "motion.end_offset": Spec("m"),
    "motion.travel_time": Spec("s", min=0.001),
    "motion.wait_time": Spec("s", min=0.0),
    "motion.repetitions": Spec("", min=1.0, max=1e6),
}

P_LENGTH, P_WIDTH, P_GAP_Z, P_GAP_PIVOT, P_S0, P_S1, P_TRAVEL_US, P_WAIT_US, P_REPS = range(9)
N_PARAMS = 9

# state: leading-edge offset now, cycle start (-1: idle), plate top z and ground z (NED, m),
# rotor centre (N, E), unit beam direction (N, E, pivot -> rotor), unit travel direction (N, E),
# along-beam coordinate of the plate's inner edge relative to the rotor centre, cycles to run
S_LEAD, S_T0, S_Z_TOP, S_Z_GROUND, S_RN, S_RE, S_BN, S_BE, S_TN, S_TE, S_INNER, S_REPS = range(12)
N_STATE = 12


def load_plate_params(name: str = "plate", overrides: dict | None = None) -> np.ndarray:
    """Parameter array (indices P_*) from a plate parameter file."""
    c = load_config(name, SCHEMA, overrides)
    if c["motion.repetitions"] != round(c["motion.repetitions"]):
        raise ConfigError(f"{name}: 'motion.repetitions': {c['motion.repetitions']} must be a whole number")
    p = np.zeros(N_PARAMS)
    p[P_LENGTH], p[P_WIDTH] = c["geometry.length"], c["geometry.width"]
    p[P_GAP_Z], p[P_GAP_PIVOT] = c["geometry.gap_below_rotor"], c["geometry.gap_from_seesaw"]
    p[P_S0], p[P_S1] = c["motion.start_offset"], c["motion.end_offset"]
    p[P_TRAVEL_US] = round(c["motion.travel_time"] * 1e6)
    p[P_WAIT_US] = round(c["motion.wait_time"] * 1e6)
    p[P_REPS] = c["motion.repetitions"]
    return p


@njit(cache=True, error_model="numpy")
def plate_cycle_duration_us(params):
    """Length (us) of one in-wait-out-wait cycle."""
    return 2 * (np.int64(params[P_TRAVEL_US]) + np.int64(params[P_WAIT_US]))


@njit(cache=True, error_model="numpy")
def plate_lead_offset(params, elapsed_us):
    """Leading-edge offset (m) from the rotor centre along the travel, `elapsed_us` into the
    repeating in-wait-out-wait cycle (start_offset before the start)."""
    s0, s1 = params[P_S0], params[P_S1]
    if elapsed_us < 0:
        return s0
    travel = np.int64(params[P_TRAVEL_US])
    wait = np.int64(params[P_WAIT_US])
    t = elapsed_us % plate_cycle_duration_us(params)
    if t < travel:
        return s0 + (s1 - s0) * 0.5 * (1.0 - math.cos(math.pi * t / travel))
    if t < travel + wait:
        return s1
    if t < 2 * travel + wait:
        return s1 + (s0 - s1) * 0.5 * (1.0 - math.cos(math.pi * (t - travel - wait) / travel))
    return s0


@njit(cache=True, error_model="numpy", **NO_NRT)
def plate_moving(state):
    """True while a plate sequence runs (plate_step has work)."""
    return state[S_T0] >= 0.0


@njit(cache=True, error_model="numpy", **NO_NRT)
def plate_placed(state):
    """True once the plate is placed under a rotor (plate_cover can be non-zero)."""
    return math.isfinite(state[S_INNER])


@njit(cache=True, error_model="numpy", **NO_NRT)
def plate_step(state, params, t_us):
    """Move the plate to its position at `t_us` (in place). After its last repetition the plate
    stays out (start_offset) and the sequence stops."""
    if not plate_moving(state):
        return
    elapsed = t_us - np.int64(state[S_T0])
    if elapsed >= plate_cycle_duration_us(params) * np.int64(state[S_REPS]):
        state[S_T0] = -1.0
        state[S_LEAD] = params[P_S0]
    else:
        state[S_LEAD] = plate_lead_offset(params, elapsed)


@njit(cache=True, error_model="numpy")
def _inside_share(d, radius):
    """Share of a disc of `radius` on the inner side of a straight edge at signed distance `d` from
    its centre (d > 0: the centre is inside by d)."""
    if d >= radius:
        return 1.0
    if d <= -radius:
        return 0.0
    h = abs(d)  # chord distance from the centre; the segment beyond it is the smaller part
    small = (radius * radius * math.acos(h / radius) - h * math.sqrt(radius * radius - h * h)) / (math.pi * radius * radius)
    return 1.0 - small if d > 0.0 else small


@njit(cache=True, error_model="numpy")
def _strip_share(c, lo, hi, radius):
    """Share of a disc centred at `c` inside the strip lo <= s <= hi."""
    return max(0.0, _inside_share(c - lo, radius) + _inside_share(hi - c, radius) - 1.0)


@njit(cache=True, error_model="numpy", **NO_NRT)
def plate_cover(state, params, point, radius):
    """Share 0..1 of a horizontal disc (centre `point` NED, `radius` m) over the plate, 0 if the
    disc is below the plate top."""
    if not plate_placed(state) or point[2] >= state[S_Z_TOP]:
        return 0.0
    dn = point[0] - state[S_RN]
    de = point[1] - state[S_RE]
    along = dn * state[S_BN] + de * state[S_BE]
    across = dn * state[S_TN] + de * state[S_TE]
    inner = state[S_INNER]
    lead = state[S_LEAD]
    return _strip_share(along, inner, inner + params[P_LENGTH], radius) * _strip_share(
        across, lead - params[P_WIDTH], lead, radius
    )


class Plate:
    """The plate's state and parameters; placed under a rig rotor and started from Python."""

    def __init__(self, params: np.ndarray, ground_z: float = math.inf):
        self.params = params
        self.state = np.zeros(N_STATE)
        self.state[S_T0] = -1.0
        self.state[S_LEAD] = params[P_S0]
        self.state[S_Z_GROUND] = ground_z
        self.state[S_Z_TOP] = math.inf
        self.state[S_INNER] = math.inf  # not placed: over nothing
        self.state[S_REPS] = params[P_REPS]

    def place(self, rotor_centre, pivot, travel) -> None:
        """Put the plate under `rotor_centre` (NED, m) of a rig pivoting at `pivot` (NED, m),
        travelling along the horizontal direction `travel` (NED), which must cross the beam."""
        r = np.asarray(rotor_centre, dtype=np.float64)
        b = r[:2] - np.asarray(pivot, dtype=np.float64)[:2]
        t = np.asarray(travel, dtype=np.float64)[:2]
        if np.linalg.norm(b) == 0.0 or np.linalg.norm(t) == 0.0:
            raise ValueError("plate placement needs a rotor away from the pivot and a horizontal travel direction")
        reach = float(np.linalg.norm(b))
        b, t = b / reach, t / np.linalg.norm(t)
        if abs(float(b @ t)) > 1e-6:
            raise ValueError(f"plate travel {travel!r} must be perpendicular to the beam {b!r}")
        self.state[S_RN], self.state[S_RE] = r[0], r[1]
        self.state[S_BN], self.state[S_BE] = b
        self.state[S_TN], self.state[S_TE] = t
        self.state[S_Z_TOP] = r[2] + self.params[P_GAP_Z]
        self.state[S_INNER] = self.params[P_GAP_PIVOT] - reach

    def start(self, t_us: int, repetitions: int | None = None) -> None:
        """Begin `repetitions` in/out cycles (default: the file's, the paper's 10) at `t_us`."""
        reps = self.params[P_REPS] if repetitions is None else repetitions
        if reps != int(reps) or reps < 1:
            raise ValueError(f"plate repetitions must be a whole number >= 1, got {repetitions!r}")
        self.state[S_REPS] = float(reps)
        self.state[S_T0] = float(t_us)

    def stop(self) -> None:
        """Withdraw the plate to its start position now."""
        self.state[S_T0] = -1.0
        self.state[S_LEAD] = self.params[P_S0]

    @property
    def sequence_duration_us(self) -> int:
        return int(plate_cycle_duration_us(self.params) * self.state[S_REPS])
