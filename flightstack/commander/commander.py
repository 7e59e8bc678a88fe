"""The commander: flight mode, arming, take-off, landing, RTL, guided set-points, missions, failsafes.

It is driven once per outer frame by `step(t_us)` (the lockstep runner's supervisor) and by requests
from the MAVLink endpoint. It reads the controller's state estimate and sets set-points on it; it
never reads a clock. A refused request raises CommandRefused with the reason a pilot reads.

Without RC sticks, the stick-driven modes reduce to what they do with centred sticks: STABILIZE
holds the beam or airframe level at the collective ATT_THR_DEF (zero on the quad: motors idle);
ALT_HOLD, LOITER, POSHOLD and BRAKE hold the position where they were entered.

Faults (flightstack/health): each frame the detectors' findings become STATUSTEXTs and failsafe
modes (VehicleHealth); with the motion capture silent the quad flies on its dead-reckoned position
(the estimator's bias state keeps it within centimetres for seconds) and LAND descends on it; after
EST_DR_TIME without a frame it stops, holds the attitude that held it (the trim) and descends
blind (flightstack/control/descent.py) until the load cells and the IMU say the floor carries it.
"""

from __future__ import annotations

import math
from typing import NamedTuple, Sequence

from flightstack.commander import sticks as stk
from flightstack.commander.arming import prearm_problem
from flightstack.commander.executor import Complete, Leg, LegKind, MissionExecutor, Reached, SetParameter, SpeedChange
from flightstack.commander.failsafe import Failsafes
from flightstack.commander.geo import GeoOrigin
from flightstack.commander.mission import MissionItem
from flightstack.commander.modes import RIG_VEHICLES, Mode, modes_for
from flightstack.commander.trajectory import Carrot, Lead, Limits, distance, lead, same_bits, shape, stopping_point
from flightstack.control.attitude import wrap_pi
from flightstack.control.descent import blind_descent_thrust, ground_share, lift_mass
from flightstack.health.fence import zones_from_items
from flightstack.health.supervisor import VehicleHealth
from flightstack.params import ParamTable
from flightstack.types import AttitudeSetpoint, PositionSetpoint, Vec3

STICK_MODES = frozenset({Mode.STABILIZE, Mode.ALT_HOLD, Mode.LOITER})  # modes that read RC override sticks
LAND_PUSH_M = 0.3  # LAND aims this far below the ground so the vehicle settles onto it
ON_GROUND_ALT_M = 0.08  # at most this high above home, with vertical speed below ...
ON_GROUND_VZ = 0.15  # ... this, counts as resting on the ground
GUIDED_VEL_TIMEOUT_US = 3_000_000  # a velocity set-point lapses after 3 s, as in ArduCopter
TRIM_TAU_S = 2.0  # averaging time of the hover attitude (and the lift mass) a blind descent holds
GROUND_SHARE = 0.01  # of the load the floor carries to count as contact (the descent's cap leaves >= 0.02)
TOUCHDOWN_US = 500_000  # that long, continuously: a touchdown (not one bounce, not a thrust transient)


class CommandRefused(Exception):
    """A request the vehicle will not carry out; `temporary` if it may succeed later."""

    def __init__(self, reason: str, temporary: bool = False) -> None:
        super().__init__(reason)
        self.reason = reason
        self.temporary = temporary


class HoldState(NamedTuple):
    """The frame step's state a compiled hold flies on (flightstack/commander/hold.py):
    `Commander.hold_state` exports it, `restore_hold_state` takes back the first fields after the
    held frames. What the step comes to read or set on a held frame belongs here (or among what
    makes hold_plan refuse)."""

    t_us: int  # the last step's
    trim: tuple[float, float]
    mass: float
    lead: Lead
    carrot: Carrot | None
    goal: Vec3
    memo: tuple[tuple[Carrot, Carrot], ...]  # _shaped's memo (its carrots by identity) ...
    memo_of: tuple  # ... and what it is for
    ground_since: int | None
    # read only
    yaw: float
    blind: bool
    velocity: Vec3 | None
    failed_motor: int | None  # the failed-rotor hand-over announced last
    limits: Limits | None  # the speed limits the step flies with; None if it would make them again
    gains: tuple[Vec3, Vec3] | None  # None: the step makes them again


class Commander:
    def __init__(self, fc, params: ParamTable, vehicle: str, origin: GeoOrigin) -> None:
        self.fc = fc
        self.params = params
        self._p = params.floats  # what the frame step reads
        self.vehicle = vehicle
        self.origin = origin
        self.mode = Mode.STABILIZE
        self.home: Vec3 = (0.0, 0.0, 0.0)
        self.home_writes = 1  # how often home was (re)written: at start, at arming (unless locked), DO_SET_HOME
        self._home_locked = False  # DO_SET_HOME locks it: arming keeps it (ArduCopter's home_is_locked)
        self.mission: list[MissionItem] = []
        self.executor: MissionExecutor | None = None
        self.texts: list[tuple[int, str]] = []  # (MAV_SEVERITY, text) for STATUSTEXT
        self.reached: list[int] = []  # mission items reached, for MISSION_ITEM_REACHED
        self.loadcells_ok: tuple[bool, ...] = (True,) * fc.n_rotors
        self._failed_motor: int | None = None  # the failed-rotor hand-over announced last
        self.taking_off = False
        self.landed = True  # ArduCopter's land_complete: set at arming and at the landing, cleared by take-off
        # the position target (POSITION_TARGET_LOCAL_NED, the log's): the last set-point given to the
        # controller, or while idling on the floor before a take-off the ground it would hold (not flown)
        self.setpoint: PositionSetpoint | None = None
        self._t_us = 0
        self._carrot: Carrot | None = None
        self._memo: list[tuple[Carrot, Carrot]] = []  # the last two (carrot, shape of it) (_shaped) ...
        self._memo_of: tuple = (None, None, 0.0)  # ... for this goal, limits and dt
        self._lead = Lead()
        self._sticks: stk.Sticks | None = None
        self._sticks_until = 0
        self._capped = False  # a velocity set-point above the speed limits was announced
        self._stick_flying = False  # sticks out of centre in a climb-rate mode
        self._goal: Vec3 = (0.0, 0.0, 0.0)
        self._velocity: Vec3 | None = None
        self._velocity_until = 0
        self._yaw = 0.0
        self._speed_xy = float(params["CMD_SPEED_XY"])
        self._speed_up: float | None = None  # DO_CHANGE_SPEED's climb / descent speeds; None: the parameters
        self._speed_dn: float | None = None
        self._rtl_phase = 0
        self._rtl_z: float | None = None
        self._next_item = 1  # where AUTO starts (MISSION_SET_CURRENT before the start)
        self._ground_since: int | None = None
        self.failsafes = Failsafes(params)
        self.health = VehicleHealth(params, vehicle, fc.n_rotors)
        self._blind = False  # a blind descent is under way
        self._contact_since: int | None = None  # since when the floor carries GROUND_SHARE (blind descent)
        self._mass = float(params["POS_MASS"])  # kg, the load cells' measure of it in flight (lift_mass)
        self._trim = (0.0, 0.0)  # rad, roll and pitch the position loop held lately (IMU bias, steady wind)
        self._step_state = None  # the estimate during `step` (nothing the step does moves it): read once
        self._limits_of: tuple | None = None  # what the cached speed limits were made from
        self._limits_now: Limits | None = None
        self._gains: tuple[Vec3, Vec3] | None = None  # the position loop's (kp, ki), for the set-point's lead
        params.subscribe(self._on_param)

    def _on_param(self, name: str, value) -> None:
        self._step_state = None  # a parameter a mission sets may re-design the estimator
        self._limits_of = self._gains = None  # made from parameters: made again when next needed

    def _state(self):
        """The controller's estimate: the one of this frame inside `step`, else read now."""
        st = self._step_state
        return self.fc.state if st is None else st

    # -- inputs ----------------------------------------------------------------------------------
    def on_mocap(self, t_us: int) -> None:
        self.failsafes.mocap(t_us)

    def on_gcs_heartbeat(self, t_us: int, signed: bool = False) -> None:
        if not self.health.gcs_heartbeat(t_us, signed):
            return  # unsigned while signing is on: it must not hold off the GCS failsafe
        for severity, text, _ in self.failsafes.gcs_heartbeat(t_us):
            self._say(severity, text)

    def set_loadcell_health(self, rotor: int, ok: bool) -> None:
        cells = list(self.loadcells_ok)
        cells[rotor] = ok
        self.loadcells_ok = tuple(cells)
        self.fc.set_loadcell_health(rotor, ok)

    # -- requests --------------------------------------------------------------------------------
    def set_mode(self, mode: Mode) -> None:
        if mode not in modes_for(self.vehicle):
            raise CommandRefused(f"{mode.name} not available on the {self.vehicle} rig")
        if mode is not Mode.STABILIZE and self.fc.armed and not self.mocap_fresh():
            raise CommandRefused(f"{mode.name} needs a position: no mocap", temporary=True)
        if mode is Mode.AUTO and self.fc.armed and len(self.mission) < 2:
            raise CommandRefused("AUTO: no mission")
        if (self.fc.armed and self.mode is self.health.fence_recovery and mode is not self.mode
                and int(self.params["FENCE_OPTIONS"]) & 1):  # ArduCopter's FENCE_OPTIONS bit 0
            raise CommandRefused(f"Mode change to {mode.name} denied: in fence recovery", temporary=True)
        self._enter(mode)

    def arm(self, force: bool = False) -> None:
        if self.fc.armed:
            return
        if not force:
            problem = self.prearm_problem()
            if problem:
                raise CommandRefused(f"PreArm: {problem}", temporary=True)
        st = self._state()
        if not self._home_locked:
            self.home = st.position
            self.home_writes += 1
        self._yaw = st.yaw
        self._lead = Lead()
        self._hold_here()
        self.fc.set_armed(True)
        self.landed = True
        self._ground_since = None
        self._say(6, "Arming motors")

    def disarm(self, force: bool = False) -> None:
        if not self.fc.armed:
            return
        if not force and not self.on_ground():
            raise CommandRefused("Disarm refused: in flight (force with 21196)")
        self._disarm("Disarming motors")

    def takeoff(self, alt_m: float) -> None:
        if self.mode is not Mode.GUIDED:
            raise CommandRefused("Takeoff needs GUIDED")
        if not self.fc.armed:
            raise CommandRefused("Takeoff: not armed", temporary=True)
        if not (math.isfinite(alt_m) and 0.0 < alt_m <= self.params["CMD_MAX_DIST"]):
            raise CommandRefused(f"Takeoff altitude {alt_m!r} m out of range")
        if not self.landed:
            raise CommandRefused("Takeoff: already flying")
        p = self._state().position
        self._goal = (p[0], p[1], self.home[2] - alt_m)
        self._velocity = None
        self.taking_off = True
        self.landed = False

    def goto(self, ned: Vec3, yaw: float | None = None) -> None:
        """GUIDED position set-point (SET_POSITION_TARGET_*, DO_REPOSITION)."""
        self._require_guided_flight()
        self.check_reachable(ned)
        self._goal = ned
        self._velocity = None
        if yaw is not None and math.isfinite(yaw):
            self._yaw = yaw

    def fly_velocity(self, velocity: Vec3, yaw: float | None = None) -> None:
        """GUIDED velocity set-point; lapses after 3 s without a new one."""
        self._require_guided_flight()
        if not all(math.isfinite(v) and abs(v) <= 20.0 for v in velocity):
            raise CommandRefused("velocity set-point not finite or above 20 m/s")
        lim = self._limits()
        capped = (math.hypot(velocity[0], velocity[1]) > lim.speed_xy or -velocity[2] > lim.speed_up
                  or velocity[2] > lim.speed_dn)
        if capped and not self._capped:  # once per run of over-limit set-points
            self._say(4, f"velocity set-point capped to CMD_SPEED_XY={lim.speed_xy:g}, "
                         f"CMD_SPEED_UP={lim.speed_up:g}, CMD_SPEED_DN={lim.speed_dn:g} m/s")
        self._capped = capped
        self._velocity = velocity
        self._velocity_until = self._t_us + GUIDED_VEL_TIMEOUT_US
        if yaw is not None and math.isfinite(yaw):
            self._yaw = yaw

    def set_speed(self, speed: float) -> None:
        self._speed_xy = _speed(speed)

    def set_climb_speed(self, speed: float) -> None:
        self._speed_up = _speed(speed)

    def set_descent_speed(self, speed: float) -> None:
        self._speed_dn = _speed(speed)

    def set_heading(self, yaw: float, relative: bool = False) -> None:
        """CONDITION_YAW: the heading to hold (rad; relative: added to the one held), in GUIDED and
        AUTO, the modes whose heading ArduCopter's auto-yaw sets."""
        if self.mode not in (Mode.GUIDED, Mode.AUTO) or not self.fc.armed:
            raise CommandRefused("condition yaw: GUIDED or AUTO in flight only")
        self._yaw = wrap_pi(self._yaw + yaw if relative else yaw)

    def set_home(self, ned: Vec3) -> None:
        """DO_SET_HOME: home, locked (arming no longer moves it), as ArduCopter."""
        self.check_reachable(ned)
        self.home = ned
        self.home_writes += 1
        self._home_locked = True

    def load_fence(self, items: Sequence) -> None:
        """A fence upload (items with command, param1, x = lat, y = lon): its zones, or FenceError
        leaving the old ones (flightstack/health/fence.py)."""
        self.health.fence_zones = zones_from_items(items, self._ned_xy)

    def enable_fence(self, on: bool) -> None:
        """MAV_CMD_DO_FENCE_ENABLE: switch the fence without saving FENCE_ENABLE (as ArduCopter)."""
        self.health.fence_on = on

    def _ned_xy(self, lat_deg: float, lon_deg: float) -> tuple[float, float]:
        north, east, _ = self.origin.to_ned(lat_deg, lon_deg, 0.0, None, (0.0, 0.0, 0.0))
        return north, east

    def load_mission(self, items: Sequence[MissionItem]) -> None:
        """Store a mission. In AUTO the flight goes on with the new mission from the current item
        (an in-flight edit, as ArduPilot takes it from QGroundControl); past its end it is complete."""
        running = self._mission_running()
        if running and len(items) < 2:
            raise CommandRefused("mission running: leave AUTO before clearing it", temporary=True)
        current = self.current_item
        self.mission = list(items)
        self.executor = None
        if running:
            self._start_executor(current)
        elif not 1 <= self._next_item < max(2, len(self.mission)):
            self._next_item = 1

    def start_mission(self, first: int = 0) -> None:
        """MAV_CMD_MISSION_START: first = 0 starts at the current item (or goes on if already
        running), as "set current, then start" expects; first > 0 starts there."""
        if len(self.mission) < 2:
            raise CommandRefused("no mission")
        if not self.fc.armed:
            raise CommandRefused("mission start: not armed", temporary=True)
        if not 0 <= first < len(self.mission):
            raise CommandRefused(f"mission start: item {first} does not exist")
        if first == 0 and self._mission_running():
            return
        seq = first or self._next_item
        if self.mode is not Mode.AUTO:
            self._next_item = seq
            self.set_mode(Mode.AUTO)  # starts the executor at _next_item
        else:
            self._start_executor(seq)

    def set_current_item(self, seq: int) -> None:
        if not 0 <= seq < len(self.mission):
            raise CommandRefused(f"mission item {seq} does not exist")
        if self.mode is Mode.AUTO and self.fc.armed:
            self._start_executor(seq)
        else:  # the next start begins here, and MISSION_CURRENT says so now
            self.executor = None
            self._next_item = max(1, seq)

    @property
    def current_item(self) -> int:
        return self.executor.current if self.executor is not None else self._next_item

    def mission_state(self) -> str:
        """"none", "not_started", "active" or "complete" (MISSION_CURRENT's mission_state)."""
        if len(self.mission) < 2:
            return "none"
        if self.executor is None:
            return "not_started"
        return "complete" if self.executor.finished else "active"

    @property
    def goal(self) -> Vec3:
        """Where the set-point path is heading (the set-point itself leads it, trajectory.lead)."""
        return self._goal

    @property
    def sticks(self) -> stk.Sticks | None:
        return self._sticks

    @property
    def failed_motor(self) -> int | None:
        """The failed-rotor hand-over announced last (the controller's fc.failed_motor once a step saw it)."""
        return self._failed_motor

    def hold_state(self) -> HoldState:
        """The frame step's state for a compiled hold (HoldState)."""
        of = (self._landing_now(), self._speed_xy, self._speed_up, self._speed_dn)  # as _limits
        return HoldState(self._t_us, self._trim, self._mass, self._lead, self._carrot, self._goal, tuple(self._memo),
                         self._memo_of, self._ground_since, self._yaw, self._blind, self._velocity,
                         self._failed_motor, self._limits_now if of == self._limits_of else None, self._gains)

    def restore_hold_state(self, s: HoldState) -> None:
        """The frame step's state after held frames (HoldState's fields up to ground_since)."""
        self._t_us, self._trim, self._mass, self._lead, self._carrot = s.t_us, s.trim, s.mass, s.lead, s.carrot
        self._goal, self._memo_of, self._ground_since = s.goal, s.memo_of, s.ground_since
        self._memo[:] = s.memo

    def _mission_running(self) -> bool:
        return self.mode is Mode.AUTO and self.fc.armed and self.executor is not None and not self.executor.finished

    def set_sticks(self, sticks: stk.Sticks | None, t_us: int) -> None:
        """RC_CHANNELS_OVERRIDE: pilot sticks for STABILIZE, ALT_HOLD and LOITER; None releases them.
        They lapse after CMD_RC_TIMEOUT without a new override."""
        self._sticks = sticks
        self._sticks_until = t_us + int(float(self.params["CMD_RC_TIMEOUT"]) * 1e6)

    # -- state -----------------------------------------------------------------------------------
    def prearm_problem(self) -> str | None:
        st = self._state()
        problem = prearm_problem(self.mode, self.vehicle, self.loadcells_ok, self.mocap_fresh(), st.roll, st.pitch,
                                 float(self.params["CMD_ARM_TILT"]), self.fc.failed_motor)
        return problem or self.health.fence_prearm(st.position)

    def on_ground(self) -> bool:
        """Landed (disarmed, or armed and not yet taken off, or landed and not yet disarmed)."""
        return not self.fc.armed or self.landed

    def _resting(self) -> bool:
        """The estimate says the vehicle sits on the ground at home height, not moving vertically."""
        st = self._state()
        return (self.home[2] - st.position[2]) < ON_GROUND_ALT_M and abs(st.velocity[2]) < ON_GROUND_VZ

    def landing(self) -> bool:
        return self.fc.armed and self._landing_now()

    # -- the frame step --------------------------------------------------------------------------
    def step(self, t_us: int) -> None:
        dt = max(0.0, (t_us - self._t_us) * 1e-6) if self._t_us else 0.0
        self._t_us = t_us
        self._check_sticks(t_us)
        if not self.fc.armed:
            return
        self._step_state = self.fc.state
        try:
            self._step(t_us, dt)
        finally:
            self._step_state = None

    def _step(self, t_us: int, dt: float) -> None:
        self._check_failsafes(t_us)
        if self.landed and self.home[2] - self._state().position[2] > 2 * ON_GROUND_ALT_M:
            self.landed = False  # climbed away without a take-off command (sticks, GUIDED goto, AUTO)
        sticks = self._sticks if self.mode in STICK_MODES else None
        if self.mode is Mode.STABILIZE:
            self.fc.set_attitude_setpoint(self._stabilize(t_us, dt, sticks))
            return
        if self.vehicle == "quad" and self._mocap_stale(t_us) and not (self.landed and not self._blind):
            # dead reckoning too long to trust: level at the trim (no position loop), LAND
            # (descending) once the EKF failsafe says the source is lost
            self._blind_descent(t_us, self.mode is Mode.LAND and self.failsafes.mocap_lost)
            return
        if self.failsafes.mocap_fresh(t_us):  # the attitude that holds position: level in truth
            st, a = self._state(), min(1.0, dt / TRIM_TAU_S)
            self._trim = (self._trim[0] + a * (st.roll - self._trim[0]), self._trim[1] + a * (st.pitch - self._trim[1]))
            if not self.landed:  # on the floor the cells do not weigh it
                m = lift_mass(self.fc.thrust_sum(), self._specific_force())
                if m > 0.0:
                    self._mass += a * (m - self._mass)
        if self._carrot is None:
            self._carrot = Carrot(self._state().position)
        lim = self._limits()
        velocity = self._update_goal(t_us, dt, sticks, lim)
        if self._idling(velocity):
            self._release_position()
            # ArduCopter in GUIDED reports its target while landed too: where it holds, the ground
            self.setpoint = PositionSetpoint(t_us, self._goal, (0.0, 0.0, 0.0), self._yaw)
            self.fc.set_attitude_setpoint(AttitudeSetpoint(t_us, 0.0, 0.0, self._yaw, 0.0))
            self._detect_landing(t_us)
            return
        self._carrot = self._shaped(dt, lim, velocity)
        if self._gains is None:
            p = self._p
            self._gains = ((p["POS_XY_P"], p["POS_XY_P"], p["POS_Z_P"]), (p["POS_XY_I"], p["POS_XY_I"], p["POS_Z_I"]))
        self._lead = lead(self._lead, self._carrot.accel, dt, *self._gains)
        c, d = self._carrot.position, self._lead.delta
        self.setpoint = PositionSetpoint(t_us, (c[0] + d[0], c[1] + d[1], c[2] + d[2]), self._carrot.velocity, self._yaw)
        self.fc.set_position_setpoint(self.setpoint)
        self._detect_landing(t_us)

    def _shaped(self, dt: float, lim: Limits, velocity: Vec3 | None) -> Carrot:
        """shape() of the carrot this frame. Held toward a goal the carrot halves the last distance
        each frame until the steps no longer resolve: it then cycles through one or two carrots (a
        fixed point or a 2-cycle of shape, never exactly on the goal), every frame of a hover. shape
        is pure, so for a carrot it has already stepped (the same object, with the same goal, limits
        and dt) the result is the one it gave then; a result equal bit for bit to a remembered carrot
        is replaced by that one, so the cycle is recognised by identity."""
        c, goal = self._carrot, self._goal
        memo = self._memo
        if velocity is not None or goal is not self._memo_of[0] or lim is not self._memo_of[1] or dt != self._memo_of[2]:
            memo.clear()
            self._memo_of = (goal, lim, dt) if velocity is None else (None, None, 0.0)
        else:
            for was, out in memo:
                if c is was:
                    return out
        new = shape(c, dt, lim, goal, velocity)
        if velocity is None:
            for was, _ in memo:
                if same_bits(new, was):
                    new = was
                    break
            memo.append((c, new))
            if len(memo) > 2:
                del memo[0]
        return new

    def _idling(self, velocity: Vec3 | None) -> bool:
        """Armed on the floor with nothing above it to fly to: the motors idle (ArduCopter's
        land_complete) instead of holding the ground height, where the hover thrust plus the floor's
        ground effect lifts the quad off before any take-off. Not after a landing's touchdown: that
        keeps pushing down until the disarm (a dead-reckoned touchdown may be early)."""
        if self.vehicle in RIG_VEHICLES or not self.landed or self._landing_now():
            return False
        climbing = velocity is not None and velocity[2] < 0.0
        return not climbing and self._goal[2] >= self.home[2] - ON_GROUND_ALT_M

    def _limits(self) -> Limits:
        """The speed limits now: made again only when what they are made of changed (read every frame)."""
        landing = self._landing_now()
        of = (landing, self._speed_xy, self._speed_up, self._speed_dn)
        if of != self._limits_of:
            p = self._p
            speed_dn = p["CMD_LAND_SPEED"] if landing else (self._speed_dn or p["CMD_SPEED_DN"])
            self._limits_now = Limits(self._speed_xy, float(self._speed_up or p["CMD_SPEED_UP"]), float(speed_dn),
                                      p["CMD_ACCEL_XY"], p["CMD_ACCEL_Z"])
            self._limits_of = of
        return self._limits_now

    def _check_sticks(self, t_us: int) -> None:
        if self._sticks is None or t_us <= self._sticks_until:
            return
        self._sticks = None
        if self.fc.armed and self.mode is Mode.STABILIZE and self.vehicle not in RIG_VEHICLES and not self.on_ground():
            self._say(2, "RC override lost in flight: LAND")  # ArduCopter's radio failsafe, FS_THR_ENABLE=3
            self._enter(Mode.LAND)
        else:
            self._say(4, "RC override lapsed: sticks centred")

    def _stabilize(self, t_us: int, dt: float, sticks: stk.Sticks | None) -> AttitudeSetpoint:
        """Level at ATT_THR_DEF without sticks; with them, lean up to POS_TILT_MAX, yaw at up to
        CMD_PILOT_YRATE and the throttle stick's collective (mid-stick: hover)."""
        p = self.params
        if sticks is None:
            return AttitudeSetpoint(t_us, 0.0, 0.0, self._yaw, float(p["ATT_THR_DEF"]))
        tilt = float(p["POS_TILT_MAX"])
        self._turn(sticks, dt)
        if sticks.throttle is None:
            thrust = float(p["ATT_THR_DEF"])
        else:
            rig = self.vehicle in RIG_VEHICLES
            hover = float(p["ATT_THR_DEF"]) if rig else float(p["POS_MASS"]) * float(p["EST_GRAVITY"])
            thrust = stk.collective(sticks.throttle, hover, self.fc.n_rotors * float(p["MIX_T_MAX"]))
        return AttitudeSetpoint(t_us, sticks.roll * tilt, sticks.pitch * tilt, self._yaw, thrust)

    def _turn(self, sticks: stk.Sticks, dt: float) -> None:
        """The yaw stick turns the heading at up to CMD_PILOT_YRATE."""
        self._yaw = wrap_pi(self._yaw + sticks.yaw * math.radians(float(self.params["CMD_PILOT_YRATE"])) * dt)

    def _mocap_stale(self, t_us: int) -> bool:
        last = self.failsafes.last_mocap_us
        return last is not None and t_us - last > self._p["EST_DR_TIME"] * 1e6

    def _blind_descent(self, t_us: int, descend: bool) -> None:
        """Flight without a position source: level at the trim, the vertical speed closed on the
        estimate (flightstack/control/descent.py) with the weight the load cells measured: held at
        zero until the failsafe lands, then CMD_LAND_SPEED. Touchdown is declared once the floor has
        carried GROUND_SHARE of the load for TOUCHDOWN_US (load cells against the IMU); the motors
        then idle and stop CMD_DISARM_DLY later."""
        p, st = self.params, self._state()
        if self.setpoint is not None:
            self._release_position()
            self._blind = False
        if descend:
            self._blind = True
        down = descend and self._touched_down(t_us)
        thrust = 0.0 if down else blind_descent_thrust(
            st.velocity[2], float(p["CMD_LAND_SPEED"]) if descend else 0.0, self._mass,
            float(p["EST_GRAVITY"]), float(p["POS_Z_D"]))
        self.fc.set_attitude_setpoint(AttitudeSetpoint(t_us, self._trim[0], self._trim[1], self._yaw, thrust))
        if not down:
            return
        if self._ground_since is None:
            self._ground_since = t_us
            self.landed = True
        if t_us - self._ground_since >= float(p["CMD_DISARM_DLY"]) * 1e6:
            self._disarm("Landed (no position source): disarming")

    def _specific_force(self) -> float:
        x, y, z = self.fc.specific_force
        return math.sqrt(x * x + y * y + z * z)

    def _touched_down(self, t_us: int) -> bool:
        """The floor has carried GROUND_SHARE of the load for TOUCHDOWN_US (latched once true)."""
        if self._ground_since is not None:
            return True
        share = ground_share(self.fc.thrust_sum(), self._specific_force(), self._mass)
        if share < GROUND_SHARE:
            self._contact_since = None
            return False
        if self._contact_since is None:
            self._contact_since = t_us
        return t_us - self._contact_since >= TOUCHDOWN_US

    # -- internals -------------------------------------------------------------------------------
    def _enter(self, mode: Mode) -> None:
        if mode is self.mode:
            return
        self.mode = mode
        self._velocity = None
        self.taking_off = False
        self._rtl_phase = 0
        self._rtl_z = None
        if mode is Mode.STABILIZE:
            self._release_position()
        else:
            self._hold_here()
        if mode is Mode.AUTO and self.fc.armed:
            self._start_executor(self._next_item)
        self._say(6, f"Mode {mode.name}")

    def _release_position(self) -> None:
        self.fc.set_position_setpoint(None)  # the controller resets its integrators: so does the lead
        self.setpoint = None
        self._carrot = None
        self._lead = Lead()

    def _hold_here(self) -> None:
        st = self._state()
        self._carrot = Carrot(st.position)
        self._goal = st.position
        self._stick_flying = False

    def _start_executor(self, first: int) -> None:
        self.executor = MissionExecutor(self.mission, self.origin, self.home)
        self.executor.start(first, self._state().position)
        self._next_item = 1
        self._drain_executor()

    def _update_goal(self, t_us: int, dt: float, sticks: stk.Sticks | None, lim: Limits) -> Vec3 | None:
        """Move the goal for this frame; returns a velocity to fly instead of a goal, if any."""
        pos = self._state().position
        radius = self._p["CMD_WP_RADIUS"]
        if self.mode is Mode.GUIDED:
            if self.taking_off and abs(pos[2] - self._goal[2]) < radius:
                self.taking_off = False
            if self._velocity is not None:
                if t_us <= self._velocity_until:  # AC_Avoid: stop FENCE_MARGIN inside the fence
                    return self.health.avoid_velocity(self._carrot.position, self._velocity, self.home)
                self._velocity = None
                self._goal = stopping_point(self._carrot.position, self._carrot.velocity, lim)
        elif sticks is not None:  # ALT_HOLD, LOITER with pilot sticks
            if not stk.centred(sticks):
                self._turn(sticks, dt)
                north, east = stk.horizontal_velocity(sticks, self._yaw, lim.speed_xy)
                self._stick_flying = True
                wanted = (north, east, stk.climb_rate(sticks.throttle, lim.speed_up, lim.speed_dn))
                return self.health.avoid_velocity(self._carrot.position, wanted, self.home)
            if self._stick_flying:  # sticks released: brake and hold there
                self._stick_flying = False
                self._goal = stopping_point(self._carrot.position, self._carrot.velocity, lim)
        elif self.mode is Mode.AUTO and self.executor is not None:
            # a land / RTL leg completes only at the landing disarm (_detect_landing)
            leg = self.executor.update(t_us, pos, False, radius)
            self._drain_executor()
            if leg is not None:
                self._fly_leg(leg, pos, radius)
        elif self.mode is Mode.LAND:
            self._goal = (self._goal[0], self._goal[1], self.home[2] + LAND_PUSH_M)
        elif self.mode is Mode.RTL:
            self._rtl(pos, radius)
        return None

    def _fly_leg(self, leg: Leg, pos: Vec3, radius: float) -> None:
        if leg.kind is LegKind.RTL:
            self._rtl(pos, radius)
        elif leg.kind is LegKind.LAND:
            self._goal = (leg.target[0], leg.target[1], self.home[2] + LAND_PUSH_M)
        else:
            self._goal = leg.target

    def _rtl(self, pos: Vec3, radius: float) -> None:
        """Climb to at least CMD_RTL_ALT above home (FENCE_MARGIN below an altitude fence), fly home at
        that height, then land."""
        if self._rtl_z is None:
            climb_to = float(self.params["CMD_RTL_ALT"])
            if self.health.fence_on and int(self.params["FENCE_TYPE"]) & 1:  # as ArduCopter: not into the fence,
                climb_to = min(climb_to, float(self.params["FENCE_ALT_MAX"]) - float(self.params["FENCE_MARGIN"]))
            self._rtl_z = min(pos[2], self.home[2] - climb_to)  # but never down
            self._rtl_phase = 0
        if self._rtl_phase == 0:
            self._goal = (self._goal[0], self._goal[1], self._rtl_z)
            if abs(pos[2] - self._rtl_z) < radius:
                self._rtl_phase = 1
        if self._rtl_phase == 1:
            self._goal = (self.home[0], self.home[1], self._rtl_z)
            if distance(pos, self._goal) < radius:
                self._rtl_phase = 2
        if self._rtl_phase == 2:
            self._goal = (self.home[0], self.home[1], self.home[2] + LAND_PUSH_M)

    def _landing_now(self) -> bool:
        if self.mode is Mode.LAND:
            return True
        if self.mode is Mode.RTL:
            return self._rtl_phase == 2
        leg = self.executor.leg if (self.mode is Mode.AUTO and self.executor is not None) else None
        return leg is not None and (leg.kind is LegKind.LAND or (leg.kind is LegKind.RTL and self._rtl_phase == 2))

    def _detect_landing(self, t_us: int) -> None:
        if not (self._landing_now() and self._resting()):
            self._ground_since = None
            return
        if self._ground_since is None:
            self._ground_since = t_us
            self.landed = True  # touchdown; the motors stop after CMD_DISARM_DLY
        if t_us - self._ground_since >= float(self.params["CMD_DISARM_DLY"]) * 1e6:
            if self.mode is Mode.AUTO and self.executor is not None:
                self.executor.update(t_us, self._state().position, True, float(self.params["CMD_WP_RADIUS"]))
                self._drain_executor()
            self._disarm("Landed: disarming")

    def _disarm(self, text: str) -> None:
        self.fc.set_armed(False)
        self._release_position()
        self.taking_off = False
        self._ground_since = None
        self._contact_since = None
        self._blind = False
        self._rtl_z = None
        self._say(6, text)

    def _drain_executor(self) -> None:
        ex = self.executor
        for event in ex.events:
            if isinstance(event, Reached):
                self.reached.append(event.seq)
                self._say(6, f"Reached command #{event.seq}")
            elif isinstance(event, SpeedChange):
                self._speed_xy = event.speed
            elif isinstance(event, SetParameter):
                self._mission_param(event.index, event.value)
            elif isinstance(event, Complete):
                self._say(6, "Mission complete")
        ex.events.clear()

    def _mission_param(self, index: int, value: float) -> None:
        names = self.params.names()
        if not 0 <= index < len(names):
            self._say(4, f"Mission: parameter index {index} does not exist")
            return
        try:
            self.params.set(names[index], value)
        except ValueError as e:
            self._say(4, f"Mission: {e}")

    def _check_failsafes(self, t_us: int) -> None:
        in_flight = self.vehicle not in RIG_VEHICLES and not self.on_ground()
        events = self.failsafes.check(t_us, in_flight, self.mode is not Mode.STABILIZE)
        # the verdicts' times are read only when a code differs from those announced (rarely)
        codes = self.fc.loadcell_codes()
        verdicts = self.fc.loadcell_verdicts() if list(codes) != self.health.lc_faults else ()
        events += self.health.step(t_us, verdicts, self._state().position, self.home, in_flight, self._landing_now())
        for severity, text, mode in events:
            self._say(severity, text)
            if mode is not None:
                self._enter(mode)
        failed = self.fc.failed_motor  # the controller handed itself to the failed-rotor law
        if failed != self._failed_motor:
            self._failed_motor = failed
            if failed is not None:
                self._say(2, f"Failed-rotor control: motor {failed} dead, yaw given up, spinning on the other rotors")

    def mocap_fresh(self) -> bool:
        return self.failsafes.mocap_fresh(self._t_us)

    def _require_guided_flight(self) -> None:
        if self.mode is not Mode.GUIDED:
            raise CommandRefused("set-point needs GUIDED")
        if not self.fc.armed:
            raise CommandRefused("set-point: not armed", temporary=True)

    def check_reachable(self, ned: Vec3) -> None:
        """CommandRefused unless `ned` is a finite point within CMD_MAX_DIST of home and the fence."""
        if not all(math.isfinite(v) for v in ned):
            raise CommandRefused("position not finite")
        if distance(ned, self.home) > float(self.params["CMD_MAX_DIST"]):
            raise CommandRefused(f"position more than CMD_MAX_DIST={self.params['CMD_MAX_DIST']} m from home")
        if self.health.fence_breaches(ned, self.home):
            raise CommandRefused("Destination outside fence")

    def _say(self, severity: int, text: str) -> None:
        self.texts.append((severity, text))


def _speed(speed: float) -> float:
    if not (math.isfinite(speed) and 0.0 < speed <= 20.0):
        raise CommandRefused(f"speed {speed!r} m/s out of range (0, 20]")
    return speed
