"""The vehicle's health, once per outer frame: what each detector newly found, the STATUSTEXT that
announces it, the failsafe mode it asks for, and the SYS_STATUS health bits it clears.

    h = VehicleHealth(params, vehicle, n_rotors, signing)
    h.on_power(sample)                       # battery: charge counted, low verdict
    h.mocap_verdict(sample, predicted, slack) -> int   # the frame gate (jumps, freezes, re-acquire:
                                             # flightstack/health/mocap.py)
    h.gcs_heartbeat(t_us, signed) -> bool    # the link monitor (signing-aware)
    h.step(t_us, lc_verdicts, position, home, in_flight, landing) -> list[Event]
    h.fence_zones = fence.Zones(...)         # set by a fence upload (flightstack/health/fence.py)

Actions are the fault manager's table (flightstack/health/faults.py vehicle_mode), as ArduCopter
takes them: a load-cell fault puts that rotor into bypass and the vehicle flies on (announced, no
mode change); a dead motor -> LAND (quad); low battery -> BATT_FS_LOW_ACT (0 warn, 1 LAND, 2 RTL);
a new fence breach -> FENCE_ACTION (ArduCopter's fence_check: 0 report, 1 and 3 RTL, 2 and 5 LAND,
4 BRAKE; SmartRTL does not exist here, so 3 and 5 take ArduCopter's fallback; LAND when more than 100 m outside; a lasting altitude or circle breach
counts again 20 m further out, AC_Fence's backup fences). Every event is kept with its time in `log` (the SITL writes it to
the ULog; the STATUSTEXT goes to the tlog).
"""

from __future__ import annotations

from typing import Sequence

from pymavlink.dialects.v20 import ardupilotmega as mav

from flightstack.commander.modes import Mode
from flightstack.health import fence
from flightstack.health.faults import vehicle_mode, verdict_kind
from flightstack.health import loadcell as lc
from flightstack.health.battery import BatteryMonitor
from flightstack.health.link import GcsLinkMonitor
from flightstack.health.mocap import MocapGate
from flightstack.params import ParamTable
from flightstack.types import MocapSample, PowerSample, Vec3

Event = tuple[int, str, Mode | None]  # (MAV_SEVERITY, text, mode to enter or None)
CRITICAL, WARNING, INFO = 2, 4, 6


class VehicleHealth:
    def __init__(self, params: ParamTable, vehicle: str, n_rotors: int, signing: bool = False) -> None:
        self.params = params
        self.vehicle = vehicle
        self.battery = BatteryMonitor(params)
        self.gate = MocapGate(float(params["EST_MOC_GATE"]), float(params["EST_MOC_RETRY"]))
        self.link = GcsLinkMonitor(signing)
        self.fence_zones = fence.Zones()
        self.fence_on = bool(params["FENCE_ENABLE"])  # MAV_CMD_DO_FENCE_ENABLE changes it, unsaved
        self.floor_on = False  # the ALT_MIN fence, armed once climbed FENCE_MARGIN above it
        self.breach_count = 0
        self.breach_t_us = 0  # when the present (or last) breach began
        self.avoiding = False  # avoidance capped the last velocity command (FENCE_STATUS mitigation)
        self._backup: dict[int, float] = {}  # fence bit -> its backup line (height or distance, m)
        self.fence_recovery: Mode | None = None  # the mode a fence action chose, until the breach clears
        self.margin_breached = 0  # FENCE_TYPE bits whose margin the vehicle is in (not past the fence)
        self._margin_said_us = -(10 ** 12)
        self.lc_faults: list[int] = [lc.OK] * n_rotors  # verdicts announced so far
        self.motor_failed = [False] * n_rotors
        self.battery_low_handled = False
        self.breached = 0  # FENCE_TYPE bits breached now
        self.log: list[tuple[int, int, str]] = []  # (t_us, severity, text) of every event
        params.subscribe(self._on_param)

    def _on_param(self, name: str, value) -> None:
        if name == "FLT_CLEAR":  # accepted (disarmed): the controller forgot every verdict, so do we
            self.lc_faults = [lc.OK] * len(self.lc_faults)
            self.motor_failed = [False] * len(self.motor_failed)
        elif name == "EST_MOC_GATE":
            self.gate.gate_m = float(value)
        elif name == "EST_MOC_RETRY":
            self.gate.retry_s = float(value)
        elif name == "FENCE_ENABLE":
            self.fence_on = bool(value)

    # -- inputs ------------------------------------------------------------------------------------
    def on_power(self, s: PowerSample) -> None:
        self.battery.count(s)

    def mocap_verdict(self, s: MocapSample, predicted: Vec3 | None, slack_m: float = 0.0) -> int:
        """The gate's verdict on frame s against the estimate's position `predicted`. A rig has no
        position estimate (the outer path fuses mocap on the quad only: its estimate stays at the
        origin), so there is nothing to judge a frame against: judged as on the ground. Judged
        against that origin, every armed frame of a rig standing 0.6 m up was a jump, until the
        retry time re-acquired it (the rig trials' 'Mocap re-acquired' at arming + EST_MOC_RETRY)."""
        return self.gate.check(s, predicted if self.vehicle == "quad" else None, slack_m)

    def gcs_heartbeat(self, t_us: int, signed: bool) -> bool:
        return self.link.heartbeat(t_us, signed)

    # -- the frame ---------------------------------------------------------------------------------
    def step(self, t_us: int, lc_verdicts: Sequence[tuple[int, int]], position: Vec3, home: Vec3,
             in_flight: bool, landing: bool = False) -> list[Event]:
        """Events for this frame. lc_verdicts: per rotor (code, detection time us) of the load-cell
        detector, or () when no code differs from `lc_faults` (those announced: nothing to check); position/home NED m; in_flight: armed and off the ground (a quad); landing: a
        landing is under way (the ALT_MIN fence is off then, as ArduCopter's auto-disable)."""
        self.avoiding = False  # until a velocity command is capped this frame
        events = self._loadcells(t_us, lc_verdicts)
        events += self._battery(in_flight)
        events += self._fence(t_us, position, home, in_flight, landing)
        if events:
            self.log += [(t_us, sev, text) for sev, text, _ in events]
        return events

    def _loadcells(self, t_us: int, verdicts: Sequence[tuple[int, int]]) -> list[Event]:
        events: list[Event] = []
        for rotor, (code, t_det) in enumerate(verdicts):
            if code == self.lc_faults[rotor]:
                continue
            self.lc_faults[rotor] = code
            late_ms = (t_us - t_det) / 1000.0
            mode = vehicle_mode(verdict_kind(code), self.params, self.vehicle)
            if code == lc.MOTOR:
                self.motor_failed[rotor] = True
                events.append((CRITICAL, f"Motor {rotor} failed: no thrust; {'landing' if mode else 'rig'}", mode))
            else:
                events.append((CRITICAL, f"Load cell {rotor} {lc.NAMES[code]}: rotor {rotor} in bypass "
                                         f"(detected at t_us={t_det}, {late_ms:.0f} ms ago)", mode))
        return events

    def _battery(self, in_flight: bool) -> list[Event]:
        if self.battery_low_handled or not self.battery.low:  # checked every frame: no state built
            return []
        st = self.battery.state
        self.battery_low_handled = True
        mode = vehicle_mode("battery", self.params, self.vehicle) if in_flight else None
        what = f": {mode.name}" if mode else ""
        return [(CRITICAL, f"Battery failsafe{what}: {st.low_reason}", mode)]

    def fence_config(self) -> fence.FenceConfig:
        p = self.params
        return fence.FenceConfig(int(p["FENCE_TYPE"]), float(p["FENCE_RADIUS"]), float(p["FENCE_ALT_MAX"]),
                                 float(p["FENCE_ALT_MIN"]), float(p["FENCE_MARGIN"]), int(p["FENCE_OPTIONS"]))

    def fence_present(self) -> int:
        """FENCE_TYPE bits of the fences that exist (the polygon bit only with zones uploaded)."""
        present = fence.ALT_MAX | fence.CIRCLE | fence.ALT_MIN | (fence.POLYGON if self.fence_zones else 0)
        return int(self.params["FENCE_TYPE"]) & present

    def fence_breaches(self, position: Vec3, home: Vec3) -> int:
        """FENCE_TYPE bits `position` breaches (0 with the fence off): for GUIDED destinations too
        (ArduCopter's check_destination_within_fence: no margin)."""
        if not self.fence_on:
            return 0
        return fence.breaches(position, home, self.fence_config(), self.fence_zones, self.floor_on)

    def avoid_velocity(self, position: Vec3, velocity: Vec3, home: Vec3) -> Vec3:
        """AC_Avoid on a velocity command (GUIDED velocity, LOITER sticks): stop FENCE_MARGIN inside."""
        p = self.params
        limited = velocity
        if self.fence_on and int(p["AVOID_ENABLE"]) & 1:
            limited = fence.limit_velocity(position, velocity, home, self.fence_config(), self.fence_zones,
                                           float(p["POS_XY_P"]), float(p["CMD_ACCEL_XY"]), float(p["POS_Z_P"]),
                                           float(p["CMD_ACCEL_Z"]))
        self.avoiding = limited != velocity
        return limited

    def fence_prearm(self, position: Vec3) -> str | None:
        """AC_Fence::pre_arm_check's refusals (home is set where the vehicle arms, so only the
        uploaded zones can be breached there)."""
        if not self.fence_on:
            return None
        cfg = self.fence_config()
        if not self.fence_present():
            return "Fences enabled, but none selected"
        if cfg.types & fence.POLYGON and any(c.inclusion and c.radius < cfg.margin for c in self.fence_zones.circles):
            return "Polygon fence margin is greater than inclusion circle radius"
        if cfg.types & fence.CIRCLE and cfg.radius < cfg.margin:
            return "Circle FENCE_MARGIN is greater than FENCE_RADIUS"
        bits = fence.breaches(position, position, cfg, self.fence_zones)
        if bits:
            return f"Vehicle breaching {fence.describe(bits)}"
        if cfg.alt_max < cfg.alt_min:
            return "FENCE_ALT_MAX < FENCE_ALT_MIN"
        if cfg.alt_max - cfg.alt_min <= 2.0 * cfg.margin:
            return "FENCE_MARGIN too big"
        return None

    def _fence(self, t_us: int, position: Vec3, home: Vec3, in_flight: bool, landing: bool) -> list[Event]:
        if not self.fence_on:
            self._fence_off()
            return []
        cfg = self.fence_config()
        height = home[2] - position[2]
        if landing or not in_flight:
            self.floor_on = False
        elif cfg.types & fence.ALT_MIN and height >= cfg.alt_min + cfg.margin:
            self.floor_on = True
        bits = self.fence_breaches(position, home)
        margin_events = self._margins(t_us, position, home, cfg)
        self._backup = {b: v for b, v in self._backup.items() if bits & b}  # a cleared breach drops its line
        new = (bits & ~self.breached) | fence.backup_breaches(position, home, self._backup)
        self._backup.update(fence.new_backups(position, home, new))
        was, self.breached = self.breached, bits
        if new and not was:
            self.breach_t_us = t_us
        self.breach_count += bin(new).count("1")
        if was and not bits:
            self.fence_recovery = None
            return margin_events + [(INFO, "Fence breach cleared", None)]
        if not new or not in_flight:
            return margin_events
        mode = vehicle_mode("fence", self.params, self.vehicle)
        if mode is not None and fence.breach_distance(position, home, cfg, self.fence_zones, new) > fence.GIVE_UP_M:
            mode = Mode.LAND  # ArduCopter: too far outside to fly back
        what = f": {mode.name}" if mode else ""
        self.fence_recovery = mode or self.fence_recovery
        return margin_events + [(CRITICAL, f"Fence breach ({fence.describe(new)}){what}", mode)]

    def _fence_off(self) -> None:
        """The fence switched off: its breaches are forgotten (AC_Fence::enable(false))."""
        self.breached, self.floor_on, self._backup, self.fence_recovery = 0, False, {}, None

    def held(self) -> None:
        """What `step` leaves of a frame with the fence off and nothing to announce (the frames a
        compiled hold flies, flightstack/commander/hold.py)."""
        self.avoiding = False
        self._fence_off()

    def _margins(self, t_us: int, position: Vec3, home: Vec3, cfg: fence.FenceConfig) -> list[Event]:
        """FENCE_OPTIONS bit 2: "Circle fence in 0.4m" on entering a fence's margin and every
        1/FENCE_NTF_FREQ s while in it (0: only on entering), "... cleared margin breach" on leaving
        (AC_Fence::record_margin_breach / clear_margin_breach)."""
        if not cfg.options & fence.NOTIFY_MARGIN:
            self.margin_breached = 0
            return []
        inside = fence.clearances(position, home, cfg, self.fence_zones, self.floor_on)
        bits = sum(b for b, d in inside.items() if 0.0 <= d < cfg.margin)
        fresh, gone = bits & ~self.margin_breached, self.margin_breached & ~bits
        self.margin_breached = bits
        events: list[Event] = [(5, f"{fence.describe(gone)} cleared margin breach", None)] if gone else []
        freq = float(self.params["FENCE_NTF_FREQ"])
        due = freq > 0.0 and t_us - self._margin_said_us >= 1e6 / freq
        if bits and (fresh or due):
            self._margin_said_us = t_us
            nearest = min(inside[b] for b in inside if bits & b)
            events.append((5, f"{fence.describe(bits)} in {nearest:.1f}m", None))
        return events

    # -- telemetry ---------------------------------------------------------------------------------
    def clear_health_bits(self, health: int) -> int:
        """SYS_STATUS onboard_control_sensors_health with the bits of this module's findings cleared."""
        if any(code not in (lc.OK, lc.MOTOR) for code in self.lc_faults):
            health &= ~mav.MAV_SYS_STATUS_SENSOR_PROPULSION
        if any(self.motor_failed):
            health &= ~mav.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
        if self.battery.state.low:
            health &= ~mav.MAV_SYS_STATUS_SENSOR_BATTERY
        if self.breached:
            health &= ~mav.MAV_SYS_STATUS_GEOFENCE
        return health
