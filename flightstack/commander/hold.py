"""The commander's step while it holds a position, compiled, for a runner that flies frames the
supervisor need not see (sitl/quiet.py).

Disarmed, the step only keeps the time (IDLE); a rig armed in STABILIZE levels at ATT_THR_DEF
every frame (LEVEL). Holding a goal (GUIDED without a velocity or take-off, LOITER / ALT_HOLD without sticks, POSHOLD,
BRAKE; the quad in flight, the mocap fresh, no failsafe, fence or fault to act on), `Commander.step`
does the same few things every frame: the carrot goes round its cycle of one or two carrots
(`Commander._shaped`'s memo), the set-point's lead (trajectory.lead) steps on it, the trim and the
lift mass average in the frame's estimate and load-cell thrust, and the set-point goes to the
controller. `hold_plan` says whether the next step is such a frame and puts that state in an array;
`hold_frame` is that step in compiled code, with the same operations in the same order (results
equal to the bit: tests/sitl/test_quiet.py flies the same frames both ways), or False where the step
would do anything else (the mocap no longer fresh, or stale); `hold_commit` writes the state of the
frames flown back into the commander.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from flightstack.commander.commander import ON_GROUND_ALT_M, TRIM_TAU_S
from flightstack.commander.modes import RIG_VEHICLES, Mode
from flightstack.commander.trajectory import Lead
from flightstack.scheduler import FRAME_US
from flightstack.types import PositionSetpoint

HOLD_MODES = frozenset({Mode.GUIDED, Mode.LOITER, Mode.ALT_HOLD, Mode.POSHOLD, Mode.BRAKE})
IDLE, LEVEL, POSITION = 0, 1, 2  # disarmed; a rig armed in STABILIZE (level at ATT_THR_DEF); holding a position
# the hold array h (float64)
H_KIND, H_FUSED, H_LOST_US, H_STALE_US, H_A, H_DT = 0, 1, 2, 3, 4, 5  # newest fused mocap exposure (us); limits; gains
H_TRIM, H_MASS, H_DELTA, H_INT, H_KP, H_KI, H_YAW = 6, 8, 9, 12, 15, 18, 21
H_NCYC, H_PHASE, H_CYC = 22, 23, 24  # carrots in the cycle, the one flown last, then 9 numbers per carrot
H_SP = H_CYC + 18  # out: the last set-point's position
H_HAS_SP = H_SP + 3  # 1: the commander has a set-point (POSITION's, or one IDLE and LEVEL leave as it is)
H_LANDED, H_HOME_Z, H_THRUST = H_SP + 4, H_SP + 5, H_SP + 6  # LEVEL: landed, home's z, ATT_THR_DEF
H_LEN = H_SP + 7


def hold_plan(cmd, t_us: int) -> tuple[np.ndarray, tuple] | None:
    """(h, the cycle's carrots) if the commander's step at t_us holds (module doc), else None."""
    fc, fs, health = cmd.fc, cmd.failsafes, cmd.health
    if cmd._sticks is not None:
        return None
    armed = fc.armed
    level = armed and cmd.vehicle in RIG_VEHICLES and cmd.mode is Mode.STABILIZE  # never in flight: no failsafes
    if armed and not level and (cmd.vehicle != "quad" or cmd.mode not in HOLD_MODES or cmd.taking_off or cmd.landed
                                or cmd._blind or cmd._velocity is not None or fs.mocap_lost or fs.gcs_lost
                                or fs.last_mocap_us is None):  # the checks that fail most first: take-off, landing
        return None
    h = np.zeros(H_LEN)
    if cmd.setpoint is not None:
        h[H_SP : H_SP + 3], h[H_HAS_SP] = cmd.setpoint.position, 1.0
    if not armed:  # the step only keeps the time
        h[H_KIND] = IDLE
        return h, ()
    if not cmd._t_us or t_us - cmd._t_us != FRAME_US or health.fence_on:
        return None
    if (health.battery.low and not health.battery_low_handled) or list(fc.loadcell_codes()) != health.lc_faults:
        return None
    if fc.failed_motor != cmd._failed_motor:
        return None
    if level:
        thrust = float(cmd.params["ATT_THR_DEF"])
        if thrust < 0.0:
            return None
        h[H_KIND], h[H_YAW], h[H_THRUST] = LEVEL, cmd._yaw, thrust
        h[H_LANDED], h[H_HOME_Z] = cmd.landed, cmd.home[2]
        return h, ()
    lim, dt = cmd._limits_now, max(0.0, (t_us - cmd._t_us) * 1e-6)
    goal, lim_memo, dt_memo = cmd._memo_of
    limits_of = (False, cmd._speed_xy, cmd._speed_up, cmd._speed_dn)  # Commander._limits, not landing
    if (cmd._gains is None or cmd._carrot is None or cmd._limits_of != limits_of or goal is not cmd._goal
            or lim_memo is not lim or dt != dt_memo):
        return None
    cycle = _cycle(cmd._memo, cmd._carrot)
    if cycle is None:
        return None
    p = cmd._p
    h[H_KIND], h[H_HAS_SP] = POSITION, 1.0
    h[H_FUSED], h[H_LOST_US], h[H_STALE_US] = fs.last_mocap_us, p["FS_EKF_TIMEOUT"] * 1e6, p["EST_DR_TIME"] * 1e6
    h[H_A], h[H_DT] = min(1.0, dt / TRIM_TAU_S), dt
    h[H_TRIM : H_TRIM + 2], h[H_MASS] = cmd._trim, cmd._mass
    h[H_DELTA : H_DELTA + 3], h[H_INT : H_INT + 3] = cmd._lead.delta, cmd._lead.integral
    h[H_KP : H_KP + 3], h[H_KI : H_KI + 3] = cmd._gains
    h[H_YAW], h[H_NCYC] = cmd._yaw, len(cycle)
    for i, c in enumerate(cycle):
        h[H_CYC + 9 * i : H_CYC + 9 * i + 9] = c.position + c.velocity + c.accel
    return h, cycle


def _cycle(memo, c) -> tuple | None:
    """The carrots `Commander._shaped` gives from c on, as (c, next) or (c,), if its memo closes on c."""
    nxt = next((out for was, out in memo if was is c), None)
    if nxt is None:
        return None
    if nxt is c:
        return (c,)
    back = next((out for was, out in memo if was is nxt), None)
    return (c, nxt) if back is c else None


def hold_commit(cmd, h: np.ndarray, cycle: tuple, t_us: int) -> None:
    """The state after the held frames, the last of them at t_us, into the commander (as its steps leave it)."""
    v = h.tolist()
    cmd._t_us = t_us
    if v[H_KIND] == IDLE:
        return
    health = cmd.health  # VehicleHealth.step with the fence off, nothing found
    health.avoiding = False
    health.breached, health.floor_on, health._backup, health.fence_recovery = 0, False, {}, None
    if v[H_KIND] == LEVEL:
        return
    cmd._trim, cmd._mass = (v[H_TRIM], v[H_TRIM + 1]), v[H_MASS]
    cmd._lead = Lead(tuple(v[H_DELTA : H_DELTA + 3]), tuple(v[H_INT : H_INT + 3]))
    cmd._carrot = cycle[int(v[H_PHASE])]
    cmd.setpoint = PositionSetpoint(t_us, tuple(v[H_SP : H_SP + 3]), cmd._carrot.velocity, cmd._yaw)
    cmd._ground_since = None  # _detect_landing, not landing


@njit(cache=True)
def hold_frame(h, f, t_us):
    """Commander.step at t_us while it holds (module doc) on the frame bundle f: False (nothing
    done) if the step would do more than hold."""
    kind = h[H_KIND]
    if kind == IDLE:
        return True
    o = f.outer[0]
    if kind == LEVEL:
        if h[H_LANDED] > 0.5 and h[H_HOME_Z] - f.kf_x[2, 0] > 2 * ON_GROUND_ALT_M:
            return False  # it climbed away: the step clears `landed`
        o.asp[0], o.asp[1], o.asp[2], o.asp[3] = 0.0, 0.0, h[H_YAW], h[H_THRUST]
        o.att_sp = 1.0
        return True
    age = t_us - h[H_FUSED]
    if age > h[H_LOST_US] or age > h[H_STALE_US]:  # the EKF failsafe's loss, or the dead-reckoning limit
        return False
    a = h[H_A]
    roll, pitch = (o.att[0], o.att[1]) if o.imu >= 0.5 else (0.0, 0.0)
    h[H_TRIM] = h[H_TRIM] + a * (roll - h[H_TRIM])
    h[H_TRIM + 1] = h[H_TRIM + 1] + a * (pitch - h[H_TRIM + 1])
    total = 0.0  # FlightController.thrust_sum
    for i in range(f.enabled.shape[0]):
        total += f.state[i].meas if f.enabled[i] == 1.0 else f.targets[i]
    x, y, z = o.acc[0], o.acc[1], o.acc[2]
    sf = math.sqrt(x * x + y * y + z * z)
    m = total / sf if sf > 1.0 else 0.0  # descent.lift_mass
    if m > 0.0:
        h[H_MASS] += a * (m - h[H_MASS])
    phase = (np.int64(h[H_PHASE]) + 1) % np.int64(h[H_NCYC])
    h[H_PHASE] = phase
    c = H_CYC + 9 * phase
    dt = h[H_DT]
    for i in range(3):  # trajectory.lead, then the set-point
        s, kp = h[H_INT + i], h[H_KP + i]
        d = (h[c + 6 + i] - h[H_KI + i] * s) / kp if kp > 0.0 else 0.0
        h[H_DELTA + i], h[H_INT + i] = d, s + d * dt
        h[H_SP + i] = h[c + i] + d
        o.sp_pos[i] = h[H_SP + i]
        o.sp_vel[i] = h[c + 3 + i]
    o.sp_yaw = h[H_YAW]
    o.pos_sp = 1.0
    return True
