"""Load-cell plausibility, per rotor: range, stuck, noise, measured-versus-modelled thrust, freshness.

Each ADC reading (N, tared) goes through `check_reading` with the moving mass's inertial force
(added back for the thrust comparison) and the rotor's current throttle; `check_fresh` runs at the thrust-loop rate. A
verdict latches; its action (bypass, the failed-rotor law) is the fault manager's
(flightstack/health/faults.py), which alone forgets it (FLT_CLEAR, disarmed):
- RANGE: three successive readings outside [LC_FS_MIN, LC_FS_MAX] (a landing shock lasts one or
  two), or one infinite (a broken bridge; a NaN is an ADC that did not answer, which the frame
  never passes here: freshness finds it);
- STUCK: the same reading, bit for bit, for LC_FS_STUCK_T (the ADC's noise makes a repeat of a
  24-bit code practically impossible, so a repeat means the value is not being converted);
- NOISE: at least half of the last 16 changes of the successive-reading difference (the second
  difference, readings 3.1 ms apart) larger than LC_FS_NOISE: the second difference cancels the
  thrust and its rate, so a real thrust change however fast passes (a rotor spun up through a jet's
  inflow gains 0.3 N per reading, the FC cascade's 500 Hz throttle moves it as fast) while white
  noise of RMS s gives sqrt(6) s (a sound cell's 0.021 N: 0.052 N, 2.9 x under the threshold; the
  20 x burst: 1.0 N, 7 x over); counting jumps instead of averaging their squares lets one landing
  shock (two jumps) through;
- IMPLAUSIBLE: measured minus modelled thrust, both low-passed over 0.1 s, beyond
  max(LC_FS_RES_N, LC_FS_RES_FR x modelled) for LC_FS_RES_T. The model is the controller's own
  static map (flightstack/control/thrust_map.py) applied to the throttle the rotor is given: in
  feedback a drifting cell drags the throttle away from the map, in bypass the reading leaves it;
  either way the two disagree by the drift. Inflow (the fan's VRS) moves real thrust off the map by
  up to ~0.3 N at hover (SITL), under the default bound;
- STALE: no reading for LC_FS_STALE (the ADC stopped answering);
- MOTOR: the residual check trips with the (sound, noisy, fresh) cell reading less than
  MOT_FS_FR of the modelled thrust (the dead-motor check's own fraction, flightstack/health/motor.py): the motor or its ESC failed, the cell is telling the truth.
  A cell that reads zero is caught first, as stuck or jumping; a drifting cell in feedback keeps
  reading the target, far above that fraction.
Verdicts are reached only while armed: disarmed, a cell carries handling loads and a rig's beam
resting on its stop (the ADC's own saturation flag still blocks arming). Compiled scalar code over
one rotor's record (the whole detector array and the rotor's index), like the thrust loop it guards;
the frame (flightstack/frame.py) calls it for every answered reading.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, typeof, types

from flightstack.bundle import FRAME_JIT, records
from flightstack.control import thrust_loop as tl
from flightstack.control.thrust_map import thrust_for_throttle
from flightstack.params import ParamTable

OK, RANGE, STUCK, NOISE, IMPLAUSIBLE, STALE, MOTOR, SUM = range(8)  # SUM: flightstack/health/thrust_sum.py
NAMES = ("ok", "out of range", "stuck", "noisy", "implausible against the motor model", "no data",
         "rotor makes no thrust (motor failed)", "reads more thrust than the IMU sees")

F8 = np.float64

# one rotor's detector record (the vehicle's: new_detector)
DET = np.dtype(
    [
        ("seen", F8),  # readings seen
        ("t_last", F8),  # us, stamp of the last reading
        ("last", F8),  # N, the last reading
        ("t_same", F8),  # us, since when the reading has not changed
        ("jumps", F8),  # the last 16 differences, one bit each: 1 if larger than LC_FS_NOISE
        ("meas", F8),  # N, low-passed reading
        ("model", F8),  # N, low-passed modelled thrust
        ("t_res", F8),  # us, since when the residual is beyond its bound (-1: it is not)
        ("fault", F8),  # verdict (OK .. STALE), latched
        ("t_fault", F8),  # us, when the verdict was reached
        ("out", F8),  # successive readings out of range
        ("diff", F8),  # N, the last successive-reading difference (the noise check's second difference)
    ],
    align=True,
)

# the shared threshold array
Q_ENABLE, Q_MIN, Q_MAX, Q_STUCK_T, Q_NOISE, Q_RES_N, Q_RES_FR, Q_RES_T, Q_STALE, Q_MOT_FR, Q_MOT_HELD_T = range(11)
N_Q = 11  # Q_MOT_HELD_T: the dead-motor check's (flightstack/health/motor.py), carried here for the frame
Q_NAMES = ("LC_FS_ENABLE", "LC_FS_MIN", "LC_FS_MAX", "LC_FS_STUCK_T", "LC_FS_NOISE", "LC_FS_RES_N",
            "LC_FS_RES_FR", "LC_FS_RES_T", "LC_FS_STALE", "MOT_FS_FR", "MOT_FS_HELD_T")
WINDOW_S = 0.1  # time constant of the residual averages: ~32 readings at 320 Hz
JUMP_HISTORY = 16  # differences remembered by the noise check
RANGE_READINGS = 3  # successive out-of-range readings that make a RANGE verdict


def new_detector(n_rotors: int) -> np.ndarray:
    """The rotors' detector records (DET), one per rotor (flightstack/bundle.py records)."""
    d = records(n_rotors, DET)
    d["t_res"] = -1.0
    return d


def thresholds(params: ParamTable, out: np.ndarray | None = None) -> np.ndarray:
    """The threshold array (indices Q_*) from the LC_FS_ parameters."""
    q = np.zeros(N_Q) if out is None else out
    for i, name in enumerate(Q_NAMES):
        q[i] = params[name]
    return q


# latch's types, given: numba types a verdict code passed as a module constant (RANGE, ...) as its
# literal value, and without them would compile a latch per code (five of them, ~1 s of a cold start)
LATCH_SIGNATURE = types.int64(typeof(np.zeros(1, DET)), types.int64, types.int64, types.int64)


@njit(LATCH_SIGNATURE, **FRAME_JIT)
def latch(d, i, code, t_us):
    """Rotor i's verdict `code` at t_us unless one is latched already; returns the latched verdict."""
    if d[i].fault == OK:
        d[i].fault = code
        d[i].t_fault = t_us
    return int(d[i].fault)


@njit(**FRAME_JIT)
def _bits(x):
    n = 0
    while x:
        n += x & 1
        x >>= 1
    return n


@njit(**FRAME_JIT)
def check_reading(d, i, q, p, t_us, reading, inertial, throttle):
    """Rotor i's (its row of d) reading (N, as the ADC gave it) at `t_us`, the moving mass's inertial force (N, added back
    for the thrust comparison only: range, repeats and jumps are the ADC's), the rotor at `throttle`
    (p: the thrust loop's parameter array, for the static map and the bus voltage). Returns the
    verdict (latched; OK while enabled and sound)."""
    r = d[i]
    if q[Q_ENABLE] < 0.5 or r.fault != OK:
        return int(r.fault)
    if p[tl.P_ARMED] < 0.5:  # disarmed, the cells carry handling and a rig's stop: no verdict, fresh history
        r.seen = 0.0
        r.out = 0.0
        r.jumps = 0.0
        r.diff = 0.0
        r.t_res = -1.0
        return OK
    model = thrust_for_throttle(throttle, p[tl.P_KT], p[tl.P_KQ], p[tl.P_LAM], p[tl.P_RES], p[tl.P_VBUS])
    if not math.isfinite(reading):
        return latch(d, i, RANGE, t_us)
    if reading < q[Q_MIN] or reading > q[Q_MAX]:
        r.out += 1.0
        if r.out >= RANGE_READINGS:
            return latch(d, i, RANGE, t_us)
    else:
        r.out = 0.0
    if r.seen == 0.0:
        r.last = reading
        r.t_same = t_us
        r.meas = reading + inertial
        r.model = model
    else:
        dt = (t_us - r.t_last) * 1e-6
        a = 1.0 - math.exp(-dt / WINDOW_S) if dt > 0.0 else 0.0
        diff = reading - r.last
        # the first difference has no predecessor: judged against 0, as a reading against a still one
        jump = abs(diff - r.diff) > q[Q_NOISE]
        r.jumps = ((int(r.jumps) << 1) | (1 if jump else 0)) & ((1 << JUMP_HISTORY) - 1)
        r.diff = diff
        r.meas += a * (reading + inertial - r.meas)
        r.model += a * (model - r.model)
        if diff != 0.0:
            r.t_same = t_us
        r.last = reading
    r.seen += 1.0
    r.t_last = t_us
    if (t_us - r.t_same) * 1e-6 >= q[Q_STUCK_T]:
        return latch(d, i, STUCK, t_us)
    if _bits(int(r.jumps)) * 2 >= JUMP_HISTORY:
        return latch(d, i, NOISE, t_us)
    bound = max(q[Q_RES_N], q[Q_RES_FR] * abs(r.model))
    if abs(r.meas - r.model) > bound:
        if r.t_res < 0.0:
            r.t_res = t_us
        if (t_us - r.t_res) * 1e-6 >= q[Q_RES_T]:
            dead = r.meas < q[Q_MOT_FR] * r.model
            return latch(d, i, MOTOR if dead else IMPLAUSIBLE, t_us)
    else:
        r.t_res = -1.0
    return OK


@njit(**FRAME_JIT)
def stale(q_enable, q_stale, fault, seen, t_last, t_us):
    """True once a sound cell (verdict `fault` OK), checked (q_enable) and read at least once (seen),
    has had no reading since t_last for more than q_stale s. Scalars: the check runs for every rotor
    at every thrust-loop step, where each array argument would cost two atomic reference-count
    operations (docs/architecture.md, "Keeping the compiled path cheap")."""
    return q_enable >= 0.5 and fault == OK and seen != 0.0 and (t_us - t_last) * 1e-6 > q_stale


@njit(**FRAME_JIT)
def check_fresh(d, i, q, t_us):
    """At the thrust-loop rate, rotor i (its row of d): STALE once no reading arrived for LC_FS_STALE
    (after the first). Returns the verdict."""
    if stale(q[Q_ENABLE], q[Q_STALE], d[i].fault, d[i].seen, d[i].t_last, t_us):
        return latch(d, i, STALE, t_us)
    return int(d[i].fault)


def reset(d: np.ndarray, rotor: int) -> None:
    """Forget rotor's verdict and history (a ground station re-enabling its feedback)."""
    d[rotor] = 0.0  # every field
    d[rotor]["t_res"] = -1.0


class LoadCellMonitor:
    """The detector rows of one vehicle and their thresholds, kept in step with the LC_FS_ parameters.

    `rows` and `q` are the arrays the compiled frame passes to check_reading / check_fresh."""

    def __init__(self, n_rotors: int, params: ParamTable) -> None:
        self.rows = new_detector(n_rotors)
        self.q = thresholds(params)
        self._params = params
        params.subscribe(self._on_param)

    def _on_param(self, name: str, _value) -> None:
        if name in Q_NAMES:
            thresholds(self._params, self.q)

    def reading(self, rotor: int, t_us: int, value: float, throttle: float, p: np.ndarray, inertial: float = 0.0) -> int:
        return check_reading(self.rows, rotor, self.q, p, float(t_us), float(value), float(inertial), float(throttle))

    def fresh(self, rotor: int, t_us: int) -> int:
        return check_fresh(self.rows, rotor, self.q, float(t_us))

    def verdict(self, rotor: int) -> tuple[int, int]:
        """(fault code, detection time us) of a rotor; (OK, 0) when sound."""
        r = self.rows[rotor]
        return int(r["fault"]), int(r["t_fault"])

    def reset(self, rotor: int) -> None:
        reset(self.rows, rotor)
