"""The on-board ULog of one vehicle: PX4's standard topics where they apply, the load-cell topics of
our own, every STATUSTEXT as a logged message, all parameters and their changes.

    log = FlightLog(path, t_us, vehicle, n_rotors, origin, preflight_ok)
    log.param(name, value)            all parameters, then log.start(), then each change
    log.now_us = t                    the frame being run (samples delivered now are stamped with it)
    log.on_imu(s); log.on_mocap(s); log.on_power(s); log.on_loadcell(s)   each sample as delivered
    log.imu(...); log.mocap(...); log.power(...); log.loadcell(...)       the same from its values
    log.frame(t_us, state, signals, setpoint, mode, armed, position_valid, pos_var)  once per 10 ms frame
    log.text(t_us, severity, text)    a STATUSTEXT (MAV_SEVERITY = syslog = ULog log level)
    log.flush(); log.close()

Topics and rates (PX4's logger intervals in logged_topics.cpp where it has one; ours run faster
where the paper's 100 Hz analysis needs it):
- sensor_combined: every IMU sample (100 Hz), the BNO055's rates and specific force;
- vehicle_attitude: every IMU sample, the fused attitude as q (body FRD -> NED);
- vehicle_angular_velocity: every IMU sample, its body rates (FRD, rad/s; the derivative is not
  computed: NaN);
- vehicle_visual_odometry: every motion-capture sample (120 Hz): position and q in NED,
  timestamp_sample = the exposure time; velocity and variances unknown (NaN);
- vehicle_local_position, vehicle_local_position_setpoint, actuator_outputs, loop_signals: every
  frame (100 Hz). Position and velocity are the Kalman estimate (valid while motion capture is
  fresh; never on a rig, which has no position); acceleration and error estimates are not
  computed (NaN); the NED origin is --home. The set-point is all NaN (PX4: not controlled) without
  a position set-point. actuator_outputs.output is the ESC command, PWM duty cycle 0..1;
- vehicle_attitude_setpoint, vehicle_rates_setpoint, vehicle_thrust_setpoint,
  vehicle_torque_setpoint, actuator_motors, estimator_status: every frame (100 Hz), what the outer
  step of that frame commanded (Flight Review's attitude, rate, actuator-control and estimator plots
  and its PID analysis read them):
  - the attitude set-point q_d is the attitude the loop steered to: the IMU attitude it used plus
    its angle error (LoopSignals.att_error);
  - the rate set-point: our attitude PID has no rate loop, its derivative acts on the gyro rate,
    P e + I - D w = D (P/D e - w) + I, which is a P attitude loop of gain P/D cascaded onto a P
    rate loop of gain D: the rate set-point is P/D e per axis (ATT_{R,P,Y}_P / _D; NaN where D = 0);
  - thrust (body z, up negative) is the collective over n MIX_T_MAX; torque is normalised by the
    torque whose differential spans the rotor range MIX_T_MAX - MIX_T_MIN from a middle collective
    (quad X: sqrt(2) MIX_ARM span about roll and pitch, 2 MIX_YAW_K span about yaw; see-saw MIX_ARM
    span, single rotor MIX_ARM span / 2 about pitch), NaN about an axis the vehicle cannot turn;
  - actuator_motors.control: the ESC commands (0..1; NaN past the rotor count); logging it is what
    makes Flight Review read the thrust and torque set-points (PX4's dynamic control allocation);
  - estimator_status: the Kalman filter's 1-sigma horizontal and vertical position accuracy (at its
    fusion horizon), the external-vision position and height bits of control_mode_flags while the
    motion capture is fused, and the legacy timeout flags (vel, pos, hgt) while it is not; the
    innovation test ratios and time slip are not computed (NaN, 0);
- battery_status: every 200 ms (PX4's interval), bus voltage and current, discharged_mah counted
  from the current; charge state unknown (-1, PX4's invalid value);
- vehicle_status: on every mode or arming change and every 500 ms; ArduCopter modes as PX4
  navigation states (NAV_STATE below); arming is always by command (latest_arming_reason 4), the
  disarming reason is not tracked (0);
- loadcell (ours): every ADC round (320 Hz), each rotor's raw tared thrust and health flag;
- loop_signals (ours): per rotor filtered thrust, target, throttle, feedback on; attitude error,
  torque, collective, position error.
"""

from __future__ import annotations

import os
import platform
import subprocess
from pathlib import Path
from typing import Callable

from flightstack import __version__
from flightstack.commander.geo import GeoOrigin
from flightstack.commander.modes import Mode, modes_for
from flightstack.logging import px4_topics as px4
from flightstack.logging.ulog import ULogWriter
from flightstack.mavlink.telemetry import euler_to_quat
from flightstack.types import ImuSample, LoadCellSample, MocapSample, PowerSample, PositionSetpoint, VehicleState

NAN, INF = float("nan"), float("inf")
BATTERY_INTERVAL_US = 200_000  # PX4 logger: add_topic_multi("battery_status", 200, 3)
STATUS_INTERVAL_US = 500_000  # chosen: 2 Hz between changes (every change is written at once)
# ArduCopter mode -> PX4 navigation state doing the same job (GUIDED: set-points from outside = OFFBOARD)
NAV_STATE = {
    Mode.STABILIZE: px4.NAV["STAB"], Mode.ALT_HOLD: px4.NAV["ALTCTL"], Mode.AUTO: px4.NAV["AUTO_MISSION"],
    Mode.GUIDED: px4.NAV["OFFBOARD"], Mode.LOITER: px4.NAV["POSCTL"], Mode.RTL: px4.NAV["AUTO_RTL"],
    Mode.LAND: px4.NAV["AUTO_LAND"], Mode.POSHOLD: px4.NAV["POSCTL"], Mode.BRAKE: px4.NAV["AUTO_LOITER"],
}
_NAN3, _NAN4 = (NAN,) * 3, (NAN,) * 4
MAV_TYPE_QUADROTOR = 2  # what the HEARTBEAT says, for the rigs too
SQRT2 = 2.0 ** 0.5


def _div(a: float, b: float) -> float:
    """a / b, NaN where b is 0 (a parameter set that leaves no scale)."""
    return a / b if b else NAN


def software_version() -> tuple[str, str]:
    """(git hash of the source tree, branch) when this file is tracked in a git checkout (not, say,
    an installed copy inside some other repository), else (package version, "")."""
    here = Path(__file__).resolve()

    def git(*args: str) -> str | None:
        try:
            out = subprocess.run(["git", "-C", str(here.parent), *args], capture_output=True, text=True, timeout=5)
        except (OSError, subprocess.TimeoutExpired):
            return None
        return out.stdout if out.returncode == 0 else None

    if git("ls-files", "--error-unmatch", here.name) is None:
        return __version__, ""
    lines = (git("rev-parse", "HEAD", "--abbrev-ref", "HEAD") or "").split()
    return (lines[0], lines[1]) if len(lines) == 2 else (__version__, "")


def release_number(version: str) -> int:
    """PX4's ver_sw_release: 0xAABBCCTT (major, minor, patch, type; 0 = development)."""
    parts = [int(p) if p.isdigit() else 0 for p in version.split(".")[:3]] + [0, 0, 0]
    return (parts[0] & 0xFF) << 24 | (parts[1] & 0xFF) << 16 | (parts[2] & 0xFF) << 8


def info(vehicle: str) -> dict:
    sha, branch = software_version()
    out: dict = {
        "sys_name": "flightstack", "ver_hw": f"SITL_{vehicle.upper().replace('-', '_')}", "ver_sw": sha,
        "ver_sw_release": ("uint32_t", release_number(__version__)),
        "sys_os_name": platform.system(), "sys_os_ver": platform.release(),
        "sys_toolchain": platform.python_implementation(), "sys_toolchain_ver": platform.python_version(),
    }
    if branch:
        out["ver_sw_branch"] = branch
    return out


class FlightLog:
    def __init__(self, path: str | os.PathLike, t_us: int, vehicle: str, n_rotors: int, origin: GeoOrigin,
                 preflight_ok: Callable[[], bool]) -> None:
        self.ulog = u = ULogWriter(path, t_us, info(vehicle))
        self.now_us = t_us
        self._preflight_ok = preflight_ok
        self._last_imu_us = 0
        self._last_power_us: int | None = None
        self._battery_due = t_us
        self._discharged_mah = 0.0
        self._status_due = t_us
        self._status_key: tuple | None = None
        self._mode_since = t_us
        self._armed_time = 0
        self._pad = (0.0,) * (16 - n_rotors)
        self._motor_pad = (NAN,) * (12 - n_rotors)
        self._vehicle = vehicle
        self._n = n_rotors
        self._p: dict[str, float] = {}  # the parameters, as logged: the set-points' gains and scales
        self._scales: tuple | None = None  # _setpoints' scales from _p, computed once per parameter change
        nav_mask = sum(1 << NAV_STATE[m] for m in modes_for(vehicle))

        def topic(name, fields, varying, **fixed):
            u.add_topic(name, *px4.split(fields, varying, **fixed))

        topic("sensor_combined", px4.SENSOR_COMBINED,
              ("gyro_rad", "gyro_integral_dt", "accelerometer_m_s2", "accelerometer_integral_dt"))
        topic("vehicle_attitude", px4.VEHICLE_ATTITUDE, ("timestamp_sample", "q"))
        topic("vehicle_angular_velocity", px4.VEHICLE_ANGULAR_VELOCITY, ("timestamp_sample", "xyz"),
              xyz_derivative=NAN)
        topic("vehicle_attitude_setpoint", px4.VEHICLE_ATTITUDE_SETPOINT, ("q_d", "thrust_body"))
        topic("vehicle_rates_setpoint", px4.VEHICLE_RATES_SETPOINT, ("roll", "pitch", "yaw", "thrust_body"))
        topic("vehicle_thrust_setpoint", px4.VEHICLE_THRUST_SETPOINT, ("timestamp_sample", "xyz"))
        topic("vehicle_torque_setpoint", px4.VEHICLE_TORQUE_SETPOINT, ("timestamp_sample", "xyz"),
              filtered_xyz=NAN, g1_term=NAN, g2_term=NAN, delta_xyz=NAN)
        topic("actuator_motors", px4.ACTUATOR_MOTORS, ("timestamp_sample", "control"))
        topic("estimator_status", px4.ESTIMATOR_STATUS,
              ("timestamp_sample", "control_mode_flags", "pos_horiz_accuracy", "pos_vert_accuracy", "timeout_flags"),
              output_tracking_error=NAN, hdg_test_ratio=NAN, vel_test_ratio=NAN, pos_test_ratio=NAN,
              hgt_test_ratio=NAN, tas_test_ratio=NAN, hagl_test_ratio=NAN, beta_test_ratio=NAN,
              mag_inclination_deg=NAN, mag_inclination_ref_deg=NAN, mag_strength_gs=NAN, mag_strength_ref_gs=NAN)
        topic("vehicle_visual_odometry", px4.VEHICLE_ODOMETRY, ("timestamp_sample", "position", "q"),
              pose_frame=px4.POSE_FRAME_NED, velocity_frame=px4.VELOCITY_FRAME_UNKNOWN, velocity=NAN,
              angular_velocity=NAN, position_variance=NAN, orientation_variance=NAN, velocity_variance=NAN)
        topic("vehicle_local_position", px4.VEHICLE_LOCAL_POSITION,
              ("timestamp_sample", "xy_valid", "z_valid", "v_xy_valid", "v_z_valid", "x", "y", "z",
               "vx", "vy", "vz", "z_deriv", "heading"),
              ax=NAN, ay=NAN, az=NAN, heading_var=NAN, unaided_heading=NAN, heading_good_for_control=True,
              tilt_var=NAN, xy_global=True, z_global=True, ref_timestamp=t_us, ref_lat=origin.lat_deg,
              ref_lon=origin.lon_deg, ref_alt=origin.alt_m, dist_bottom=NAN, dist_bottom_var=NAN,
              eph=NAN, epv=NAN, evh=NAN, evv=NAN, vxy_max=INF, vz_max=INF, hagl_min=INF, hagl_max_z=INF,
              hagl_max_xy=INF)
        topic("vehicle_local_position_setpoint", px4.VEHICLE_LOCAL_POSITION_SETPOINT,
              ("x", "y", "z", "yaw", "vx", "vy", "vz"), yawspeed=NAN, acceleration=NAN, jerk=NAN, thrust=NAN)
        topic("actuator_outputs", px4.ACTUATOR_OUTPUTS, ("output",), noutputs=n_rotors)
        topic("battery_status", px4.BATTERY_STATUS, ("voltage_v", "current_a", "discharged_mah"),
              connected=True, current_average_a=-1.0, remaining=-1.0, scale=-1.0, time_remaining_s=NAN,
              temperature=NAN, id=1, full_charge_capacity_wh=NAN, remaining_capacity_wh=NAN, nominal_voltage=NAN,
              internal_resistance_estimate=NAN, ocv_estimate=NAN, ocv_estimate_filtered=NAN,
              volt_based_soc_estimate=NAN, voltage_prediction=NAN, prediction_error=NAN,
              estimation_covariance_norm=NAN)
        topic("vehicle_status", px4.VEHICLE_STATUS,
              ("armed_time", "arming_state", "latest_arming_reason", "latest_disarming_reason",
               "nav_state_timestamp", "nav_state_user_intention", "nav_state", "pre_flight_checks_pass"),
              valid_nav_states_mask=nav_mask, can_set_nav_states_mask=nav_mask,
              vehicle_type=px4.VEHICLE_TYPE_ROTARY_WING, system_type=MAV_TYPE_QUADROTOR, system_id=1,
              component_id=1, safety_off=True, power_input_valid=True)
        n = n_rotors
        u.add_topic("loadcell", [("thrust", "float", n), ("healthy", "bool", n)])
        u.add_topic("loop_signals", [("thrust_meas", "float", n), ("thrust_target", "float", n), ("throttle", "float", n),
                                     ("tfb_on", "bool", n), ("att_error", "float", 3), ("torque", "float", 3),
                                     ("collective", "float", 1), ("pos_error", "float", 3)])

    # -- samples, as they reach the flight stack ----------------------------------------------------
    def on_imu(self, s: ImuSample) -> None:
        self.imu(s.t_us, s.roll, s.pitch, s.yaw, s.rates, s.accel)

    def imu(self, t_us: int, roll: float, pitch: float, yaw: float, rates, accel) -> None:
        """`on_imu` from the sample's values (the SITL's compiled intake logs ring rows, no sample made)."""
        dt = t_us - self._last_imu_us if self._last_imu_us else 0
        self._last_imu_us = t_us
        w = self.ulog.write
        w("sensor_combined", t_us, (*rates, dt, *accel, dt))
        w("vehicle_attitude", self.now_us, (t_us, *euler_to_quat(roll, pitch, yaw)))
        w("vehicle_angular_velocity", self.now_us, (t_us, *rates))

    def on_mocap(self, s: MocapSample) -> None:
        self.mocap(s.t_us, s.position, s.q)

    def mocap(self, t_us: int, position, q) -> None:
        self.ulog.write("vehicle_visual_odometry", self.now_us, (t_us, *position, *q))

    def on_power(self, s: PowerSample) -> None:
        self.power(s.t_us, s.voltage, s.current)

    def power(self, t_us: int, voltage: float, current: float) -> None:
        if self._last_power_us is not None:
            self._discharged_mah += current * (t_us - self._last_power_us) / 3.6e6  # A us -> mAh
        self._last_power_us = t_us
        if t_us >= self._battery_due:
            self._battery_due = t_us + BATTERY_INTERVAL_US
            self.ulog.write("battery_status", t_us, (voltage, current, self._discharged_mah))

    def on_loadcell(self, s: LoadCellSample) -> None:
        self.loadcell(s.t_us, s.thrust, s.healthy)

    def loadcell(self, t_us: int, thrust, healthy) -> None:
        """`healthy`: per cell, anything with the flag's truth value (a ring's 0.0 / 1.0 too)."""
        self.ulog.write("loadcell", t_us, (*thrust, *healthy))

    def text(self, t_us: int, severity: int, text: str) -> None:
        self.ulog.text(t_us, severity, text)

    def param(self, name: str, value) -> None:
        self._p[name] = value
        self._scales = None  # the set-points' scales follow the new value at the next frame
        self.ulog.param(name, value)

    def _gain(self, name: str) -> float:
        return float(self._p.get(name, NAN))

    # -- once per frame ---------------------------------------------------------------------------
    def frame(self, t_us: int, st: VehicleState, signals, sp: PositionSetpoint | None, mode: Mode, armed: bool,
              position_valid: bool, pos_var: tuple[float, float, float] = _NAN3) -> None:
        """`pos_var`: the estimator's position variance per NED axis (m^2), NaN where there is none."""
        w = self.ulog.write
        vx, vy, vz = st.velocity
        v = position_valid
        w("vehicle_local_position", t_us, (st.t_us, v, v, v, v, *st.position, vx, vy, vz, vz, st.yaw))
        if sp is None:
            w("vehicle_local_position_setpoint", t_us, (NAN,) * 7)
        else:
            w("vehicle_local_position_setpoint", t_us, (*sp.position, sp.yaw, *sp.velocity))
        w("actuator_outputs", t_us, (*signals.throttle, *self._pad))
        s = signals
        w("loop_signals", t_us, (*s.thrust_meas, *s.thrust_target, *s.throttle, *s.tfb_on, *s.att_error,
                                 *s.torque, s.collective, *s.pos_error))
        self._setpoints(t_us, st, s)
        w("actuator_motors", t_us, (t_us, *s.throttle, *self._motor_pad))
        fused = position_valid and self._vehicle == "quad"
        flags = (1 << px4.CS_EV_POS | 1 << px4.CS_EV_HGT) if fused else 0
        w("estimator_status", t_us, (st.t_us, flags, (pos_var[0] + pos_var[1]) ** 0.5, pos_var[2] ** 0.5,
                                     0 if fused else px4.TIMEOUT_VEL_POS_HGT))
        key = (mode, armed)
        if key != self._status_key or t_us >= self._status_due:
            self._status(t_us, mode, armed, key)

    def _setpoints(self, t_us: int, st: VehicleState, s) -> None:
        """The attitude, rate, thrust and torque set-points of this frame's outer step (module docstring)."""
        w = self.ulog.write
        if self._scales is None:
            self._scales = self._setpoint_scales()
        collective_max, rate_gains, scale = self._scales
        er, ep, ey = s.att_error
        q_d = euler_to_quat(st.roll + er, st.pitch + ep, st.yaw + ey)  # a quaternion needs no yaw wrap
        thrust_body = (0.0, 0.0, -_div(s.collective, collective_max))
        w("vehicle_attitude_setpoint", t_us, (*q_d, *thrust_body))
        rates = tuple(NAN if k is None else k * e for k, e in zip(rate_gains, s.att_error))
        w("vehicle_rates_setpoint", t_us, (*rates, *thrust_body))
        w("vehicle_thrust_setpoint", t_us, (st.t_us, *thrust_body))
        w("vehicle_torque_setpoint", t_us, (st.t_us, *(_div(tau, k) for tau, k in zip(s.torque, scale))))

    def _setpoint_scales(self) -> tuple:
        """The collective at full thrust (N), the rate set-point's gain per axis (ATT_P / ATT_D; None
        without a D term) and the torque per unit mixer command per axis, from the logged parameters."""
        g = self._gain
        t_max, span = g("MIX_T_MAX"), g("MIX_T_MAX") - g("MIX_T_MIN")
        rate_gains = tuple(g(f"ATT_{a}_P") / d if (d := g(f"ATT_{a}_D")) > 0.0 else None for a in "RPY")
        arm = g("MIX_ARM")
        if self._vehicle == "quad":
            scale = (SQRT2 * arm * span, SQRT2 * arm * span, 2.0 * g("MIX_YAW_K") * span)
        else:
            scale = (NAN, arm * span / (1.0 if self._n == 2 else 2.0), NAN)
        return self._n * t_max, rate_gains, scale

    def _status(self, t_us: int, mode: Mode, armed: bool, key: tuple) -> None:
        if self._status_key is None or mode != self._status_key[0]:
            self._mode_since = t_us
        if armed and (self._status_key is None or not self._status_key[1]):
            self._armed_time = t_us
        self._status_key, self._status_due = key, t_us + STATUS_INTERVAL_US
        nav = NAV_STATE[mode]
        reason = px4.ARM_DISARM_REASON_COMMAND_EXTERNAL  # arming here is always a MAVLink command
        self.ulog.write("vehicle_status", t_us, (
            self._armed_time if armed else 0, px4.ARMING_STATE_ARMED if armed else px4.ARMING_STATE_DISARMED,
            reason, 0, self._mode_since, nav, nav, self._preflight_ok(),
        ))

    def start(self) -> None:
        """After the initial parameters: the file is a readable (empty) log from here on."""
        self.ulog.start()

    def flush(self) -> None:
        self.ulog.flush()

    def close(self) -> None:
        self.ulog.close()
