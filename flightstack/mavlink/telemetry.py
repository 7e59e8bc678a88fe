"""Telemetry messages built from the flight stack's own estimate (never the simulator's truth).

Per-rotor telemetry goes out as NAMED_VALUE_FLOAT, one message per rotor and signal:
`THR<i>` measured (filtered load-cell) thrust in N, `TGT<i>` thrust target in N, `MOT<i>` motor
command 0..1; TEL_ROTOR_SET chooses which of the three sets (default all). NAMED_VALUE_FLOAT is
what MAVProxy's `graph NAMED_VALUE_FLOAT[THR0].value` and QGroundControl's MAVLink Inspector plot
per name, and any pymavlink script reads; its stream rate is set like any other with
SET_MESSAGE_INTERVAL(251).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Callable

from pymavlink.dialects.v20 import ardupilotmega as mav

from flightstack import __version__
from flightstack.commander.commander import Commander
from flightstack.commander.modes import RIG_VEHICLES, Mode
from flightstack.health import fence
from flightstack.mavlink import codec
from flightstack.mavlink.rc import RcInput
from flightstack.mavlink.telemetry_params import ROTOR_SETS
from flightstack.types import PowerSample, Vec3

RIG_SENSORS = (
    mav.MAV_SYS_STATUS_SENSOR_3D_GYRO | mav.MAV_SYS_STATUS_SENSOR_3D_ACCEL
    | mav.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL | mav.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
    | mav.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS | mav.MAV_SYS_STATUS_SENSOR_BATTERY
    | mav.MAV_SYS_STATUS_SENSOR_PROPULSION | mav.MAV_SYS_STATUS_PREARM_CHECK
)
# the quad also has the mocap position (as a vision sensor) and the position-holding loops
QUAD_SENSORS = (
    RIG_SENSORS | mav.MAV_SYS_STATUS_SENSOR_VISION_POSITION | mav.MAV_SYS_STATUS_SENSOR_YAW_POSITION
    | mav.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL | mav.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
)
EKF_GOOD = (
    mav.EKF_ATTITUDE | mav.EKF_VELOCITY_HORIZ | mav.EKF_VELOCITY_VERT | mav.EKF_POS_HORIZ_REL
    | mav.EKF_POS_HORIZ_ABS | mav.EKF_POS_VERT_ABS | mav.EKF_PRED_POS_HORIZ_REL | mav.EKF_PRED_POS_HORIZ_ABS
)
EKF_POS_GATE = 5.0  # innovation gate in standard deviations (ArduPilot EK3_POS_I_GATE default 500 = 5 sigma)
PWM_MIN, PWM_MAX = 1000, 2000  # motor output range (ArduCopter MOT_PWM_MIN/MAX as SITL runs them)
NO_MISSION = 65535  # MISSION_CURRENT.total with no mission (MAVLink spec)
MISSION_STATES = {
    "none": mav.MISSION_STATE_NO_MISSION, "not_started": mav.MISSION_STATE_NOT_STARTED,
    "active": mav.MISSION_STATE_ACTIVE, "complete": mav.MISSION_STATE_COMPLETE,
}
CAPABILITIES = (
    mav.MAV_PROTOCOL_CAPABILITY_MISSION_INT | mav.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | mav.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT | mav.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    | mav.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
    | mav.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
    | mav.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST
)


@dataclass(frozen=True, slots=True)
class RotorTelemetry:
    measured: tuple[float, ...]  # N
    target: tuple[float, ...]  # N
    command: tuple[float, ...]  # 0..1


def euler_to_quat(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """(w, x, y, z) of the ZYX (yaw, pitch, roll) rotation body -> NED."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy)


_IGNORE_ACCEL = (mav.POSITION_TARGET_TYPEMASK_AX_IGNORE | mav.POSITION_TARGET_TYPEMASK_AY_IGNORE
                 | mav.POSITION_TARGET_TYPEMASK_AZ_IGNORE | mav.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE)
_NVF = mav.MAVLink_named_value_float_message


@functools.cache
def _name(prefix: str, rotor: int) -> bytes:
    return f"{prefix}{rotor}".encode()


def _i16(v: float) -> int:
    return int(max(-32767, min(32767, round(v))))


class TelemetryBuilder:
    """Builds each telemetry message by name from the controller, commander and power readings."""

    def __init__(self, fc, commander: Commander, rotors: Callable[[], RotorTelemetry], rc: RcInput) -> None:
        self.fc = fc
        self.cmd = commander
        self.rotors = rotors
        self.rc = rc
        self.power: PowerSample | None = None
        self.innovation: Vec3 = (0.0, 0.0, 0.0)  # last mocap position minus the estimate before it, m
        # the estimate a frame's streams are built from, read once for all of them (Endpoint.send_telemetry
        # sets it for their duration); None: each builder reads the controller's state
        self.frame_state = None
        self.sensors = RIG_SENSORS if commander.vehicle in RIG_VEHICLES else QUAD_SENSORS
        self._builders = {
            "HEARTBEAT": self.heartbeat, "SYS_STATUS": self.sys_status, "BATTERY_STATUS": self.battery_status,
            "EXTENDED_SYS_STATE": self.extended_sys_state, "ATTITUDE": self.attitude,
            "ATTITUDE_QUATERNION": self.attitude_quaternion,
            "GLOBAL_POSITION_INT": self.global_position_int, "VFR_HUD": self.vfr_hud,
            "MISSION_CURRENT": self.mission_current,
            "HOME_POSITION": self.home_position, "AUTOPILOT_VERSION": self.autopilot_version,
            "GPS_RAW_INT": self.gps_raw_int,
            "EKF_STATUS_REPORT": self.ekf_status_report, "SERVO_OUTPUT_RAW": self.servo_output_raw,
            "RC_CHANNELS": self.rc.rc_channels, "FENCE_STATUS": self.fence_status,
        }
        # the hot messages (codec.FIELDS) as payloads: (message class, values in wire order)
        self._payloads = {
            "ATTITUDE": self.attitude, "LOCAL_POSITION_NED": self.local_position_ned,
            "NAMED_VALUE_FLOAT": self.rotor_values, "POSITION_TARGET_LOCAL_NED": self.position_target,
        }

    def can_build(self, name: str) -> bool:
        return name in self._builders or name in self._payloads

    def build(self, name: str, t_us: int) -> list:
        """The message(s) for `name` now (a list: per-rotor telemetry is several messages)."""
        payloads = self._payloads.get(name)
        if payloads is not None:
            return [codec.message(kind, values) for kind, values in payloads(t_us)]
        out = self._builders[name](t_us)
        return out if isinstance(out, list) else [out]

    def payloads(self, name: str, t_us: int) -> list | None:
        """`build`'s messages for a hot one as (message class, payload values in wire order), which
        codec.pack_values packs without a message object (a hundred a simulated second each); None
        for the others."""
        payloads = self._payloads.get(name)
        return None if payloads is None else payloads(t_us)

    def _state(self):
        s = self.frame_state
        return s if s is not None else self.fc.state

    # -- messages ----------------------------------------------------------------------------------
    def heartbeat(self, t_us: int):
        armed = self.fc.armed
        base = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (mav.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0)
        status = mav.MAV_STATE_ACTIVE if armed else mav.MAV_STATE_STANDBY
        return mav.MAVLink_heartbeat_message(
            # the rigs identify as copters too: that is the identity every client can fly
            mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_ARDUPILOTMEGA, base, int(self.cmd.mode), status, 3
        )

    def sys_status(self, t_us: int):
        # GEOFENCE as ArduPilot's AC_Fence::sys_status_*: present with a fence configured in FENCE_TYPE,
        # enabled when on with an action, healthy unless breached (MAVProxy says "fence breach" on a
        # clear bit), as the battery, propulsion and motor bits on their faults
        health = self.sensors | mav.MAV_SYS_STATUS_GEOFENCE
        if not self.cmd.mocap_fresh():
            health &= ~mav.MAV_SYS_STATUS_SENSOR_VISION_POSITION
        if not all(self.cmd.loadcells_ok):
            health &= ~mav.MAV_SYS_STATUS_SENSOR_PROPULSION
        # armed, the checks have passed (ArduPilot reports them so in flight, whatever the mode)
        if not self.fc.armed and self.cmd.prearm_problem() is not None:
            health &= ~mav.MAV_SYS_STATUS_PREARM_CHECK
        if self.power is None:
            health &= ~mav.MAV_SYS_STATUS_SENSOR_BATTERY
        health = self.cmd.health.clear_health_bits(health)
        fence_bit = mav.MAV_SYS_STATUS_GEOFENCE if self.cmd.health.fence_present() else 0
        present = self.sensors | fence_bit
        fence_on = self.cmd.health.fence_on and int(self.cmd.params["FENCE_ACTION"]) != 0
        enabled = self.sensors | (fence_bit if fence_on else 0)
        mv, ca = self._power_units()
        return mav.MAVLink_sys_status_message(
            present, enabled, health & (self.sensors | mav.MAV_SYS_STATUS_GEOFENCE), 0, mv, ca,
            self.cmd.health.battery.state.remaining_pct, 0, 0, 0, 0, 0, 0
        )

    def fence_status(self, t_us: int) -> list:
        """ArduPilot's: only while a fence is on; breach type boundary over max over min altitude;
        mitigation VEL_LIMIT while avoidance is capping a velocity."""
        h = self.cmd.health
        if not (h.fence_on and h.fence_present()):
            return []
        kind = mav.FENCE_BREACH_NONE
        for bits, k in ((fence.ALT_MIN, mav.FENCE_BREACH_MINALT), (fence.ALT_MAX, mav.FENCE_BREACH_MAXALT),
                        (fence.CIRCLE | fence.POLYGON, mav.FENCE_BREACH_BOUNDARY)):
            if h.breached & bits:
                kind = k
        mitigation = mav.FENCE_MITIGATE_VEL_LIMIT if h.avoiding else mav.FENCE_MITIGATE_NONE
        return [mav.MAVLink_fence_status_message(int(h.breached != 0), min(h.breach_count, 65535), kind,
                                                 h.breach_t_us // 1000, mitigation)]

    def _power_units(self) -> tuple[int, int]:
        if self.power is None:
            return 65535, -1
        mv = int(min(65534, max(0, round(self.power.voltage * 1000))))
        return mv, _i16(self.power.current * 100)

    def battery_status(self, t_us: int):
        mv, ca = self._power_units()
        cells = [mv] + [65535] * 9
        b = self.cmd.health.battery.state  # charge counted from the current, remaining of BATT_CAPACITY
        return mav.MAVLink_battery_status_message(
            0, mav.MAV_BATTERY_FUNCTION_ALL, mav.MAV_BATTERY_TYPE_LIPO, 32767, cells, ca, int(round(b.consumed_mah)),
            -1, b.remaining_pct
        )

    def extended_sys_state(self, t_us: int):
        return mav.MAVLink_extended_sys_state_message(mav.MAV_VTOL_STATE_UNDEFINED, self.landed_state())

    def landed_state(self) -> int:
        if not self.fc.armed or self.cmd.on_ground() and not self.cmd.taking_off:
            return mav.MAV_LANDED_STATE_ON_GROUND
        if self.cmd.taking_off:
            return mav.MAV_LANDED_STATE_TAKEOFF
        if self.cmd.landing():
            return mav.MAV_LANDED_STATE_LANDING
        return mav.MAV_LANDED_STATE_IN_AIR

    def attitude(self, t_us: int) -> list:
        s = self._state()
        return [(mav.MAVLink_attitude_message, (t_us // 1000, s.roll, s.pitch, s.yaw, *s.rates))]

    def attitude_quaternion(self, t_us: int):
        s = self._state()
        return mav.MAVLink_attitude_quaternion_message(
            t_us // 1000, *euler_to_quat(s.roll, s.pitch, s.yaw), *s.rates, [0.0, 0.0, 0.0, 0.0]
        )

    def local_position_ned(self, t_us: int) -> list:
        s = self._state()
        return [(mav.MAVLink_local_position_ned_message, (t_us // 1000, *s.position, *s.velocity))]

    def global_position_int(self, t_us: int):
        s = self._state()
        lat, lon, alt = self.cmd.origin.to_global(s.position)
        rel = self.cmd.home[2] - s.position[2]
        vx, vy, vz = (_i16(v * 100) for v in s.velocity)
        hdg = int(round(math.degrees(s.yaw) * 100)) % 36000
        return mav.MAVLink_global_position_int_message(
            t_us // 1000, int(round(lat * 1e7)), int(round(lon * 1e7)), int(round(alt * 1000)),
            int(round(rel * 1000)), vx, vy, vz, hdg
        )

    def vfr_hud(self, t_us: int):
        s = self._state()
        ground = math.hypot(s.velocity[0], s.velocity[1])
        _, _, alt = self.cmd.origin.to_global(s.position)
        cmd = self.rotors().command
        throttle = int(round(100 * sum(cmd) / len(cmd))) if cmd else 0
        heading = int(round(math.degrees(s.yaw))) % 360
        return mav.MAVLink_vfr_hud_message(ground, ground, heading, throttle, alt, -s.velocity[2])

    def mission_current(self, t_us: int):
        state = self.cmd.mission_state()
        total = NO_MISSION if state == "none" else len(self.cmd.mission) - 1  # home is not counted
        seq = 0 if state == "none" else self.cmd.current_item
        return mav.MAVLink_mission_current_message(seq, total, MISSION_STATES[state], int(self.cmd.mode is Mode.AUTO))

    def gps_raw_int(self, t_us: int):
        """The motion-capture position as the vehicle's position fix: 3D while mocap is fresh (the
        rigs have none). Accuracies are unknown (UINT16_MAX), as the spec allows."""
        s = self._state()
        fix = mav.GPS_FIX_TYPE_3D_FIX if self.cmd.mocap_fresh() else mav.GPS_FIX_TYPE_NO_FIX
        lat, lon, alt = self.cmd.origin.to_global(s.position)
        ground = math.hypot(s.velocity[0], s.velocity[1])
        cog = int(round(math.degrees(math.atan2(s.velocity[1], s.velocity[0])) * 100)) % 36000 if ground > 0.05 else 65535
        return mav.MAVLink_gps_raw_int_message(
            t_us, fix, int(round(lat * 1e7)), int(round(lon * 1e7)), int(round(alt * 1000)),
            65535, 65535, int(min(65534, round(ground * 100))), cog, 255
        )

    def ekf_status_report(self, t_us: int):
        """Position flags good while mocap is fresh; the position 'variances' are ArduPilot's test
        ratios: the last mocap innovation over EKF_POS_GATE standard deviations of EST_MOC_STD, squared.
        No velocity or compass measurement exists: those ratios are 0."""
        fresh = self.cmd.mocap_fresh() and self.cmd.vehicle not in RIG_VEHICLES
        flags = EKF_GOOD if fresh else mav.EKF_ATTITUDE | mav.EKF_CONST_POS_MODE
        gate = EKF_POS_GATE * float(self.cmd.params["EST_MOC_STD"])
        dx, dy, dz = self.innovation
        return mav.MAVLink_ekf_status_report_message(
            flags, 0.0, (math.hypot(dx, dy) / gate) ** 2, (dz / gate) ** 2, 0.0, 0.0
        )

    def servo_output_raw(self, t_us: int):
        """Motor commands as PWM on outputs 1.. (ArduCopter's motor order, rotor i on output i + 1)."""
        pwm = [int(round(PWM_MIN + (PWM_MAX - PWM_MIN) * min(max(c, 0.0), 1.0))) for c in self.rotors().command]
        pwm += [0] * (16 - len(pwm))
        return mav.MAVLink_servo_output_raw_message(t_us & 0xFFFFFFFF, 0, *pwm)

    def position_target(self, t_us: int) -> list:
        sp = self.cmd.setpoint
        if sp is None:
            return []
        return [(mav.MAVLink_position_target_local_ned_message,
                 (t_us // 1000, *sp.position, *sp.velocity, 0.0, 0.0, 0.0, sp.yaw, 0.0, _IGNORE_ACCEL, mav.MAV_FRAME_LOCAL_NED))]

    def home_position(self, t_us: int):
        home = self.cmd.home
        lat, lon, alt = self.cmd.origin.to_global(home)
        return mav.MAVLink_home_position_message(
            int(round(lat * 1e7)), int(round(lon * 1e7)), int(round(alt * 1000)), *home,
            [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, t_us
        )

    def autopilot_version(self, t_us: int):
        major, minor, patch = (int(p) for p in __version__.split(".")[:3])
        sw = (major << 24) | (minor << 16) | (patch << 8) | mav.FIRMWARE_VERSION_TYPE_DEV
        return mav.MAVLink_autopilot_version_message(CAPABILITIES, sw, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, 0)

    def rotor_values(self, t_us: int) -> list:
        """The per-rotor sets TEL_ROTOR_SET selects (telemetry_params.ROTOR_SETS, bit by bit)."""
        r = self.rotors()
        ms = t_us // 1000
        chosen = int(self.cmd.params["TEL_ROTOR_SET"])
        out = []
        for bit, (prefix, values) in enumerate(zip(ROTOR_SETS, (r.measured, r.target, r.command))):
            if chosen >> bit & 1:
                out.extend((_NVF, (ms, float(v), _name(prefix, i))) for i, v in enumerate(values))
        return out
