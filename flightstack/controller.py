"""FlightController: the loops of one vehicle composed, with the public API the rest codes against.

    from flightstack.params.defs import make_param_table
    from flightstack.controller import FlightController
    fc = FlightController(vehicle, params)   # vehicle in {"quad", "seesaw", "single-rotor"};
                                             # params: ParamTable (make_param_table(vehicle)); every
                                             # accepted params.set takes effect at the next step
    fc.n_rotors                              # 4 / 2 / 1
    fc.on_imu(s: ImuSample); fc.on_mocap(s: MocapSample); fc.on_power(s: PowerSample)
    fc.restart_estimate(s: MocapSample)      # the position estimate restarted on a frame (mocap re-acquire)
    fc.on_loadcell(s: LoadCellSample)        # a conversion round (NaN: that ADC did not answer)
    fc.on_gyro(s: GyroSample)                # the FC gyro (ATT_LAW 1, 2), averaged into the next thrust_step
    fc.on_esc(s: EscSample)                  # ESC telemetry (TFB_SOURCE 1, 2; ATT_LAW 2), newest read by it
    fc.state -> VehicleState                 # Kalman position/velocity + IMU attitude (quad);
                                             # IMU attitude, zero position (rigs)
    fc.pitch_position() -> (pitch, (n, e, d)) # state's pitch and position alone
    fc.rotor_outputs() -> (thrust, throttle) # signals' thrust_meas and throttle alone
    fc.specific_force -> (fx, fy, fz)        # m/s^2 FRD, the latest IMU sample's
    fc.armed -> bool; fc.set_armed(on)       # disarmed: throttle 0, every integrator reset
    fc.set_position_setpoint(sp | None)      # quad: position hold / guided; None: attitude set-point governs
    fc.set_attitude_setpoint(sp)             # rigs (pitch 0, thrust = collective base thrust) and
                                             # direct attitude modes; before any: level, ATT_THR_DEF
    fc.set_loadcell_health(rotor, healthy)   # an unhealthy cell puts its rotor alone into bypass
    fc.failed_motor -> int | None            # quad: the rotor a MOTOR verdict named (the failed-rotor
                                             # law flies it until FLT_CLEAR=1, disarmed)
    fc.loadcell_verdicts()                   # per rotor (fault code, detection time us) of the
                                             # load-cell detector (flightstack/health/loadcell.py):
                                             # a verdict bypasses the rotor until FLT_CLEAR=1, disarmed
    fc.loadcell_codes()                      # per rotor its fault code alone (read every frame)
    fc.thrust_sum() -> float                 # N: the rotors' thrust as the cells measure it (a
                                             # bypassed rotor's target instead)
    fc.outer_step(t_us) -> ThrustTargets     # 100 Hz: the thrust-sum check, position -> attitude -> mixer
    fc.thrust_step(t_us) -> MotorCommands    # 500 Hz: freshness, the FC rate loop / INDI, the thrust
                                             # (or rotor-speed / power) loops
    fc.fast -> FastPath                      # the arrays of the frame
    fc.frame                                 # the same arrays as one compiled bundle (flightstack/frame.py)
    fc.signals -> LoopSignals                # latest loop signals, for logging and telemetry

Everything below the typed API is the one compiled frame (flightstack/frame.py) over `fc.frame`:
the outer path (sample intake, estimator, position, attitude, mixer: flightstack/control/outer.py,
which documents its arrays), the health checks and the thrust loops. The methods here are thin
wrappers that move the frozen dataclasses in and out; the lockstep runner (sitl/lockstep.py) calls
the same stages on the same bundle, without building a dataclass per sample, so a hardware port
calling these methods runs the code the SITL tests.

Parameters are transactional (flightstack/params/table.py): every set is derived here first (the
thrust-loop, outer and detector arrays, the Butterworth, the failed-rotor law's LQR schedule, issue 18's laws and rotor loops)
outside any frame, in the parameter-set path; a set whose derivation fails or is not finite is
refused whole (ParamError: the MAVLink endpoint echoes the old value and says why); an accepted
one is copied into the live arrays between frames. FLT_CLEAR=1, disarmed only, forgets every
verdict (flightstack/health/faults.py).

The loops (pure laws in flightstack/control, rates in flightstack/scheduler):
- estimator: Kalman filter on position/velocity/acceleration bias per NED axis, IMU specific force
  as input, mocap position as measurement fused at its exposure time (flightstack/estimation/kalman.py;
  checked against filterpy);
- position (quad, with a set-point): PID -> acceleration + hover feed-forward m g -> roll/pitch target
  and collective, tilt-limited, yaw held at the set-point's yaw;
- attitude: PID per axis, derivative on the gyro rates -> body torque -> mixer (quad X, or rig rotors
  complementary around the base thrust); saturated axes hold their integrators;
- thrust, per rotor at 500 Hz (flightstack/control/thrust_loop.py): static-map feed-forward plus PID
  on the Butterworth-filtered load-cell thrust against the equally filtered target. Each reading first
  gets the inertial force of the mass on the cell added back (TFB_CELL_MASS x the hub's axial
  acceleration from the IMU: body specific force plus angular acceleration x lever arm), without which
  the loop mistakes the airframe's own rotational acceleration for thrust error.
- bypass (TFB_ENABLE=0 or a failed cell): u = ff(T0) + G (T* - T0) around the per-rotor base thrust T0
  of the outer loop, with G = dff/dT at T0, the closed loop's steady-state throttle gain there; so
  both modes give 1 N of thrust per N of target at the operating point (tested against the closed
  loop on a motor plant), and the outer loops, with one set of gains, see the same plant.

Default gains are in params/defs.py (thrust loop, with its margins) and defaults/<vehicle>.toml
(attitude and position, with the dynamics they give). Both thrust modes share every outer-loop gain;
the attitude loop is deliberately soft, as in the paper, so the effect of the thrust loop shows.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Mapping, NamedTuple

import numpy as np

from flightstack import frame as fm
from flightstack import scheduler
from flightstack.control import butterworth
from flightstack.control import failed_rotor as fr
from flightstack.control import modes, modes_design
from flightstack.control import outer as ol
from flightstack.control import thrust_loop as tl
from flightstack.control.mixer import _SPIN, N_ROTORS, hub_positions
from flightstack.estimation.kalman import MAX_AGE_CAP_US, PosVelKalman
from flightstack.health import faults
from flightstack.health import loadcell as lc_health
from flightstack.health import thrust_sum
from flightstack.params.table import ParamError, ParamTable
from flightstack.types import (
    AttitudeSetpoint,
    EscSample,
    GyroSample,
    ImuSample,
    LoadCellSample,
    MocapSample,
    MotorCommands,
    PositionSetpoint,
    PowerSample,
    ThrustTargets,
    VehicleState,
)

_ZERO3 = (0.0, 0.0, 0.0)
FS = float(scheduler.LOADCELL_HZ)
# parameter groups the controller derives its arrays from (a set of any other name is not its concern)
GROUPS = ("TFB", "MOT", "MIX", "ATT", "POS", "EST", "FRC", "LC", "FLT", "FC", "INDI", "RPM", "PWR")


@dataclass(frozen=True, slots=True)
class LoopSignals:
    t_us: int  # time of the last outer step
    thrust_meas: tuple[float, ...]  # N, filtered load-cell thrust per rotor
    thrust_target: tuple[float, ...]  # N
    throttle: tuple[float, ...]  # 0..1
    tfb_on: tuple[bool, ...]  # thrust feedback active on that rotor
    att_error: tuple[float, float, float]  # rad, set-point minus estimate (roll, pitch, yaw)
    torque: tuple[float, float, float]  # N m demanded
    collective: float  # N
    pos_error: tuple[float, float, float]  # m, NED (zeros without a position set-point)


class FastPath(NamedTuple):
    """Arrays of the frame (flightstack/frame.py FRAME_FIELDS, in that order): the thrust loops'
    (layouts in flightstack.control.thrust_loop) and the outer path's (flightstack.control.outer)."""

    state: np.ndarray  # (n_rotors,) thrust_loop.STATE records
    params: np.ndarray  # (N_PARAM,)
    enabled: np.ndarray  # (n_rotors,) 1.0 feedback, 0.0 bypass
    targets: np.ndarray  # (n_rotors,) N
    base: np.ndarray  # (n_rotors,) N, the bypass operating thrust
    sos: np.ndarray  # (n_sections, 6)
    zi: np.ndarray  # (n_rotors, n_sections, 2) load-cell filter state
    zr: np.ndarray  # (n_rotors, n_sections, 2) state of the twin filter on the thrust target
    inertial: np.ndarray  # (n_rotors,) N, the moving mass's inertial force, added to each reading
    throttle: np.ndarray  # (n_rotors,) last output
    outer: np.recarray  # (1,) outer.OUTER: the outer path's state
    outer_params: np.ndarray  # (N_OUTER_PARAM,)
    kf_x: np.ndarray  # (3, 3) Kalman state now, per NED axis (position, velocity, acceleration bias)
    kf_P: np.ndarray  # (3, 3, 3) its covariance at the fusion horizon
    kf_clock: np.recarray  # (1,) kalman.CLOCK: its clock, horizon state and IMU buffer
    lc_det: np.recarray  # (n_rotors,) load-cell fault detector records (flightstack.health.loadcell DET)
    lc_q: np.ndarray  # (N_Q,) its thresholds
    lc_sum: np.recarray  # (1,) the vehicle-level thrust-sum detector (flightstack.health.thrust_sum SUM)
    lc_sum_q: np.ndarray  # (N_VQ,) its thresholds
    loadcell: np.ndarray  # (n_rotors,) N, the latest conversion round (NaN: that ADC did not answer)
    counts: np.ndarray  # (2,) int64: thrust-loop steps and load-cell rounds run
    law: np.recarray  # (1,) issue 18's attitude-law state and gyro intake (flightstack.control.modes LAW_STATE)
    law_q: np.ndarray  # (N_LQ,) its parameters
    rotor: np.recarray  # (n_rotors,) the rotor-speed / power loops' state (modes ROTOR)
    esc: np.ndarray  # (n_rotors, 3) the ESC reply the intake holds: speed rad/s, current A, voltage V


class Derived(NamedTuple):
    """What a parameter set changes, computed before it is committed."""

    tfb: np.ndarray  # thrust-loop parameters (P_VBUS: MOT_VBAT; P_ARMED is state, not copied)
    q: np.ndarray  # outer parameters
    lc_q: np.ndarray  # load-cell thresholds
    sum_q: np.ndarray  # thrust-sum thresholds and its frame-rate Butterworth
    sos: np.ndarray  # the load-cell Butterworth
    noise: tuple[float, float, float]  # EST_MOC_STD, EST_ACC_STD, EST_ABIAS_RW
    max_age_us: float  # EST_MOC_AGE: the filter's mocap age limit
    law_q: np.ndarray  # issue 18's laws and rotor loops (flightstack/control/modes_design.py)


class FlightController:
    def __init__(self, vehicle: str, params: ParamTable) -> None:
        if vehicle not in N_ROTORS:
            raise ValueError(f"vehicle {vehicle!r}: expected one of {', '.join(N_ROTORS)}")
        self.vehicle = vehicle
        self.params = params
        self.n_rotors = n = N_ROTORS[vehicle]
        self._tfb_state = tl.new_state(n)
        self._meas = self._tfb_state["meas"]  # a view (thrust_sum, every frame)
        self._tfb_params = np.zeros(tl.N_PARAM)
        self._enabled = np.ones(n)
        self._healthy = [True] * n
        self._det = lc_health.new_detector(n)
        self._det_fault = self._det["fault"]  # a view: read every frame (loadcell_codes)
        self._lc_q = np.zeros(lc_health.N_Q)
        self._sum = thrust_sum.new_detector()
        self._sum_q = np.zeros(thrust_sum.N_VQ)
        self._targets = np.zeros(n)
        self._base = np.zeros(n)
        self._throttle = np.zeros(n)
        self._inertial = np.zeros(n)
        self._loadcell = np.zeros(n)
        self._counts = np.zeros(2, dtype=np.int64)
        self._outer = ol.new_outer()
        self._o = self._outer[0]  # its one record (a view), as the compiled calls take it
        # each field as a view of its own, taken once: a record's field lookup from Python costs ~0.6 us
        self._of = {name: self._outer[name] for name in ol.OUTER.names}
        self._q = np.zeros(ol.N_OUTER_PARAM)
        self._law, self._law_q, self._rotor = modes.new_law_state(), np.zeros(modes.N_LQ), modes.new_rotors(n)
        self._esc = np.zeros((n, 3))
        self._kf = PosVelKalman(params["EST_MOC_STD"], params["EST_ACC_STD"], params["EST_ABIAS_RW"], params["EST_ABIAS_STD"])
        self._sos = np.zeros((0, 6))
        self._apply(self._derive(params))
        params.add_check(self._prepare)

    # -- parameters: derive (may refuse), then commit ------------------------------------------------
    def _prepare(self, changed: dict, p: Mapping) -> Callable[[], None] | None:
        """The check the parameter table runs before storing `changed` (p: every value as it would be)."""
        clear = changed.get("FLT_CLEAR") == 1
        if clear and self.armed:
            raise ParamError("disarm first (faults are cleared on the ground only)")
        if not any(name.split("_", 1)[0] in GROUPS for name in changed):
            return None
        d = self._derive(p)

        def commit() -> None:
            self._apply(d)
            if clear:
                faults.clear(self._det, self._o)
                self._update_enabled()

        return commit

    def _derive(self, p: Mapping) -> Derived:
        """Every array the parameters give, in fresh arrays; raises if a design fails or is not finite."""
        n = self.n_rotors
        a = np.zeros(tl.N_PARAM)
        for idx, name in (
            (tl.P_KP, "TFB_KP"), (tl.P_KI, "TFB_KI"), (tl.P_KD, "TFB_KD"), (tl.P_IMAX, "TFB_IMAX"),
            (tl.P_KT, "MOT_KT"), (tl.P_KQ, "MOT_KQ"), (tl.P_LAM, "MOT_LAMBDA"), (tl.P_RES, "MOT_R"),
            (tl.P_XFADE, "TFB_XFADE"), (tl.P_OPMIN, "TFB_OP_MIN"), (tl.P_VBUS, "MOT_VBAT"),
        ):
            a[idx] = p[name]
        # limits set in either order while being edited one at a time: the loop uses the interval
        a[tl.P_OMIN], a[tl.P_OMAX] = sorted((p["TFB_OUT_MIN"], p["TFB_OUT_MAX"]))
        q = np.zeros(ol.N_OUTER_PARAM)
        q[ol.Q_QUAD] = 1.0 if self.vehicle == "quad" else 0.0
        for k, ax in enumerate("RPY"):
            q[ol.Q_ATT + 4 * k : ol.Q_ATT + 4 * k + 4] = [p[f"ATT_{ax}_{g}"] for g in ("P", "I", "D", "IMAX")]
        q[ol.Q_POS_XY : ol.Q_POS_XY + 4] = [p["POS_XY_P"], p["POS_XY_I"], p["POS_XY_D"], p["POS_IMAX"]]
        q[ol.Q_POS_Z : ol.Q_POS_Z + 4] = [p["POS_Z_P"], p["POS_Z_I"], p["POS_Z_D"], p["POS_IMAX"]]
        q[ol.Q_LIM : ol.Q_LIM + 5] = [
            p["POS_MASS"], p["EST_GRAVITY"], p["POS_TILT_MAX"], n * p["MIX_T_MIN"], n * p["MIX_T_MAX"]
        ]
        q[ol.Q_MIX : ol.Q_MIX + 4] = [p["MIX_ARM"], yaw_per_thrust(p), p["MIX_T_MIN"], p["MIX_T_MAX"]]
        q[ol.Q_THR_DEF] = p["ATT_THR_DEF"]
        q[ol.Q_CELL_MASS] = p["TFB_CELL_MASS"]
        noise = (float(p["EST_MOC_STD"]), float(p["EST_ACC_STD"]), float(p["EST_ABIAS_RW"]))
        q[ol.Q_POS_VAR], q[ol.Q_ACC_VAR], q[ol.Q_BIAS_VAR] = (v * v for v in noise)
        max_age = float(p["EST_MOC_AGE"]) * 1000.0
        if not 0.0 <= max_age <= MAX_AGE_CAP_US:
            raise ParamError(f"EST_MOC_AGE {p['EST_MOC_AGE']!r} ms: the filter's buffer holds 0..{MAX_AGE_CAP_US / 1000:g}")
        hubs = np.array(hub_positions(self.vehicle, p["MIX_ARM"]))
        q[ol.Q_HUB : ol.Q_HUB + 2 * n] = hubs.ravel()
        if self.vehicle != "quad":
            q[ol.Q_RIG_X : ol.Q_RIG_X + n] = hubs[:, 0]
        q[ol.Q_FR_ON] = p["FRC_ENABLE"]
        q[ol.Q_FR_POS : ol.Q_FR_POS + 5] = [p["FRC_XY_P"], p["FRC_XY_D"], p["FRC_Z_P"], p["FRC_Z_D"], p["FRC_TILT_MAX"]]
        q[ol.Q_MOT : ol.Q_MOT + 6] = [p["MOT_FS_FR"], p["MOT_FS_N"], p["MOT_FS_AFR"], p["MOT_FS_TMIN"], p["FRC_IXX"],
                                      modes_design.motor_lag(p, self.vehicle, n)]
        if self.vehicle == "quad":  # the LQR schedule (cached by its inputs: lru_cache in fr.schedules)
            try:
                tab = fr.schedules(
                    failed_rotor_airframe(p), float(p["FRC_RHO"]), float(p["FRC_LQR_W"]), float(p["FRC_LQR_N"]),
                    float(p["FRC_LQR_U"]), scheduler.OUTER_DT,
                )
            except (ValueError, ArithmeticError) as e:  # LinAlgError is a ValueError
                raise ParamError(f"no failed-rotor design for these values ({e})") from None
            if not np.all(np.isfinite(tab)):
                raise ParamError("no failed-rotor design for these values (not finite)")
            q[ol.Q_FR_TAB : ol.Q_FR_TAB + 4 * fr.N_TABLE] = tab.ravel()
        try:  # issue 18's laws and rotor loops, each by its rule on the same identification
            spins = _SPIN if self.vehicle == "quad" else (1.0,) * n
            law_q = modes_design.design(p, self.vehicle, hubs, spins)
        except (ValueError, ArithmeticError) as e:
            raise ParamError(f"no design of the attitude laws / rotor loops for these values ({e})") from None
        if not np.all(np.isfinite(law_q)):
            raise ParamError("no design of the attitude laws / rotor loops for these values (not finite)")
        sos = butterworth.design(p["TFB_FILT_ORD"], p["TFB_FILT_HZ"], scheduler.LOADCELL_HZ)
        return Derived(a, q, lc_health.thresholds(p), thrust_sum.thresholds(p), sos, noise, max_age, law_q)

    def _apply(self, d: Derived) -> None:
        """Commit a derivation into the live arrays (between frames: the swap is whole)."""
        a = self._tfb_params
        armed = a[tl.P_ARMED]
        a[:] = d.tfb
        a[tl.P_ARMED] = armed
        if self._of["vbus"][0] > 0.0:
            a[tl.P_VBUS] = self._of["vbus"][0]
        self._q[:] = d.q
        self._lc_q[:] = d.lc_q
        self._sum_q[:] = d.sum_q
        self._law_q[:] = d.law_q
        self._kf.set_noise(*d.noise)
        self._kf.set_max_age(d.max_age_us)
        if d.sos.shape != self._sos.shape or not np.array_equal(d.sos, self._sos):
            self._design_filter(d.sos)
        self._update_enabled()

    def _design_filter(self, sos: np.ndarray) -> None:
        """A new Butterworth; each rotor's filters restart at their current outputs (no bump)."""
        self._zi = np.stack([butterworth.steady_state(sos, m) for m in self._tfb_state["meas"]])
        self._zr = np.stack([butterworth.steady_state(sos, m) for m in self._tfb_state["ref"]])
        self._sos = sos
        kf = self._kf
        self._fast = FastPath(
            self._tfb_state, self._tfb_params, self._enabled, self._targets, self._base, self._sos, self._zi,
            self._zr, self._inertial, self._throttle, self._outer, self._q, kf.x, kf.P, kf.clock,
            self._det, self._lc_q, self._sum, self._sum_q, self._loadcell, self._counts,
            self._law, self._law_q, self._rotor, self._esc,
        )
        self._frame = fm.make_frame(**self._fast._asdict())

    def _update_enabled(self) -> None:
        on = self.params["TFB_ENABLE"] == 1
        ok = [h and self._det["fault"][i] == lc_health.OK for i, h in enumerate(self._healthy)]
        self._enabled[:] = [1.0 if (on and h) else 0.0 for h in ok]

    # -- inputs (typed wrappers of the frame's stages, flightstack/frame.py) ---------------------------
    def on_imu(self, s: ImuSample) -> None:
        f = self._fast
        ol.imu_in(
            f.outer, f.outer_params, f.kf_x, f.kf_P, f.kf_clock, f.inertial, float(s.t_us), float(s.roll),
            float(s.pitch), float(s.yaw), _floats3(s.rates), _floats3(s.accel),
        )

    def on_mocap(self, s: MocapSample) -> None:
        f = self._fast
        ol.mocap_in(f.outer, f.outer_params, f.kf_x, f.kf_P, f.kf_clock, float(s.t_us), _floats3(s.position))

    def restart_estimate(self, s: MocapSample) -> None:
        """Restart the position estimate on frame `s` (the mocap gate's REACQUIRE: kalman.restart_at)."""
        self._kf.restart(_floats3(s.position), int(s.t_us))

    def on_power(self, s: PowerSample) -> None:
        ol.power_in(self._outer, self._tfb_params, float(s.voltage))

    def on_gyro(self, s: GyroSample) -> None:
        """An FC gyro sample, averaged into the next thrust_step (the FC cascade's and INDI's rates)."""
        r = s.rates
        modes.gyro_intake(self._law, float(s.t_us), float(r[0]), float(r[1]), float(r[2]))

    def on_esc(self, s: EscSample) -> None:
        """An ESC telemetry round, the newest read by the next thrust_step (rotor-speed, power, INDI)."""
        n = self.n_rotors
        if not len(s.speed) == len(s.current) == len(s.voltage) == n:
            raise ValueError(f"ESC sample has {len(s.speed)}/{len(s.current)}/{len(s.voltage)} rotors, vehicle has {n}")
        values = np.array([v for i in range(n) for v in (s.speed[i], s.current[i], s.voltage[i])], dtype=np.float64)
        modes.esc_intake(self._law, self._esc, float(s.t_us), values)

    def on_loadcell(self, s: LoadCellSample) -> None:
        if len(s.thrust) != self.n_rotors:
            raise ValueError(f"load-cell sample has {len(s.thrust)} rotors, vehicle has {self.n_rotors}")
        self._loadcell[:] = s.thrust
        fm.loadcell_round(self._frame, int(s.t_us), FS)

    # -- commands --------------------------------------------------------------------------------
    @property
    def armed(self) -> bool:
        return self._of["armed"][0] > 0.5

    def set_armed(self, on: bool) -> None:
        self._of["armed"][0] = self._tfb_params[tl.P_ARMED] = 1.0 if on else 0.0
        ol.reset_integrators(self._o)
        self._tfb_state["integ"] = 0.0
        self._tfb_state["offs"] = 0.0

    def set_position_setpoint(self, sp: PositionSetpoint | None) -> None:
        if sp is not None and self.vehicle != "quad":
            raise ValueError(f"{self.vehicle}: a rig has no position loop")
        if sp is None:
            self._of["pos_sp"][0] = 0.0
            return
        self._of["sp_pos"][0] = sp.position
        self._of["sp_vel"][0] = sp.velocity
        self._of["sp_yaw"][0] = sp.yaw
        self._of["pos_sp"][0] = 1.0

    def set_attitude_setpoint(self, sp: AttitudeSetpoint) -> None:
        if sp.thrust < 0.0:
            raise ValueError(f"collective thrust {sp.thrust} N must be >= 0")
        self._of["asp"][0] = (sp.roll, sp.pitch, sp.yaw, sp.thrust)
        self._of["att_sp"][0] = 1.0

    def set_loadcell_health(self, rotor: int, healthy: bool) -> None:
        if not 0 <= rotor < self.n_rotors:
            raise ValueError(f"rotor {rotor}: vehicle has rotors 0..{self.n_rotors - 1}")
        self._healthy[rotor] = bool(healthy)
        self._update_enabled()

    @property
    def failed_motor(self) -> int | None:
        """The rotor whose motor a MOTOR verdict named (the failed-rotor law flies it), or None."""
        k = int(self._of["failed"][0])
        return k - 1 if k > 0 else None

    def loadcell_verdicts(self) -> tuple[tuple[int, int], ...]:
        """Per rotor (fault code, detection time us) of the load-cell detector (flightstack.health.loadcell)."""
        d = self._det
        return tuple((int(c), int(t)) for c, t in zip(d["fault"].tolist(), d["t_fault"].tolist()))

    def loadcell_codes(self) -> tuple[int, ...]:
        """Per rotor the detector's fault code (loadcell_verdicts without the times: the commander and
        the SITL read it every frame, the times only when a code changed)."""
        return tuple(map(int, self._det_fault.tolist()))

    def thrust_sum(self) -> float:
        """N: the rotors' thrust as the load cells measure it; a bypassed rotor's cell is not trusted,
        its target (which the bypass makes) counts instead (the commander's lift mass and touchdown)."""
        total = 0.0
        for m, t, on in zip(self._meas.tolist(), self._targets.tolist(), self._enabled.tolist()):
            total += m if on == 1.0 else t
        return total

    # -- state -----------------------------------------------------------------------------------
    @property
    def state(self) -> VehicleState:
        (px, vx, _), (py, vy, _), (pz, vz, _) = self._kf.x.tolist()
        if self._of["imu"][0] < 0.5:
            return VehicleState(0, (px, py, pz), (vx, vy, vz), 0.0, 0.0, 0.0, _ZERO3)
        rates = tuple(self._of["rates"][0].tolist())
        return VehicleState(int(self._of["imu_t"][0]), (px, py, pz), (vx, vy, vz), *self._of["att"][0].tolist(), rates)

    def rotor_outputs(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """`signals`' measured thrust (N) and throttle per rotor alone (a trial's recorder: telemetry's
        THR<i> and MOT<i>)."""
        return tuple(self._meas.tolist()), tuple(self._throttle.tolist())

    def pitch_position(self) -> tuple[float, tuple[float, float, float]]:
        """`state`'s pitch and position alone (a trial's recorder reads them every frame; `state`
        builds the whole VehicleState)."""
        (px, _, _), (py, _, _), (pz, _, _) = self._kf.x.tolist()
        return (self._of["att"][0, 1].item() if self._of["imu"][0] >= 0.5 else 0.0), (px, py, pz)

    @property
    def specific_force(self) -> tuple[float, float, float]:
        """m/s^2 FRD, the latest IMU sample's (zeros before one)."""
        return tuple(self._of["acc"][0].tolist())

    # -- loops (the frame's stages) ----------------------------------------------------------------
    def outer_step(self, t_us: int) -> ThrustTargets:
        """One 100 Hz step: the thrust-sum check, then position (quad, with a set-point) -> attitude ->
        mixer, then the FC angle loop (ATT_LAW)."""
        fm.outer_stage(self._frame, int(t_us), scheduler.OUTER_DT)
        return ThrustTargets(t_us, tuple(self._targets.tolist()))

    def thrust_step(self, t_us: int) -> MotorCommands:
        """One 500 Hz step: every cell's freshness, the FC rate loop or INDI (ATT_LAW), then every
        rotor's thrust loop (or its rotor-speed / power loop, TFB_SOURCE)."""
        fm.thrust_tick(self._frame, int(t_us), scheduler.THRUST_DT)
        return MotorCommands(t_us, tuple(self._throttle.tolist()))

    # -- outputs ---------------------------------------------------------------------------------
    @property
    def fast(self) -> FastPath:
        return self._fast

    @property
    def frame(self):
        """The frame bundle (flightstack/frame.py) over `fast`'s arrays; a new one after a filter re-design."""
        return self._frame

    @property
    def signals(self) -> LoopSignals:
        return LoopSignals(
            int(self._of["t"][0]),
            tuple(self._tfb_state["meas"].tolist()),
            tuple(self._targets.tolist()),
            tuple(self._throttle.tolist()),
            tuple(e == 1.0 for e in self._enabled.tolist()),
            tuple(self._of["att_err"][0].tolist()),
            tuple(self._of["torque"][0].tolist()),
            float(self._of["coll"][0]),
            tuple(self._of["pos_err"][0].tolist()),
        )


def failed_rotor_airframe(p: Mapping) -> fr.Airframe:
    """The failed-rotor law's airframe from the stack's own identification (POS_, MIX_, MOT_, FRC_)."""
    mass, g = float(p["POS_MASS"]), float(p["EST_GRAVITY"])
    tau = fr.motor_time_constant(mass * g / 2.0, p["MOT_KT"], p["MOT_KQ"], p["MOT_LAMBDA"], p["MOT_R"], p["FRC_ROT_I"])
    return fr.Airframe(mass, g, float(p["FRC_IXX"]), float(p["FRC_IZZ"]), float(p["MIX_ARM"]), yaw_per_thrust(p),
                       float(p["FRC_ROT_I"]), float(p["MOT_KT"]), float(p["FRC_GAMMA"]), tau)


def yaw_per_thrust(p: Mapping) -> float:
    """m: a rotor's drag reaction torque per N of its thrust, kQ / kT of the motor identification."""
    return float(p["MOT_KQ"]) / float(p["MOT_KT"])


def _floats3(v) -> tuple[float, float, float]:
    return (float(v[0]), float(v[1]), float(v[2]))
