"""The one flight-controller frame: compiled stages that the typed FlightController API (a hardware
port) and the SITL's lockstep (sitl/lockstep.py run_frame) both call, on one bundle of the
controller's arrays, so the bench and the aircraft run the same code with the same rules.

In the order of Crazyflie's stabilizer loop (sensors -> estimator -> set-point -> controller ->
health -> power distribution), at the rates of flightstack/scheduler:

    imu_in / mocap_in / power_in   sensors -> estimator (flightstack/control/outer.py), per sample
    gyro_intake / esc_intake       the FC gyro and ESC telemetry (flightstack/control/modes.py), per
                                   sample, held for the next thrust tick
    outer_stage(f, t, dt)          100 Hz: health_frame (the thrust-sum check), then control
                                   (set-point -> position -> attitude -> mixer, or the failed-rotor law),
                                   then law_stage (the FC angle loop; the paper PID tracking the law)
    thrust_tick(f, t, dt)          500 Hz: health_tick (freshness), law_tick (the FC rate loop or INDI
                                   -> mixer, on the samples taken in), then power_distribution (the
                                   thrust loops or their bypass, or the rotor-speed / power loops
                                   -> throttle per rotor)
    loadcell_round(f, t, fs)       320 Hz, a conversion round in f.loadcell: health_round (every
                                   reading judged, the dead-motor check), then filter_round

Rules every caller gets: a NaN reading is an ADC that did not answer (judged by nothing, filtered by
nothing: freshness finds it STALE); an infinite one is a RANGE verdict and never reaches the filter;
a non-finite IMU, mocap or FC gyro sample is dropped at the intake (an ESC reply's non-finite
rotor is a lost reply: that rotor holds its last); a verdict acts at once through the fault
manager (flightstack/health/faults.py rotor_action). Each stage is a small function of its own, so a
new law (another inner loop, another estimator) is added as one stage, not spliced into another.

The bundle (`make_frame`, fields FRAME_FIELDS) is one argument for the compiled calls
(flightstack/bundle.py): the typed methods pay one unboxing per call, not twenty. The stages take
its arrays as one named tuple of the same names (`frame_arrays`, FrameArrays), compiled without
reference counting (FRAME_JIT); `outer_stage(f, ...)`, `thrust_tick(f, ...)` and
`loadcell_round(f, ...)` take the bundle, the lockstep reads the tuple once a frame and calls the
`*_on` stages. Its state fields are record arrays of the named layouts (thrust_loop.STATE, outer.OUTER, kalman.CLOCK,
loadcell.DET, thrust_sum.SUM, modes.LAW_STATE and ROTOR: docs/architecture.md, "State layout"); a
layout of one is passed to the stages as its record (f.outer[0]); the parameter arrays keep their
index constants.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba import njit
from numba import types as nbtypes
from numba.experimental import structref

from flightstack.bundle import FRAME_JIT, bundle_maker, bundle_type
from flightstack.control.modes import (
    LAW_STATE,
    ROTOR,
    gyro_take,
    inner_active,
    inner_steps,
    law_outer,
    modes_active,
    modes_fast,
)
from flightstack.control import outer as ol
from flightstack.control.outer import outer_step
from flightstack.estimation.kalman import CLOCK
from flightstack.control import thrust_loop as tl
from flightstack.control.thrust_loop import loadcell_update, thrust_step
from flightstack.health import loadcell as lc
from flightstack.health.faults import rotor_action
from flightstack.control.outer import Q_MOT
from flightstack.health.motor import M_TAU, lag_throttles
from flightstack.health.motor import check_round as check_motors
from flightstack.health.thrust_sum import SUM, check_frame

F8, I8 = np.float64, np.int64
FRAME_FIELDS = (
    ("state", tl.STATE, 1), ("params", F8, 1), ("enabled", F8, 1), ("targets", F8, 1), ("base", F8, 1),
    ("sos", F8, 2), ("zi", F8, 3), ("zr", F8, 3), ("inertial", F8, 1), ("throttle", F8, 1),
    ("outer", ol.OUTER, 1), ("outer_params", F8, 1), ("kf_x", F8, 2), ("kf_P", F8, 3), ("kf_clock", CLOCK, 1),
    ("lc_det", lc.DET, 1), ("lc_q", F8, 1), ("lc_sum", SUM, 1), ("lc_sum_q", F8, 1),
    ("loadcell", F8, 1), ("counts", I8, 1), ("law", LAW_STATE, 1), ("law_q", F8, 1), ("rotor", ROTOR, 1), ("esc", F8, 2),
)  # fmt: skip
FIELD_NAMES = tuple(name for name, _, _ in FRAME_FIELDS)


@structref.register
class FrameType(nbtypes.StructRef):
    """numba type of the frame bundle."""


class Frame(structref.StructRefProxy):
    """The frame bundle seen from Python: a handle that compiled calls take as one argument."""


FRAME_TYPE = bundle_type(FrameType, FRAME_FIELDS)


@njit(cache=True)
def _new_frame(state, params, enabled, targets, base, sos, zi, zr, inertial, throttle, outer, outer_params, kf_x, kf_P,
               kf_clock, lc_det, lc_q, lc_sum, lc_sum_q, loadcell, counts, law, law_q, rotor, esc):  # fmt: skip
    f = structref.new(FRAME_TYPE)
    f.state, f.params, f.enabled, f.targets, f.base = state, params, enabled, targets, base
    f.sos, f.zi, f.zr, f.inertial, f.throttle = sos, zi, zr, inertial, throttle
    f.outer, f.outer_params, f.kf_x, f.kf_P, f.kf_clock = outer, outer_params, kf_x, kf_P, kf_clock
    f.lc_det, f.lc_q, f.lc_sum, f.lc_sum_q, f.loadcell, f.counts = lc_det, lc_q, lc_sum, lc_sum_q, loadcell, counts
    f.law, f.law_q, f.rotor, f.esc = law, law_q, rotor, esc
    return f


make_frame = bundle_maker(FrameType, Frame, FRAME_FIELDS, _new_frame)

# The stages run on the bundle's arrays as one tuple of these names (`frame_arrays`), compiled without
# NRT (FRAME_JIT, as every callee on their path): a field read of the structref, or an array argument
# of a branching callee, costs an atomic reference-count pair, ~600 a frame before; a tuple's arrays in
# NRT-free code cost none (docs/architecture.md "Keeping the compiled path cheap"). The arrays stay
# owned by the bundle (and the controller's FastPath) for every call. The three stages a frame calls
# are inlined by LLVM into their caller (forceinline; their code stays NRT-free): called, each call
# would copy the tuple's 25 arrays (~180 words) as its arguments, ~1 us a frame.
FrameArrays = namedtuple("FrameArrays", FIELD_NAMES)
STAGE_JIT = {**FRAME_JIT, "forceinline": True}


@njit(cache=True)
def frame_arrays(f):
    """The bundle's arrays as a FrameArrays tuple (one reference pair each, once per call)."""
    return FrameArrays(f.state, f.params, f.enabled, f.targets, f.base, f.sos, f.zi, f.zr, f.inertial, f.throttle,
                       f.outer, f.outer_params, f.kf_x, f.kf_P, f.kf_clock, f.lc_det, f.lc_q, f.lc_sum, f.lc_sum_q,
                       f.loadcell, f.counts, f.law, f.law_q, f.rotor, f.esc)  # fmt: skip


# The entry points on the bundle (the typed FlightController API); the lockstep takes frame_arrays
# once a frame and calls the *_on stages itself.
@njit(cache=True)
def outer_stage(f, t_us, dt):
    outer_stage_on(frame_arrays(f), t_us, dt)


@njit(cache=True)
def thrust_tick(f, t_us, dt):
    thrust_tick_on(frame_arrays(f), t_us, dt)


@njit(cache=True)
def loadcell_round(f, t_us, fs):
    loadcell_round_on(frame_arrays(f), t_us, fs)


# -- 100 Hz ------------------------------------------------------------------------------------------
@njit(inline="always", **FRAME_JIT)
def health_frame(f, t_us):
    """The vehicle-level load-cell check (measured thrusts against the IMU), once a frame."""
    i = check_frame(f.lc_sum[0], f.lc_sum_q, f.lc_det, f.params, f.state, f.enabled, f.outer[0], f.outer_params, f.kf_x,
                    t_us)  # fmt: skip
    if i >= 0:
        rotor_action(f.lc_det, f.state, f.enabled, f.outer[0], f.outer_params, i)


@njit(inline="always", **FRAME_JIT)
def control(f, t_us, dt):
    """Set-point -> position -> attitude -> mixer (or the failed-rotor law): thrust targets per rotor."""
    outer_step(f.outer[0], f.outer_params, f.kf_x, f.kf_clock[0], f.targets, f.base, t_us, dt)


@njit(inline="always", **FRAME_JIT)
def law_stage(f):
    """Issue 18's attitude law, its 100 Hz part (flightstack/control/modes.py law_outer), when one is
    chosen or handing back."""
    ls, lq = f.law[0], f.law_q
    if modes_active(lq, ls):
        law_outer(ls, lq, f.outer[0], f.outer_params)


@njit(**STAGE_JIT)
def outer_stage_on(f, t_us, dt):
    health_frame(f, t_us)
    control(f, t_us, dt)
    law_stage(f)


# -- 500 Hz ------------------------------------------------------------------------------------------
@njit(inline="always", **FRAME_JIT)
def health_tick(f, t_us):
    """Freshness of every cell at the thrust-loop rate (a silent ADC is STALE), and every latched
    verdict's action (idempotent: a rotor a verdict dropped stays dropped)."""
    d, q = f.lc_det, f.lc_q
    for i in range(d.shape[0]):
        if lc.stale(q[lc.Q_ENABLE], q[lc.Q_STALE], d[i].fault, d[i].seen, d[i].t_last, t_us):
            lc.latch(d, i, lc.STALE, t_us)
        if d[i].fault != lc.OK:  # the other arrays only then: each field read costs a reference count
            rotor_action(d, f.state, f.enabled, f.outer[0], f.outer_params, i)


@njit(inline="always", **FRAME_JIT)
def law_tick(f, dt):
    """The FC rate loop or INDI on the gyro and ESC samples taken in since the last tick -> mixer ->
    thrust targets (flightstack/control/modes.py modes_fast; with neither a law nor a rotor loop chosen it
    only empties the gyro's sum, so that a law engaging starts from its tick's samples)."""
    ls, lq = f.law[0], f.law_q
    if modes_active(lq, ls):
        modes_fast(ls, lq, f.rotor, f.esc, f.outer[0], f.outer_params, f.targets, f.base, f.throttle, dt)
    else:
        gyro_take(ls)


@njit(inline="always", **FRAME_JIT)
def power_distribution(f, dt):
    """Every rotor's thrust loop (or bypass), or its rotor-speed / power loop: the throttles."""
    st, p, enabled, targets, base, throttle = f.state, f.params, f.enabled, f.targets, f.base, f.throttle
    ls, lq = f.law[0], f.law_q
    if inner_active(lq, ls):
        inner_steps(f.rotor, ls, lq, st, p, enabled, targets, base, throttle, dt)
    else:
        for i in range(throttle.shape[0]):
            throttle[i] = thrust_step(st[i], p, enabled[i], targets[i], base[i], dt)
    f.counts[0] += 1


@njit(**STAGE_JIT)
def thrust_tick_on(f, t_us, dt):
    health_tick(f, t_us)
    law_tick(f, dt)
    power_distribution(f, dt)


# -- 320 Hz ------------------------------------------------------------------------------------------
@njit(inline="always", **FRAME_JIT)
def health_round(f, t_us):
    """Every answered reading of the round judged (the load-cell checks, then the dead-motor check)
    against the throttles through the motor's lag; a verdict acts at once."""
    d, q, p, readings, inertial = f.lc_det, f.lc_q, f.params, f.loadcell, f.inertial
    o, oq = f.outer[0], f.outer_params
    lag_throttles(o, oq[Q_MOT + M_TAU], f.throttle, t_us)
    for i in range(readings.shape[0]):
        if not math.isnan(readings[i]):
            if lc.check_reading(d, i, q, p, t_us, readings[i], inertial[i], o.mot_u[i]) != lc.OK:
                rotor_action(d, f.state, f.enabled, o, oq, i)
    k = check_motors(o, oq, d, p, readings, inertial, f.rotor, q[lc.Q_MOT_HELD_T], t_us)
    if k >= 0:
        rotor_action(d, f.state, f.enabled, o, oq, k)


@njit(inline="always", **FRAME_JIT)
def filter_round(f, fs):
    """Each finite reading, its inertial force added back, through its rotor's Butterworth (a NaN or
    infinite one holds the filter: it would poison its state for good)."""
    readings, inertial = f.loadcell, f.inertial
    for i in range(readings.shape[0]):
        if math.isfinite(readings[i]):
            loadcell_update(f.state[i], f.sos, f.zi[i], f.zr[i], readings[i] + inertial[i], fs)
    f.counts[1] += 1


@njit(**STAGE_JIT)
def loadcell_round_on(f, t_us, fs):
    health_round(f, t_us)
    filter_round(f, fs)
