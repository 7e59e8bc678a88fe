"""Issue 18's selectable parts composed over the controller's arrays: the attitude law (the paper's
PID, the FC cascade, INDI) and the rotor inner loop (bypass, load cell, rotor speed, power).

The laws are the pure functions of fc_cascade.py, indi.py, rotor_speed.py and power_thrust.py; this
module only runs them on the flight stack's arrays at their rates, and is the one place their
layout is documented. The one frame (flightstack/frame.py, which the typed FlightController API and
the lockstep both call) runs
    gyro_intake, esc_intake  per sample, the intake (FlightController.on_gyro / on_esc; the
                lockstep's deliver_fast moves the world rings' visible samples through the same
                functions before every thrust step);
    law_outer   in outer_stage, after the 100 Hz outer step (the paper's PID always runs there: its
                angle error and collective feed the other laws, and its integrator is kept tracking
                the active law's torque, so a switch back to it is bumpless);
    modes_fast  in thrust_tick, before the rotor loops: the samples taken in, then the FC rate loop
                or INDI -> mixer -> per-rotor thrust targets;
    inner_steps in thrust_tick in place of the thrust loops while a rotor-speed or power loop is
                chosen or was the last one used (the handover back).
Handovers are bumpless: a law or loop that takes over seeds its integrator so that its first
output equals the last one applied (INDI is incremental on the measured torque and needs none);
the thrust loop's own rules (thrust_loop.py) then apply when it takes back.

law parameters `lq` (float64, N_LQ), written from the parameter table on every change:
    LQ_LAW 0 paper PID, 1 FC cascade, 2 INDI (ATT_LAW);  LQ_SRC 0 load cell, 1 rotor speed, 2 power
    (TFB_SOURCE: what TFB_ENABLE=1 feeds back);  LQ_QUAD;  LQ_J (3) inertia per axis kg m^2;
    LQ_FC (3 x FC_N: kp, ki, kd, ff, imax, k_ang);  LQ_RMAX rad/s;  LQ_GB (5) the FC gyro low-pass;
    LQ_DA the D-term low-pass's smoothing factor per step;  LQ_IB (5) INDI's filter;  LQ_INDI (3 x 2:
    K_w, K_eta);  LQ_HUB (MAX_ROTORS x 2) hub x, y m;  LQ_SPIN (MAX_ROTORS);  LQ_YAWK m;  LQ_KT;
    LQ_RPM (kp, ki, imax);  LQ_PW (kp, ki, imax, estimate smoothing per sample);  LQ_KQ, LQ_KC, LQ_VHG
    (v_h per rad/s), LQ_LAM, LQ_IR (the identified motor/rotor);  LQ_WDA speed-derivative smoothing;
    LQ_TFB TFB_ENABLE (the rotor-speed and power loops do not read the load cells, so a load-cell
    verdict, which bypasses the load-cell loop, leaves them running);  LQ_RES the identified winding
    resistance;  LQ_WRA the rotor-speed loop's reference model, 1 - exp(-dt / tau_m) (rotor_speed.py)
law state `ls`: one record of LAW_STATE; rotor-loop state `rs`: one ROTOR record per rotor (the fields
    and their units are listed there). The rotor loops' winding current is low-passed (ROTOR imf)
    low-passed alike: lambda i - I_r w' is the rotor's drag torque only if both see the same
    filter (the motor equation is linear in them); a raw current against a filtered w' would feed
    the throttle straight through to the estimate (i jumps with u, w does not); ROTOR u_prev the
    throttle applied at the last step (the next reply's current was made under it), stamp us of
    the rotor's last reply used (a lost one makes the next interval two long)
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from flightstack.bundle import FRAME_JIT, records
from flightstack.control import outer as ol
from flightstack.control import thrust_loop as tl
from flightstack.control.biquad import bq_hold, bq_step
from flightstack.control.fc_cascade import angle_step, rate_step, seed_integrator
from flightstack.control.indi import indi_step, yaw_lead
from flightstack.control.mixer import quad_x, rig
from flightstack.control.power_thrust import aero_power, thrust_from_power, winding_current
from flightstack.control.rotor_speed import pi_step, reference_step, speed_target

MAX_ROTORS = 4
FC_N = 6
LQ_LAW, LQ_SRC, LQ_QUAD, LQ_J = 0, 1, 2, 3
LQ_FC = 6
LQ_RMAX = LQ_FC + 3 * FC_N
LQ_GB = LQ_RMAX + 1
LQ_DA = LQ_GB + 5
LQ_IB = LQ_DA + 1
LQ_INDI = LQ_IB + 5
LQ_HUB = LQ_INDI + 6
LQ_SPIN = LQ_HUB + 2 * MAX_ROTORS
LQ_YAWK = LQ_SPIN + MAX_ROTORS
LQ_KT = LQ_YAWK + 1
LQ_RPM = LQ_KT + 1
LQ_PW = LQ_RPM + 3
LQ_KQ = LQ_PW + 4
LQ_KC, LQ_VHG, LQ_LAM, LQ_IR, LQ_WDA, LQ_TFB = LQ_KQ + 1, LQ_KQ + 2, LQ_KQ + 3, LQ_KQ + 4, LQ_KQ + 5, LQ_KQ + 6
LQ_RES = LQ_TFB + 1  # the identified winding resistance (the power estimate's current over a reply interval)
LQ_WRA = LQ_RES + 1  # the rotor-speed loop's reference model: the motor lag's smoothing factor per step
N_LQ = LQ_WRA + 1

F8 = np.float64
LAW_STATE = np.dtype(
    [
        ("law_prev", F8),  # law of the last fast step
        ("gstamp", F8),  # us, the last gyro sample read (0: wait for a new one)
        ("estamp", F8),  # us, the last ESC reply read
        ("inner_prev", F8),  # 1 while a rotor-speed or power loop ran last
        ("on", F8),  # 1 once the filters started
        ("gyro_z", F8, 6),  # FC gyro low-pass state (3 axes x 2, biquad.py)
        ("gyro_f", F8, 3),  # its output, rad/s
        ("gyro_f_prev", F8, 3),  # last step's
        ("d_term", F8, 3),  # D-term, rad/s^2
        ("rate_i", F8, 3),  # rate integrators, N m
        ("rate_sp", F8, 3),  # rate set-points, rad/s
        ("torque", F8, 3),  # last torque, N m
        ("err", F8, 3),  # angle errors, rad
        ("coll", F8),  # collective, N
        ("hold", F8, 3),  # mixer saturation per axis
        ("indi_z", F8, 6),  # INDI's gyro filter state
        ("indi_f", F8, 3),  # its output, rad/s
        ("indi_f_prev", F8, 3),  # last step's
        ("tau_z", F8, 6),  # INDI's torque filter state
        ("tau_f", F8, 3),  # its output, N m
        ("gyro_mean", F8, 3),  # latest gyro mean, rad/s
        ("gyro_sum", F8, 3),  # the intake's gyro sum since the last step
        ("gyro_n", F8),  # its count
        ("gyro_new", F8),  # us, the newest sample's stamp
        ("esc_pend", F8),  # us, the stamp of the ESC reply the intake holds in the frame's `esc` (n_rotors x 3)
    ],
    align=True,
)
ROTOR = np.dtype(
    [
        ("mode", F8),  # inner mode last used (0 bypass, 1 load cell, 2 rotor speed, 3 power)
        ("u", F8),  # its output
        ("integ", F8),  # integrator
        ("w", F8),  # speed rad/s, as last read
        ("iesc", F8),  # A, as last read
        ("vesc", F8),  # V, as last read
        ("wdot", F8),  # rad/s^2, of wf
        ("t_est", F8),  # power-based thrust estimate N (low-passed)
        ("wseen", F8),  # 1 once read
        ("wf", F8),  # the speed low-passed (the packed period's 0.3 % steps, differentiated raw, would be
        #              ~1000 rad/s^2 of noise: I_r w' w as large as the rotor's power)
        ("imf", F8),  # the winding current low-passed alike (see the module docstring)
        ("u_prev", F8),  # the throttle applied at the last step (the next reply's current was made under it)
        ("stamp", F8),  # us, this rotor's last reply used (a lost one makes the next interval two long)
        ("wref", F8),  # rad/s, the rotor-speed loop's reference: the speed target through the motor lag
    ],
    align=True,
)


def new_law_state() -> np.ndarray:
    return records(1, LAW_STATE)


def new_rotors(n_rotors: int) -> np.ndarray:
    return records(n_rotors, ROTOR)

_ESC_CH = 3  # per rotor in an ESC reply: speed, current, voltage


@njit(**FRAME_JIT)
def _clip(x, lo, hi):
    return lo if x < lo else (hi if x > hi else x)


@njit(**FRAME_JIT)
def law_outer(ls, lq, o, oq):
    """After the 100 Hz outer step: angle errors and collective for the fast laws, the FC angle loop,
    and the paper PID's integrator tracking the active law (its torque reported in o.torque[0])."""
    law = lq[LQ_LAW]
    for k in range(3):
        err = o.att_err[k]
        ls.err[k] = err
        ls.rate_sp[k] = angle_step(err, lq[LQ_FC + FC_N * k + 5], lq[LQ_RMAX])
    ls.coll = o.coll
    if law > 0.5 and ls.law_prev > 0.5:
        for k in range(3):
            imax = oq[ol.Q_ATT + 4 * k + 3]
            without_i = o.torque[k] - o.att_i[k]
            o.att_i[k] = _clip(ls.torque[k] - without_i, -imax, imax)
            o.torque[k] = ls.torque[k]


@njit(**FRAME_JIT)
def gyro_intake(law, t_us, p, q, r):
    """One FC gyro sample (rad/s FRD) into the sum the next thrust step averages (the loop's
    decimation of the 1 kHz part); a non-finite one, or one not newer than the last, is dropped."""
    ls = law[0]
    if t_us <= ls.gyro_new or not (math.isfinite(p) and math.isfinite(q) and math.isfinite(r)):
        return
    ls.gyro_sum[0] += p
    ls.gyro_sum[1] += q
    ls.gyro_sum[2] += r
    ls.gyro_n += 1.0
    ls.gyro_new = t_us


@njit(**FRAME_JIT)
def esc_intake(law, esc, t_us, values):
    """One ESC reply round (values: per rotor speed rad/s, current A, voltage V) held in esc for the
    next thrust step, which reads the newest only; one not newer than the held one is dropped."""
    ls = law[0]
    if t_us <= ls.esc_pend:
        return
    ls.esc_pend = t_us
    for i in range(esc.shape[0]):
        for c in range(_ESC_CH):
            esc[i, c] = values[_ESC_CH * i + c]


@njit(**FRAME_JIT)
def intake_restart(ls, rs):
    """The FC gyro and ESC intake starting afresh (their sensors were stopped while no law read
    them, sitl/world.py set_fast_sensors): the attitude law waits for a new gyro sample (gstamp 0)
    and a rotor loop for its rotor's new reply (wseen 0, its filters restart there) instead of
    flying on the last ones from before the stop."""
    ls.gstamp = 0.0
    ls.gyro_n = 0.0
    for k in range(3):
        ls.gyro_sum[k] = 0.0
    for i in range(rs.shape[0]):
        rs[i].wseen = 0.0


@njit(**FRAME_JIT)
def gyro_take(ls):
    """The mean of the gyro samples taken in since the last step into gyro_mean; False if none."""
    m = ls.gyro_n
    if m < 0.5:
        return False
    for k in range(3):
        ls.gyro_mean[k] = ls.gyro_sum[k] / m
        ls.gyro_sum[k] = 0.0
    ls.gyro_n = 0.0
    ls.gstamp = ls.gyro_new
    return True


@njit(**FRAME_JIT)
def _esc_in(ls, lq, rs, esc, throttle):
    """The newest ESC reply held (if not read yet): per rotor speed, current, voltage (a lost reply,
    any value non-finite, holds the last), the speed's derivative and the power-based thrust estimate."""
    stamp = ls.esc_pend
    if stamp <= ls.estamp:
        _throttle_seen(rs, throttle)
        return
    ls.estamp = stamp
    for i in range(rs.shape[0]):
        w, cur, volt = esc[i, 0], esc[i, 1], esc[i, 2]
        if not (math.isfinite(w) and math.isfinite(cur) and math.isfinite(volt)):
            continue
        r = rs[i]
        seen = r.wseen > 0.5
        dt = (stamp - r.stamp) * 1e-6 if seen else 0.0  # this rotor's: a lost reply spans two
        r.stamp = stamp
        if not seen:
            r.wf = w
        wf = r.wf + lq[LQ_WDA] * (w - r.wf)
        r.wdot = (wf - r.wf) / dt if dt > 0.0 else 0.0
        r.wf = wf
        r.w, r.iesc, r.vesc = w, cur, volt
        u_s = r.u_prev if seen else throttle[i]
        i_m = winding_current(r.iesc, u_s, volt, w, lq[LQ_LAM], lq[LQ_RES])
        r.imf = r.imf + lq[LQ_WDA] * (i_m - r.imf) if seen else i_m
        w_mid = wf - 0.5 * r.wdot * dt  # the interval's middle, where the torque is
        p_a = aero_power(w_mid, r.imf, r.wdot, lq[LQ_LAM], lq[LQ_IR], lq[LQ_RES], dt)
        t_hat = thrust_from_power(w_mid, p_a, lq[LQ_KT], lq[LQ_KQ], lq[LQ_KC], lq[LQ_VHG])
        if r.wseen < 0.5:
            r.t_est = t_hat
        r.t_est += lq[LQ_PW + 3] * (t_hat - r.t_est)
        r.wseen = 1.0
    _throttle_seen(rs, throttle)


@njit(**FRAME_JIT)
def _throttle_seen(rs, throttle):
    """The throttle applied now, for the next step: the reply read then describes the motor under it
    (the reply to a frame reports the current before that frame's throttle took effect)."""
    for i in range(rs.shape[0]):
        rs[i].u_prev = throttle[i]


@njit(**FRAME_JIT)
def _start_filters(ls, lq, rs, base):
    """Start the gyro and torque filters at the present values (no transient at a switch)."""
    tau = _rotor_torque(lq, rs, base)
    for k in range(3):
        g = ls.gyro_mean[k]
        bq_hold(lq, np.int64(LQ_GB), ls.gyro_z, 2 * k, g)
        bq_hold(lq, np.int64(LQ_IB), ls.indi_z, 2 * k, g)
        bq_hold(lq, np.int64(LQ_IB), ls.tau_z, 2 * k, tau[k])
        ls.gyro_f[k] = ls.gyro_f_prev[k] = ls.indi_f[k] = ls.indi_f_prev[k] = g
        ls.tau_f[k] = tau[k]
        ls.d_term[k] = 0.0
        ls.hold[k] = 0.0
    ls.on = 1.0


@njit(**FRAME_JIT)
def _rotor_torque(lq, rs, base):
    """Body torque (N m) the rotors make at their measured speeds (kT w^2) about the mixer's base
    thrust, through its geometry: the torque the mixer was asked for, as made (a rig's base thrust
    moment is the bias weight's, not the law's)."""
    tr = tp = ty = 0.0
    for i in range(rs.shape[0]):
        t = lq[LQ_KT] * rs[i].w * rs[i].w - base[i]
        tr -= lq[LQ_HUB + 2 * i + 1] * t
        tp += lq[LQ_HUB + 2 * i] * t
        ty += lq[LQ_YAWK] * lq[LQ_SPIN + i] * t
    return (tr, tp, ty)


@njit(**FRAME_JIT)
def _yaw_lead(lq, rs):
    """INDI's yaw control effectiveness over the mixer's kQ / kT at the rotors' measured mean speed
    (indi.yaw_lead; an unmeasured rotor counts as 1 rad/s: the increment then all but vanishes)."""
    w = 0.0
    for i in range(rs.shape[0]):
        w += rs[i].w
    return yaw_lead(max(w / rs.shape[0], 1.0), lq[LQ_LAM], lq[LQ_KQ], lq[LQ_RES])


@njit(**FRAME_JIT)
def _axis_step(ls, lq, rs, o, k, law, fresh, engage, tau_mk, dt):
    """Axis k (an int64: one specialisation for the three) of modes_fast's step: the gyro and torque
    filters, the D term and the FC rate loop (law 1) or INDI (law 2); the axis's torque, N m. Called,
    not inlined at numba's IR level: numba typed and lowered an inlined body anew at each of its three
    call sites (~1 s of a cold compile); LLVM may inline the call still."""
    if fresh:
        ls.gyro_f[k] = bq_step(lq, np.int64(LQ_GB), ls.gyro_z, 2 * k, ls.gyro_mean[k])
        ls.indi_f[k] = bq_step(lq, np.int64(LQ_IB), ls.indi_z, 2 * k, ls.gyro_mean[k])
    ls.tau_f[k] = bq_step(lq, np.int64(LQ_IB), ls.tau_z, 2 * k, tau_mk)
    d = (ls.gyro_f[k] - ls.gyro_f_prev[k]) / dt
    ls.d_term[k] += lq[LQ_DA] * (d - ls.d_term[k])
    alpha = (ls.indi_f[k] - ls.indi_f_prev[k]) / dt
    ls.gyro_f_prev[k] = ls.gyro_f[k]
    ls.indi_f_prev[k] = ls.indi_f[k]
    g = LQ_FC + FC_N * k
    prev = ls.torque[k] if ls.law_prev > 0.5 else o.torque[k]
    if law < 1.5:
        if engage:
            ls.rate_i[k] = seed_integrator(prev, ls.rate_sp[k], ls.gyro_f[k], ls.d_term[k], lq[g], lq[g + 2],
                                           lq[g + 3], lq[g + 4])
        out, ls.rate_i[k] = rate_step(ls.rate_sp[k], ls.gyro_f[k], ls.d_term[k], ls.rate_i[k], lq[g], lq[g + 1],
                                      lq[g + 2], lq[g + 3], lq[g + 4], dt, ls.hold[k] > 0.5)
        return out
    inertia = lq[LQ_J + k] if k < 2 else lq[LQ_J + k] / _yaw_lead(lq, rs)
    return indi_step(ls.err[k], ls.indi_f[k], alpha, ls.tau_f[k], inertia, lq[LQ_INDI + 2 * k],
                     lq[LQ_INDI + 2 * k + 1])


@njit(**FRAME_JIT)
def modes_fast(ls, lq, rs, esc, o, oq, targets, base, throttle, dt):
    """One thrust-loop step of the chosen law (module docstring): the samples taken in since the
    last step (gyro_intake, esc_intake), then the FC rate loop or INDI -> mixer -> per-rotor thrust
    targets and base thrusts (N)."""
    fresh = gyro_take(ls)
    law = lq[LQ_LAW]
    if law > 1.5 or lq[LQ_SRC] > 0.5:
        _esc_in(ls, lq, rs, esc, throttle)
    if law < 0.5:
        ls.law_prev = 0.0
        return
    failed = o.failed > 0.5 and oq[ol.Q_QUAD] > 0.5 and oq[ol.Q_FR_ON] > 0.5
    if o.armed < 0.5 or o.imu < 0.5 or failed or ls.gstamp <= 0.0:
        ls.law_prev = 0.0  # the outer step's targets stand (zeros disarmed, the failed-rotor law)
        ls.on = 0.0
        for k in range(3):
            ls.rate_i[k] = 0.0
        return
    engage = ls.law_prev != law
    if ls.on < 0.5:
        _start_filters(ls, lq, rs, base)
    tau_m = _rotor_torque(lq, rs, base)
    # per axis in order, as a tuple (no list on the compiled path: the frame's stages compile without NRT)
    torque = (_axis_step(ls, lq, rs, o, np.int64(0), law, fresh, engage, tau_m[0], dt),
              _axis_step(ls, lq, rs, o, np.int64(1), law, fresh, engage, tau_m[1], dt),
              _axis_step(ls, lq, rs, o, np.int64(2), law, fresh, engage, tau_m[2], dt))  # fmt: skip
    if lq[LQ_QUAD] > 0.5:
        mix = quad_x(torque, ls.coll, oq[ol.Q_MIX], oq[ol.Q_MIX + 1], oq[ol.Q_MIX + 2], oq[ol.Q_MIX + 3], targets)
    else:
        n = targets.shape[0]
        mix = rig(torque[1], ls.coll, oq[ol.Q_RIG_X : ol.Q_RIG_X + n], oq[ol.Q_MIX + 2], oq[ol.Q_MIX + 3], targets)
    for i in range(base.shape[0]):
        base[i] = mix.base
    for k in range(3):
        ls.torque[k] = torque[k]
        ls.hold[k] = 1.0 if mix.hold[k] else 0.0
    ls.law_prev = law


@njit(**FRAME_JIT)
def modes_active(lq, ls):
    """Whether any of this module's stages has work: a law or loop chosen, or one handing back."""
    return lq[LQ_LAW] > 0.5 or ls.law_prev > 0.5 or lq[LQ_SRC] > 0.5 or ls.inner_prev > 0.5


@njit(**FRAME_JIT)
def inner_active(lq, ls):
    return lq[LQ_SRC] > 0.5 or ls.inner_prev > 0.5


@njit(**FRAME_JIT)
def inner_steps(rs, ls, lq, st, p, enabled, targets, base, throttle, dt):
    """Every rotor's inner loop for one step (module docstring): writes throttle (0..1)."""
    src = lq[LQ_SRC]
    any_own = False
    for i in range(throttle.shape[0]):
        if src > 0.5 and lq[LQ_TFB] < 0.5:
            mode = 0.0
        elif src > 0.5 and rs[i].wseen > 0.5:
            mode = 1.0 + src
        else:  # the load-cell loop, also while a chosen rotor loop waits for its rotor's first reply:
            mode = 1.0 if enabled[i] > 0.5 else 0.0  # the handover then seeds it on a measured error
        prev = rs[i].mode
        if mode < 1.5:
            if prev > 1.5:  # handing back: the thrust loop's own handover from the last output
                st[i].out = rs[i].u
                st[i].mode = 1.0 if mode < 0.5 else 0.0
            u = tl.thrust_step(st[i], p, enabled[i], targets[i], base[i], dt)
        else:
            any_own = True
            u_prev = rs[i].u if prev > 1.5 else st[i].out
            tl.thrust_step(st[i], p, 0.0, targets[i], base[i], dt)  # its target bookkeeping; output unused
            if p[tl.P_ARMED] < 0.5:
                u = 0.0
                rs[i].integ = 0.0
            else:
                j = LQ_RPM if mode < 2.5 else LQ_PW
                if mode < 2.5:
                    if prev != mode:
                        rs[i].wref = rs[i].w
                    rs[i].wref = reference_step(rs[i].wref, speed_target(targets[i], lq[LQ_KT]), lq[LQ_WRA])
                    e = rs[i].wref - rs[i].w
                else:
                    e = st[i].target - rs[i].t_est
                ff = tl.feed_forward(targets[i], p)
                if prev != mode:
                    rs[i].integ = _clip(u_prev - (ff + lq[j] * e), -lq[j + 2], lq[j + 2])
                u, rs[i].integ = pi_step(e, ff, rs[i].integ, lq[j], lq[j + 1], lq[j + 2], p[tl.P_OMIN], p[tl.P_OMAX], dt)
        rs[i].mode = mode
        rs[i].u = u
        throttle[i] = u
    ls.inner_prev = 1.0 if any_own else 0.0
