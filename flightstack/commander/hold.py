"""The commander's step while it holds a position, compiled, for a runner that flies frames the
supervisor need not see (sitl/quiet.py).

Disarmed, the step only keeps the time (IDLE); a rig armed in STABILIZE levels at ATT_THR_DEF
every frame (LEVEL). Holding a goal (GUIDED without a velocity or take-off, LOITER / ALT_HOLD without sticks, POSHOLD,
BRAKE; the quad in flight, the mocap fresh, no failsafe, fence or fault to act on; LAND, also on
the ground between its touchdown and the disarm CMD_DISARM_DLY later), `Commander.step` does the
same few things every frame: the carrot goes round its cycle of one or two carrots
(`Commander._shaped`'s memo), the set-point's lead (trajectory.lead) steps on it, the trim and the
lift mass (not on the ground) average in the frame's estimate and load-cell thrust, and the
set-point goes to the controller. `hold_plan` says whether the next step is such a frame and puts that state in an array;
`hold_frame` is that step in compiled code, with the same operations in the same order (results
equal to the bit: tests/sitl/test_quiet.py flies the same frames both ways), or False where the step
would do anything else (the mocap no longer fresh, or stale); `hold_commit` writes the state of the
frames flown back into the commander. The commander's state goes both ways through its
`hold_state` / `restore_hold_state` (commander.HoldState), its health monitor's through
VehicleHealth.held.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from flightstack.commander.carrot_step import same_bits, shape_to_goal
from flightstack.commander.commander import LAND_PUSH_M, ON_GROUND_ALT_M, ON_GROUND_VZ, TRIM_TAU_S, HoldState
from flightstack.commander.modes import RIG_VEHICLES, Mode
from flightstack.commander.trajectory import Carrot, Lead
from flightstack.scheduler import FRAME_US
from flightstack.types import PositionSetpoint

HOLD_MODES = frozenset({Mode.GUIDED, Mode.LOITER, Mode.ALT_HOLD, Mode.POSHOLD, Mode.BRAKE})
# disarmed; a rig armed in STABILIZE (level at ATT_THR_DEF); holding a position (the carrot in its cycle);
# flying to a goal or landing (the carrot shaped every frame)
IDLE, LEVEL, POSITION, MOVING = 0, 1, 2, 3
# the hold array h (float64)
H_KIND, H_FUSED, H_LOST_US, H_STALE_US, H_A, H_DT = 0, 1, 2, 3, 4, 5  # newest fused mocap exposure (us); limits; gains
H_TRIM, H_MASS, H_DELTA, H_INT, H_KP, H_KI, H_YAW = 6, 8, 9, 12, 15, 18, 21
H_NCYC, H_PHASE, H_CYC = 22, 23, 24  # carrots in the cycle, the one flown last, then 9 numbers per carrot
H_SP = H_CYC + 18  # out: the last set-point's position
H_HAS_SP = H_SP + 3  # 1: the commander has a set-point (POSITION's, or one IDLE and LEVEL leave as it is)
H_LANDED, H_HOME_Z, H_THRUST = H_SP + 4, H_SP + 5, H_SP + 6  # LEVEL: landed, home's z, ATT_THR_DEF
H_GOAL, H_LIM = H_SP + 7, H_SP + 10  # MOVING: the goal; speed_xy, speed_up, speed_dn, accel_xy, accel_z
H_RADIUS, H_TAKING_OFF, H_LANDING = H_SP + 15, H_SP + 16, H_SP + 17  # CMD_WP_RADIUS; flags
# MOVING: the carrots the memo compares a new one with (H_NW of them, the newer at H_W + 9), the
# carrot now, the next one
H_NW, H_W, H_C, H_NEW = H_SP + 18, H_SP + 19, H_SP + 37, H_SP + 46
# MOVING on the ground (H_LANDED: a landing's touchdown): when it touched down (us), CMD_DISARM_DLY (us)
H_GROUND_SINCE, H_DISARM_US = H_SP + 55, H_SP + 56
H_LEN = H_SP + 57


def hold_plan(cmd, t_us: int) -> tuple[np.ndarray, tuple] | None:
    """(h, what hold_commit takes with it) if the commander's step at t_us holds (module doc), else
    None."""
    fc, fs, health = cmd.fc, cmd.failsafes, cmd.health
    if cmd.sticks is not None:
        return None
    s = cmd.hold_state()
    armed = fc.armed
    level = armed and cmd.vehicle in RIG_VEHICLES and cmd.mode is Mode.STABILIZE  # never in flight: no failsafes
    landing = cmd.mode is Mode.LAND
    down = landing and cmd.landed and s.ground_since is not None  # touched down, waiting for the disarm
    if armed and not level and (cmd.vehicle != "quad" or not (landing or cmd.mode in HOLD_MODES) or (cmd.landed and not down)
                                or s.blind or s.velocity is not None or fs.mocap_lost or fs.gcs_lost
                                or fs.last_mocap_us is None):
        return None
    h = np.zeros(H_LEN)
    if cmd.setpoint is not None:
        h[H_SP : H_SP + 3], h[H_HAS_SP] = cmd.setpoint.position, 1.0
    if not armed:  # the step only keeps the time
        h[H_KIND] = IDLE
        return h, (s, ())
    if not s.t_us or t_us - s.t_us != FRAME_US or health.fence_on:
        return None
    if (health.battery.low and not health.battery_low_handled) or list(fc.loadcell_codes()) != health.lc_faults:
        return None
    if fc.failed_motor != s.failed_motor:
        return None
    if level:
        thrust = float(cmd.params["ATT_THR_DEF"])
        if thrust < 0.0:
            return None
        h[H_KIND], h[H_YAW], h[H_THRUST] = LEVEL, s.yaw, thrust
        h[H_LANDED], h[H_HOME_Z] = cmd.landed, cmd.home[2]
        return h, (s, ())
    lim, dt = s.limits, max(0.0, (t_us - s.t_us) * 1e-6)
    if s.gains is None or s.carrot is None or lim is None or not dt > 0.0:
        return None
    goal, lim_memo, dt_memo = s.memo_of
    kept = not landing and goal is s.goal and lim_memo is lim and dt == dt_memo  # the memo is looked up
    cycle = _cycle(s.memo, s.carrot) if kept else None
    p = cmd.params.floats
    if cycle is not None:
        if cmd.taking_off:  # held, but not yet within CMD_WP_RADIUS of the take-off height: one by one
            return None
        h[H_KIND], h[H_NCYC] = POSITION, len(cycle)
        for i, c in enumerate(cycle):
            h[H_CYC + 9 * i : H_CYC + 9 * i + 9] = c.position + c.velocity + c.accel
    elif kept and any(was is s.carrot for was, _ in s.memo):
        return None  # a memo hit that does not close a cycle: flown one by one
    else:
        c = s.carrot
        g = (s.goal[0], s.goal[1], cmd.home[2] + LAND_PUSH_M) if landing else s.goal  # _update_goal
        h[H_KIND], h[H_GOAL : H_GOAL + 3] = MOVING, g
        h[H_LIM : H_LIM + 5] = lim.speed_xy, lim.speed_up, lim.speed_dn, lim.accel_xy, lim.accel_z
        h[H_RADIUS], h[H_TAKING_OFF], h[H_LANDING] = p["CMD_WP_RADIUS"], cmd.taking_off, landing
        h[H_HOME_Z] = cmd.home[2]
        if down:
            h[H_LANDED], h[H_GROUND_SINCE], h[H_DISARM_US] = 1.0, s.ground_since, float(cmd.params["CMD_DISARM_DLY"]) * 1e6
        was = [w for w, _ in s.memo] if kept else []
        h[H_NW] = len(was)
        for i, w in enumerate(was):
            h[H_W + 9 * (i + 2 - len(was)) : H_W + 9 * (i + 3 - len(was))] = w.position + w.velocity + w.accel
        h[H_C : H_C + 9] = c.position + c.velocity + c.accel
        cycle = (kept,)
    h[H_HAS_SP] = 1.0
    h[H_FUSED], h[H_LOST_US], h[H_STALE_US] = fs.last_mocap_us, p["FS_EKF_TIMEOUT"] * 1e6, p["EST_DR_TIME"] * 1e6
    h[H_A], h[H_DT] = min(1.0, dt / TRIM_TAU_S), dt
    h[H_TRIM : H_TRIM + 2], h[H_MASS] = s.trim, s.mass
    h[H_DELTA : H_DELTA + 3], h[H_INT : H_INT + 3] = s.lead.delta, s.lead.integral
    h[H_KP : H_KP + 3], h[H_KI : H_KI + 3] = s.gains
    h[H_YAW] = s.yaw
    return h, (s, cycle)


def _cycle(memo, c) -> tuple | None:
    """The carrots `Commander._shaped` gives from c on, as (c, next) or (c,), if its memo closes on c."""
    nxt = next((out for was, out in memo if was is c), None)
    if nxt is None:
        return None
    if nxt is c:
        return (c,)
    back = next((out for was, out in memo if was is nxt), None)
    return (c, nxt) if back is c else None


def hold_commit(cmd, h: np.ndarray, plan: tuple, t_us: int, steps: int) -> None:
    """The state after `steps` held frames, the last of them at t_us, into the commander (as its steps
    leave it); plan: what hold_plan gave with h."""
    s, cycle = plan
    v = h.tolist()
    if v[H_KIND] != IDLE:
        cmd.health.held()  # VehicleHealth.step with the fence off, nothing found
    if v[H_KIND] in (IDLE, LEVEL):  # the step keeps only the time (LEVEL: its set-point went to the controller)
        cmd.restore_hold_state(s._replace(t_us=t_us))
        return
    lead = Lead(tuple(v[H_DELTA : H_DELTA + 3]), tuple(v[H_INT : H_INT + 3]))
    s = s._replace(t_us=t_us, trim=(v[H_TRIM], v[H_TRIM + 1]), mass=v[H_MASS], lead=lead,
                   ground_since=s.ground_since if v[H_LANDED] > 0.5 else None)  # _detect_landing: resting, or not landing
    s = _moved(s, v, cycle, steps, cmd.home) if v[H_KIND] == MOVING else s._replace(carrot=cycle[int(v[H_PHASE])])
    cmd.restore_hold_state(s)
    cmd.setpoint = PositionSetpoint(t_us, tuple(v[H_SP : H_SP + 3]), s.carrot.velocity, s.yaw)


def _moved(s: HoldState, v: list, plan: tuple, steps: int, home) -> HoldState:
    """A MOVING run's carrots into the hold state s (as of its start): the last, and
    `Commander._shaped`'s memo as its steps leave it (the carrots of the last two steps; LAND makes
    a new goal every step)."""
    (kept,) = plan
    c = H_C
    last = Carrot(tuple(v[c : c + 3]), tuple(v[c + 3 : c + 6]), tuple(v[c + 6 : c + 9]))
    before = s.carrot if steps == 1 else _carrot_at(v, H_W + 9)  # the newer remembered one: the step's start
    if steps == 1:
        memo = (list(s.memo) if kept else [])[-1:] + [(before, last)]
    else:
        older = s.carrot if steps == 2 else _carrot_at(v, H_W)
        memo = [(older, before), (before, last)]
    goal = s.goal
    if v[H_LANDING] > 0.5:  # the memo cleared by every step's new goal
        goal = (goal[0], goal[1], home[2] + LAND_PUSH_M)
        memo = memo[-1:]
    return s._replace(carrot=last, goal=goal, memo=tuple(memo), memo_of=(goal, s.limits, v[H_DT]))


def _carrot_at(v: list, i: int) -> Carrot:
    return Carrot(tuple(v[i : i + 3]), tuple(v[i + 3 : i + 6]), tuple(v[i + 6 : i + 9]))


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
    if kind == MOVING and not _moving_step(h, f.kf_x, t_us):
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
    if m > 0.0 and h[H_LANDED] < 0.5:  # on the floor the cells do not weigh it
        h[H_MASS] += a * (m - h[H_MASS])
    if kind == MOVING:  # the carrots move on: the newer remembered one, the one now, the new one
        if h[H_NW] > 0.5:
            h[H_W : H_W + 9] = h[H_W + 9 : H_W + 18]
        h[H_W + 9 : H_W + 18] = h[H_C : H_C + 9]
        h[H_NW] = min(h[H_NW] + 1.0, 2.0)
        h[H_C : H_C + 9] = h[H_NEW : H_NEW + 9]
        c = H_C
    else:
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


@njit(cache=True)
def _moving_step(h, kx, t_us):
    """The MOVING step's goal and carrot (Commander._update_goal, _shaped, _detect_landing): the
    next carrot into h[H_NEW:]; False (h unchanged but for it) where the step would do more: the
    take-off reached, a touchdown, on the ground no longer resting or the disarm due, a carrot the
    memo has seen (it then closes a cycle)."""
    if h[H_TAKING_OFF] > 0.5 and abs(kx[2, 0] - h[H_GOAL + 2]) < h[H_RADIUS]:
        return False
    if h[H_LANDING] > 0.5:
        resting = h[H_HOME_Z] - kx[2, 0] < ON_GROUND_ALT_M and abs(kx[2, 1]) < ON_GROUND_VZ
        if h[H_LANDED] < 0.5:
            if resting:
                return False
        elif not resting or t_us - np.int64(h[H_GROUND_SINCE]) >= h[H_DISARM_US]:
            return False
    c = H_C
    p, v, acc = shape_to_goal(h[c], h[c + 1], h[c + 2], h[c + 3], h[c + 4], h[c + 5], h[H_GOAL], h[H_GOAL + 1],
                              h[H_GOAL + 2], h[H_LIM], h[H_LIM + 1], h[H_LIM + 2], h[H_LIM + 3], h[H_LIM + 4],
                              h[H_DT])  # fmt: skip
    for i in range(3):
        h[H_NEW + i], h[H_NEW + 3 + i], h[H_NEW + 6 + i] = p[i], v[i], acc[i]
    if h[H_LANDING] < 0.5:  # the memo's remembered carrots (LAND's new goal clears it every step)
        if h[H_NW] > 0.5 and same_bits(h, H_NEW, H_W + 9):
            return False
        if h[H_NW] > 1.5 and same_bits(h, H_NEW, H_W):
            return False
    return True
