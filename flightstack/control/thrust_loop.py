"""Per-rotor thrust loop (500 Hz) on the filtered load-cell thrust, and its bypass.

Closed loop (TFB on), per rotor:
    e = Rf - Tf,   u = ff(T*) + Kp e + I + Kd de/dt,   I += Ki e dt
with Tf the Butterworth-filtered load-cell thrust (updated at the 320 Hz ADC rate and held in
between, so the motor command is over-sampled as in the paper), ff the static thrust map
(thrust_map.py), and Rf the thrust target passed through the same Butterworth filter at the same
instants. Two degrees of freedom: the feed-forward carries every commanded change at once, and the
feedback compares like with like (target and measurement equally filtered), so it acts only on the
thrust the rotor fails to make (inflow, VRS, ground effect, lost efficiency), not against the
filter's own lag on commanded changes; and no unfiltered signal reaches the D term, so a set-point
step gives no derivative kick. The integrator is clamped to +/-IMAX and frozen while the output
saturates in the error's direction; the reference filter is fed the target limited to the thrust
the output limits allow (through the static map).

Bypass (TFB off, the paper's "classic RPM controller"): a linear gain stage around the operating
thrust T0 (the base thrust the outer loop commands per rotor, floored at OP_MIN):
    u = ff(T0) + G (T* - T0),     G = d ff / dT at T0.
Why G: in calm air the closed loop settles where Tf = T*, i.e. its integrator and P/D terms go to
zero and u = ff(T*); its steady-state gain from thrust target to throttle at T0 is therefore
ff'(T0) = G, and from thrust target to thrust it is 1. The bypass has the same throttle gain G, so the
outer loops see the same gain (1 N per N at T0) in either mode; only the feedback differs.

Switching without a bump, per rotor, at any tick:
- closed -> bypass: the last closed-loop output minus the bypass output is kept as an offset that
  decays with the time constant TFB_XFADE (exact continuity at the switch, pure bypass after);
- bypass -> closed: the integrator is seeded so the first closed-loop output equals the last
  bypass output (exact unless the seed exceeds IMAX).
Disarmed: throttle 0, integrator and offset cleared.

Everything is compiled scalar code over one rotor's state record (STATE; the compiled frame passes
st[i]) and the shared parameter array.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from flightstack.bundle import FRAME_JIT, records
from flightstack.control.butterworth import sos_step
from flightstack.control.thrust_map import throttle_for_thrust, throttle_slope, thrust_for_throttle

F8 = np.float64

# one rotor's state: a record of STATE (the controller holds an array of them, new_state; Python, the
# logs and the tests read the same fields by name); compiled code takes one rotor's record, st[i], a
# pointer into the array (no reference count, unlike a row view of a 2-D array)
STATE = np.dtype(
    [
        ("integ", F8),  # integrator, throttle units
        ("meas", F8),  # filtered load-cell thrust, N
        ("rate", F8),  # its rate of change between ADC samples, N/s
        ("mode", F8),  # mode used at the last step: 1 thrust feedback, 0 bypass
        ("offs", F8),  # bypass handover offset, throttle units
        ("out", F8),  # last throttle output
        ("target", F8),  # last thrust target within what the output limits allow, N (the reference filter's input)
        ("ref", F8),  # the target through the load-cell filter, N
        ("ref_rate", F8),  # its rate of change between ADC samples, N/s
    ],
    align=True,
)

# the shared parameter array
P_KP = 0  # 1/N
P_KI = 1  # 1/(N s)
P_KD = 2  # s/N
P_IMAX = 3  # throttle
P_OMIN = 4  # throttle
P_OMAX = 5  # throttle
P_KT = 6  # N/(rad/s)^2
P_KQ = 7  # N m/(rad/s)^2
P_LAM = 8  # V s/rad
P_RES = 9  # ohm
P_VBUS = 10  # V, latest bus voltage (power monitor) or the nominal one
P_XFADE = 11  # s, handover time constant
P_OPMIN = 12  # N, floor of the bypass operating thrust
P_ARMED = 13  # 1 armed, 0 disarmed
N_PARAM = 14


def new_state(n_rotors: int) -> np.ndarray:
    """The rotors' states (flightstack/bundle.py records)."""
    st = records(n_rotors, STATE)
    st["mode"] = 1.0
    return st


@njit(**FRAME_JIT)
def _clip(x, lo, hi):
    """x within [lo, hi]; a NaN gives lo (every comparison with NaN is false: a plain clip passes it)."""
    return hi if x > hi else (x if x >= lo else lo)


@njit(**FRAME_JIT)
def bypass_gain(base, p):
    """G of the bypass, 1/N: the closed loop's steady-state throttle gain at the operating thrust."""
    t0 = max(base, p[P_OPMIN])
    return throttle_slope(t0, p[P_KT], p[P_KQ], p[P_LAM], p[P_RES], p[P_VBUS])


@njit(**FRAME_JIT)
def feed_forward(thrust, p):
    return throttle_for_thrust(thrust, p[P_KT], p[P_KQ], p[P_LAM], p[P_RES], p[P_VBUS])


@njit(**FRAME_JIT)
def _thrust_at(throttle, p):
    return thrust_for_throttle(throttle, p[P_KT], p[P_KQ], p[P_LAM], p[P_RES], p[P_VBUS])


@njit(**FRAME_JIT)
def loadcell_update(s, sos, zi, zr, thrust, fs):
    """One rotor's new load-cell sample (N) through the Butterworth filter (state zi), and its
    current target through the twin (state zr); holds both outputs and their rates in its state s
    (a STATE record, st[i])."""
    y = sos_step(sos, zi, thrust)
    s.rate = (y - s.meas) * fs
    s.meas = y
    r = sos_step(sos, zr, s.target)
    s.ref_rate = (r - s.ref) * fs
    s.ref = r
    return y


@njit(**FRAME_JIT)
def thrust_step(s, p, enabled, target, base, dt):
    """One thrust-loop period for one rotor: returns the throttle (0..1) and updates its state s
    (a STATE record, st[i]).

    enabled: 1.0 thrust feedback, 0.0 bypass; target: thrust target N; base: the per-rotor
    operating (base) thrust N of the outer loop, used by the bypass."""
    ff = feed_forward(target, p)
    omin = p[P_OMIN]
    omax = p[P_OMAX]
    # the reference model follows what the rotor can make within the output limits, so a target
    # beyond them neither winds up the error nor leaves a tail when it comes back
    reachable = _clip(ff, omin, omax)
    s.target = target if reachable == ff else _thrust_at(reachable, p)
    if p[P_ARMED] < 0.5:
        s.integ = 0.0
        s.offs = 0.0
        s.out = 0.0
        s.mode = enabled
        return 0.0
    if enabled > 0.5:
        e = s.ref - s.meas
        pd = ff + p[P_KP] * e + p[P_KD] * (s.ref_rate - s.rate)
        imax = p[P_IMAX]
        if s.mode < 0.5:
            s.integ = _clip(s.out - pd, -imax, imax)
        raw = pd + s.integ
        u = _clip(raw, omin, omax)
        if not ((raw >= omax and e > 0.0) or (raw <= omin and e < 0.0)):
            s.integ = _clip(s.integ + p[P_KI] * e * dt, -imax, imax)
        s.offs = 0.0
        s.mode = 1.0
    else:
        t0 = max(base, p[P_OPMIN])
        lin = feed_forward(t0, p) + bypass_gain(base, p) * (target - t0)
        if s.mode > 0.5:
            s.offs = s.out - lin
        else:
            s.offs *= math.exp(-dt / p[P_XFADE])
        u = _clip(lin + s.offs, omin, omax)
        s.integ = 0.0
        s.mode = 0.0
    s.out = u
    return u
