"""The commander: flight mode, arming, take-off, landing, RTL, guided set-points, missions, failsafes.

It is driven once per outer frame by `step(t_us)` (the lockstep runner's supervisor) and by requests
from the MAVLink endpoint. It reads the controller's state estimate and sets set-points on it; it
never reads a clock. A refused request raises CommandRefused with the reason a pilot reads.

Without RC sticks, the stick-driven modes reduce to what they do with centred sticks: STABILIZE
holds the beam or airframe level at the collective ATT_THR_DEF (zero on the quad: motors idle);
ALT_HOLD, LOITER, POSHOLD and BRAKE hold the position where they were entered.
"""

from __future__ import annotations

import math
from typing import Sequence

from flightstack.commander.arming import prearm_problem
from flightstack.commander.executor import Leg, MissionExecutor
from flightstack.commander.failsafe import Failsafes
from flightstack.commander.geo import GeoOrigin
from flightstack.commander.mission import MissionItem
from flightstack.commander.modes import RIG_VEHICLES, Mode, modes_for
from flightstack.commander.trajectory import distance, step_toward
from flightstack.params import ParamTable
from flightstack.types import AttitudeSetpoint, PositionSetpoint, Vec3

FORCE_MAGIC = 21196  # ArduPilot's "force" value for arm/disarm param2
LAND_PUSH_M = 0.3  # LAND aims this far below the ground so the vehicle settles onto it
ON_GROUND_ALT_M = 0.08  # at most this high above home, with vertical speed below ...
ON_GROUND_VZ = 0.15  # ... this, counts as resting on the ground
GUIDED_VEL_TIMEOUT_US = 3_000_000  # a velocity set-point lapses after 3 s, as in ArduCopter


class CommandRefused(Exception):
    """A request the vehicle will not carry out; `temporary` if it may succeed later."""

    def __init__(self, reason: str, temporary: bool = False) -> None:
        super().__init__(reason)
        self.reason = reason
        self.temporary = temporary


class Commander:
    def __init__(self, fc, params: ParamTable, vehicle: str, origin: GeoOrigin) -> None:
        self.fc = fc
        self.params = params
        self.vehicle = vehicle
        self.origin = origin
        self.mode = Mode.STABILIZE
        self.home: Vec3 = (0.0, 0.0, 0.0)
        self.mission: list[MissionItem] = []
        self.executor: MissionExecutor | None = None
        self.texts: list[tuple[int, str]] = []  # (MAV_SEVERITY, text) for STATUSTEXT
        self.reached: list[int] = []  # mission items reached, for MISSION_ITEM_REACHED
        self.loadcells_ok: tuple[bool, ...] = (True,) * fc.n_rotors
        self.taking_off = False
        self.landed = True  # ArduCopter's land_complete: set at arming and at the landing, cleared by take-off
        self.setpoint: PositionSetpoint | None = None  # the last position set-point given to the controller
        self._t_us = 0
        self._carrot: Vec3 | None = None
        self._goal: Vec3 = (0.0, 0.0, 0.0)
        self._velocity: Vec3 | None = None
        self._velocity_until = 0
        self._yaw = 0.0
        self._speed_xy = float(params["CMD_SPEED_XY"])
        self._rtl_phase = 0
        self._rtl_z: float | None = None
        self._next_item = 1  # where AUTO starts (MISSION_SET_CURRENT before the start)
        self._ground_since: int | None = None
        self.failsafes = Failsafes(params)

    # -- inputs ----------------------------------------------------------------------------------
    def on_mocap(self, t_us: int) -> None:
        self.failsafes.mocap(t_us)

    def on_gcs_heartbeat(self, t_us: int) -> None:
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
        self._enter(mode)

    def arm(self, force: bool = False) -> None:
        if self.fc.armed:
            return
        if not force:
            problem = self.prearm_problem()
            if problem:
                raise CommandRefused(f"PreArm: {problem}", temporary=True)
        st = self.fc.state
        self.home = st.position
        self._yaw = st.yaw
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
        p = self.fc.state.position
        self._goal = (p[0], p[1], self.home[2] - alt_m)
        self._velocity = None
        self.taking_off = True
        self.landed = False

    def goto(self, ned: Vec3, yaw: float | None = None) -> None:
        """GUIDED position set-point (SET_POSITION_TARGET_*, DO_REPOSITION)."""
        self._require_guided_flight()
        self._check_reachable(ned)
        self._goal = ned
        self._velocity = None
        if yaw is not None and math.isfinite(yaw):
            self._yaw = yaw

    def fly_velocity(self, velocity: Vec3, yaw: float | None = None) -> None:
        """GUIDED velocity set-point; lapses after 3 s without a new one."""
        self._require_guided_flight()
        if not all(math.isfinite(v) and abs(v) <= 20.0 for v in velocity):
            raise CommandRefused("velocity set-point not finite or above 20 m/s")
        self._velocity = velocity
        self._velocity_until = self._t_us + GUIDED_VEL_TIMEOUT_US
        if yaw is not None and math.isfinite(yaw):
            self._yaw = yaw

    def set_speed(self, speed: float) -> None:
        if not (math.isfinite(speed) and 0.0 < speed <= 20.0):
            raise CommandRefused(f"speed {speed!r} m/s out of range (0, 20]")
        self._speed_xy = speed

    def set_home(self, ned: Vec3) -> None:
        self._check_reachable(ned)
        self.home = ned

    def load_mission(self, items: Sequence[MissionItem]) -> None:
        if self.mode is Mode.AUTO and self.fc.armed and self.executor is not None and not self.executor.finished:
            raise CommandRefused("mission in progress: leave AUTO before replacing it", temporary=True)
        self.mission = list(items)
        self.executor = None

    def start_mission(self, first: int = 1) -> None:
        if len(self.mission) < 2:
            raise CommandRefused("no mission")
        if not self.fc.armed:
            raise CommandRefused("mission start: not armed", temporary=True)
        if not 0 <= first < len(self.mission):
            raise CommandRefused(f"mission start: item {first} does not exist")
        if self.mode is not Mode.AUTO:
            self.set_mode(Mode.AUTO)
        self._start_executor(first)

    def set_current_item(self, seq: int) -> None:
        if not 0 <= seq < len(self.mission):
            raise CommandRefused(f"mission item {seq} does not exist")
        if self.mode is Mode.AUTO and self.fc.armed:
            self._start_executor(seq)
        else:
            self._next_item = seq

    @property
    def current_item(self) -> int:
        return self.executor.current if self.executor is not None else self._next_item

    # -- state -----------------------------------------------------------------------------------
    def prearm_problem(self) -> str | None:
        st = self.fc.state
        return prearm_problem(self.mode, self.vehicle, self.loadcells_ok, self.mocap_fresh(), st.roll, st.pitch,
                              float(self.params["CMD_ARM_TILT"]))

    def on_ground(self) -> bool:
        """Landed (disarmed, or armed and not yet taken off, or landed and not yet disarmed)."""
        return not self.fc.armed or self.landed

    def _resting(self) -> bool:
        """The estimate says the vehicle sits on the ground at home height, not moving vertically."""
        st = self.fc.state
        return (self.home[2] - st.position[2]) < ON_GROUND_ALT_M and abs(st.velocity[2]) < ON_GROUND_VZ

    def landing(self) -> bool:
        return self.fc.armed and self._landing_now()

    # -- the frame step --------------------------------------------------------------------------
    def step(self, t_us: int) -> None:
        dt = max(0.0, (t_us - self._t_us) * 1e-6) if self._t_us else 0.0
        self._t_us = t_us
        if not self.fc.armed:
            return
        self._check_failsafes(t_us)
        if self.mode is Mode.STABILIZE:
            self.fc.set_attitude_setpoint(
                AttitudeSetpoint(t_us, 0.0, 0.0, self._yaw, float(self.params["ATT_THR_DEF"]))
            )
            return
        if self._carrot is None:
            self._carrot = self.fc.state.position
        self._update_goal(t_us, dt)
        speed_up = float(self.params["CMD_SPEED_UP"])
        speed_dn = float(self.params["CMD_LAND_SPEED"] if self._landing_now() else self.params["CMD_SPEED_DN"])
        self._carrot, vel = step_toward(self._carrot, self._goal, dt, self._speed_xy, speed_up, speed_dn)
        self.setpoint = PositionSetpoint(t_us, self._carrot, vel, self._yaw)
        self.fc.set_position_setpoint(self.setpoint)
        self._detect_landing(t_us)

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
        self.fc.set_position_setpoint(None)
        self.setpoint = None
        self._carrot = None

    def _hold_here(self) -> None:
        st = self.fc.state
        self._carrot = st.position
        self._goal = st.position

    def _start_executor(self, first: int) -> None:
        self.executor = MissionExecutor(self.mission, self.origin, self.home)
        self.executor.start(first, self.fc.state.position)
        self._next_item = 1
        self._drain_executor()

    def _update_goal(self, t_us: int, dt: float) -> None:
        pos = self.fc.state.position
        radius = float(self.params["CMD_WP_RADIUS"])
        if self.mode is Mode.GUIDED:
            if self._velocity is not None:
                if t_us > self._velocity_until:
                    self._velocity = None
                    self._goal = self._carrot
                else:  # the carrot advances at the commanded velocity (within the speed limits)
                    v, c = self._velocity, self._carrot
                    self._goal = (c[0] + v[0] * dt, c[1] + v[1] * dt, c[2] + v[2] * dt)
            if self.taking_off and abs(pos[2] - self._goal[2]) < radius:
                self.taking_off = False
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

    def _fly_leg(self, leg: Leg, pos: Vec3, radius: float) -> None:
        if leg.kind == "rtl":
            self._rtl(pos, radius)
        elif leg.kind == "land":
            self._goal = (leg.target[0], leg.target[1], self.home[2] + LAND_PUSH_M)
        else:
            self._goal = leg.target

    def _rtl(self, pos: Vec3, radius: float) -> None:
        """Climb to at least CMD_RTL_ALT above home, fly home at that height, then land."""
        if self._rtl_z is None:
            self._rtl_z = min(pos[2], self.home[2] - float(self.params["CMD_RTL_ALT"]))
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
        return leg is not None and (leg.kind == "land" or (leg.kind == "rtl" and self._rtl_phase == 2))

    def _detect_landing(self, t_us: int) -> None:
        if self.landed and self.home[2] - self.fc.state.position[2] > 2 * ON_GROUND_ALT_M:
            self.landed = False  # climbed away in a position mode (GUIDED goto, AUTO) without a take-off command
        if not (self._landing_now() and self._resting()):
            self._ground_since = None
            return
        if self._ground_since is None:
            self._ground_since = t_us
            self.landed = True  # touchdown; the motors stop after CMD_DISARM_DLY
        if t_us - self._ground_since >= float(self.params["CMD_DISARM_DLY"]) * 1e6:
            if self.mode is Mode.AUTO and self.executor is not None:
                self.executor.update(t_us, self.fc.state.position, True, float(self.params["CMD_WP_RADIUS"]))
                self._drain_executor()
            self._disarm("Landed: disarming")

    def _disarm(self, text: str) -> None:
        self.fc.set_armed(False)
        self._release_position()
        self.taking_off = False
        self._ground_since = None
        self._rtl_z = None
        self._say(6, text)

    def _drain_executor(self) -> None:
        ex = self.executor
        for event in ex.events:
            kind = event[0]
            if kind == "reached":
                self.reached.append(event[1])
                self._say(6, f"Reached command #{event[1]}")
            elif kind == "speed":
                self._speed_xy = float(event[1])
            elif kind == "param":
                self._mission_param(event[1], event[2])
            elif kind == "complete":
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
        for severity, text, mode in self.failsafes.check(t_us, in_flight, self.mode is not Mode.STABILIZE):
            self._say(severity, text)
            if mode is not None:
                self._enter(mode)

    def mocap_fresh(self) -> bool:
        return self.failsafes.mocap_fresh(self._t_us)

    def _require_guided_flight(self) -> None:
        if self.mode is not Mode.GUIDED:
            raise CommandRefused("set-point needs GUIDED")
        if not self.fc.armed:
            raise CommandRefused("set-point: not armed", temporary=True)

    def _check_reachable(self, ned: Vec3) -> None:
        if not all(math.isfinite(v) for v in ned):
            raise CommandRefused("position not finite")
        if distance(ned, self.home) > float(self.params["CMD_MAX_DIST"]):
            raise CommandRefused(f"position more than CMD_MAX_DIST={self.params['CMD_MAX_DIST']} m from home")

    def _say(self, severity: int, text: str) -> None:
        self.texts.append((severity, text))
