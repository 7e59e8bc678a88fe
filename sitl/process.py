"""`flightstack sitl`: the simulated world and the flight stack behind a MAVLink 2 endpoint.

Simulated time owns everything: one 10 ms outer frame at a time (sitl.lockstep), with wall-clock
pacing between frames (`--speed`); every MAVLink time stamp is simulated time. Per frame:
the Optitrack's samples enter through the MAVLink mocap input as an ATT_POS_MOCAP from a bridge
would (Endpoint.feed_mocap: the same checks, stamp and float32 rounding, without packing and
parsing; with `--mocap natnet` they only leave as a NatNet stream, sitl/natnet, and come back from
a mocap bridge), the links are read, the SIM_ knobs and the commander step, the
controller and the compiled frame run, then telemetry and logs go out.

SIM_ parameters are the world's knobs, as in ArduPilot SITL. SIM_FAN_SEQ=1 / SIM_PLATE_SEQ=N start
the fan schedule / N plate cycles at the next whole 100 ms of simulated time after the set arrives,
announced by a STATUSTEXT ("fan schedule started at t_us=<us>") and a NAMED_VALUE_FLOAT (`FAN_T0` /
`PLATE_T0`: value = start in s, time_boot_ms = start in ms, exact) so a ground station can align runs. SIM_FAN_SEQ=0 stops the fan schedule and
returns to the constant SIM_FAN_THR.

SIM_HOLD_AT=T holds the simulation once its clock reaches T (rounded to a whole frame): no frame
runs, the links are still read and answered, so a ground station's commands all take effect at
that one instant, whatever the wall clock did; setting it to 0 or to a later time runs on. This is
what makes a trial over MAVLink meet exactly the instants of the in-process (`--direct`) one.
SIM_ACK_LEAD=T is flow control for a ground station that must read everything (a trial's): the
clock waits, links served, while it is T s ahead of the newest time stamp the station echoed
(Endpoint.acked_us), so no more than T s of telemetry is ever on the way to it.
"""

from __future__ import annotations

import functools
import math
import os
import signal
import sys
import time
from pathlib import Path

from pymavlink.dialects.v20 import ardupilotmega as mav

from flightstack import scheduler
from flightstack.commander.commander import Commander
from flightstack.commander.geo import GeoOrigin
from flightstack.commander.params import COMMANDER_PARAMS
from flightstack.logging.flight_log import FlightLog
from flightstack.logging.tlog import TlogWriter
from flightstack.mavlink.endpoint import Endpoint
from flightstack.mavlink.signing import key_from_passphrase
from flightstack.mavlink.telemetry import RotorTelemetry
from flightstack.params import ParamDef, ParamError, ParamTable, ParamType
from sitl.cli import DEFAULT_HOME, DEFAULT_URLS, parse_home
from sitl.environment import FAN_PLACEMENTS
from sitl.fault_knobs import FAULT_PARAMS, FaultKnobs

SCHEDULE_ALIGN_US = 100_000  # SIM_*_SEQ schedules start on a whole 100 ms of simulated time
HOLD_POLL_S = 0.001  # wall time between link reads while held
# Sitl.run keeps the frames' packets and log rows queued while it runs flat out (no wait for the wall
# clock, or waits shorter than FLUSH_WAIT_S), for at most this many frames: each frame's own
# datagram, tlog write and ULog write were three system calls a frame; everything leaves before a
# longer wait (at --speed 5 or less, every frame) and while held
OUTPUT_FRAMES = 16
FLUSH_WAIT_S = 0.001
FRAME_US = scheduler.FRAME_US
_F, _I = ParamType.FLOAT, ParamType.INT


def sim_params(vehicle: str) -> tuple[ParamDef, ...]:
    fan_pos = FAN_PLACEMENTS.index("below-quad" if vehicle == "quad" else "below-rotor0")
    return (
        ParamDef("SIM_FAN_THR", _F, "%", 0.0, 100.0, 0.0, "disturbance fan throttle now (0..100 % = 0..9 m/s)"),
        ParamDef("SIM_FAN_SEQ", _I, "", 0, 1, 0, "1: run the paper's fan step schedule (from the next 100 ms); 0: stop it"),
        ParamDef("SIM_FAN_POS", _I, "", 0, 2, fan_pos, "fan placement: 0 below rotor 0, 1 below the quad, 2 crosswind on rotor 0"),
        ParamDef("SIM_PLATE_SEQ", _I, "", 0, 100, 0, "N > 0: run N ground-effect plate cycles back to back (from the next 100 ms)"),
        ParamDef("SIM_WIND_SPD", _F, "m/s", 0.0, 30.0, 0.0, "steady wind speed"),
        ParamDef("SIM_WIND_DIR", _F, "deg", 0.0, 360.0, 0.0, "direction the wind blows from (compass)"),
        ParamDef("SIM_WIND_TURB", _F, "m/s", 0.0, 10.0, 0.0, "Dryden gust intensity (sigma of the along-wind gust)"),
        ParamDef("SIM_HOLD_AT", _F, "s", 0.0, 1e6, 0.0, "hold simulated time here (0: run); links are still served"),
        ParamDef("SIM_ACK_LEAD", _F, "s", 0.0, 1e6, 0.0,
                 "T > 0: run at most T s ahead of the time stamp a ground station last echoed in a TIMESYNC (0: off)"),
    ) + FAULT_PARAMS


class SimKnobs:
    """Applies SIM_ parameter changes to the World; schedule starts wait for the next 100 ms."""

    def __init__(self, world, params: ParamTable, endpoint: Endpoint) -> None:
        self.world = world
        self.params = params
        self.ep = endpoint
        self._pending: dict[str, int] = {}  # "fan" / "plate" -> start time, us
        self._apply_all()
        params.subscribe(self._on_param)

    def _apply_all(self) -> None:
        self.world.set_fan_placement(FAN_PLACEMENTS[self.params["SIM_FAN_POS"]])
        self.world.set_fan_throttle(self.params["SIM_FAN_THR"])
        self._wind()
        for name in ("SIM_FAN_SEQ", "SIM_PLATE_SEQ"):
            if self.params[name]:
                self._on_param(name, 1)

    def _wind(self) -> None:
        p = self.params
        self.world.set_wind(p["SIM_WIND_SPD"], p["SIM_WIND_DIR"], p["SIM_WIND_TURB"])

    def _on_param(self, name: str, value) -> None:
        next_slot = (self.world.t_us // SCHEDULE_ALIGN_US + 1) * SCHEDULE_ALIGN_US
        if name == "SIM_FAN_THR" or (name == "SIM_FAN_SEQ" and not value):
            self._pending.pop("fan", None)
            self.world.set_fan_throttle(self.params["SIM_FAN_THR"])
        elif name == "SIM_FAN_SEQ":
            self._pending["fan"] = next_slot
        elif name == "SIM_PLATE_SEQ" and value:
            self._pending["plate"] = next_slot
        elif name == "SIM_FAN_POS":
            self.world.set_fan_placement(FAN_PLACEMENTS[value])
        elif name.startswith("SIM_WIND_"):
            self._wind()

    def next_start_us(self) -> int | None:
        """When the first schedule waiting to start starts (None: none waits)."""
        return min(self._pending.values()) if self._pending else None

    def step(self, t_us: int) -> None:
        """Start what is due at this frame (frames fall on every 100 ms boundary)."""
        if not self._pending:  # every frame but a few
            return
        for what, start in list(self._pending.items()):
            if t_us < start:
                continue
            del self._pending[what]
            if what == "fan":
                self.world.start_fan_schedule()
            else:
                self.world.start_plate_cycle(self.params["SIM_PLATE_SEQ"])
            text = "fan schedule" if what == "fan" else f"plate cycle x{self.params['SIM_PLATE_SEQ']}"
            self.ep.say(6, f"{text} started at t_us={t_us}")
            self.ep.broadcast(mav.MAVLink_named_value_float_message(
                t_us // 1000, f"{what.upper()}_T0".encode(), t_us / 1e6
            ))


class _MocapOverMavlink:
    """The controller as the lockstep runner sees it, except that mocap samples go into the
    vehicle's own MAVLink mocap input as a bridge's ATT_POS_MOCAP would (Endpoint.feed_mocap),
    power samples are kept for telemetry on their way in, and every sample reaches the log."""

    def __init__(self, fc, endpoint: Endpoint, log: FlightLog | None, feed: bool = True) -> None:
        self._fc = fc
        self._ep = endpoint
        self._log = log
        self._feed = feed  # False (--mocap natnet): position arrives only from a bridge over MAVLink

    def __getattr__(self, name):
        return getattr(self._fc, name)

    @property
    def frame(self):  # read every frame by the lockstep: not through __getattr__
        return self._fc.frame

    def compiled_intake(self, world):
        """The lockstep's compiled equivalent of these methods (sitl/mocap_intake.py; with logs,
        sitl/logged_intake.py around it), or None where they do more than it can: no feed (--mocap natnet)."""
        if not self._feed:
            return None
        if self._log is not None or self._ep.tlog is not None:
            from sitl.logged_intake import LoggedIntake

            return LoggedIntake(world, self._ep, self._log)
        from sitl.mocap_intake import GatedIntake

        return GatedIntake(world, self._ep, self.on_mocap)

    def on_imu(self, s) -> None:
        self._fc.on_imu(s)
        if self._log is not None:
            self._log.on_imu(s)

    def on_mocap(self, s) -> None:
        if self._feed:
            self._ep.feed_mocap(s)
        if self._log is not None:
            self._log.on_mocap(s)

    def on_power(self, s) -> None:
        self._ep.builder.power = s
        self._ep.cmd.health.on_power(s)
        self._fc.on_power(s)
        if self._log is not None:
            self._log.on_power(s)


class Sitl:
    """World + controller + commander + MAVLink endpoint, stepped frame by frame in simulated time."""

    def __init__(self, world, fc, params: ParamTable, vehicle: str, origin: GeoOrigin, urls, *,
                 signing_key: bytes | None = None, log_dir: str | None = None, speed: float = 1.0,
                 duration_s: float | None = None, runner=None, natnet: tuple[str, int] | None = None,
                 mocap: str = "internal", ulog: bool = True) -> None:
        """`runner(world, fc, supervisor)` makes the frame runner (default sitl.lockstep.Lockstep);
        `natnet` (host, command port) streams the Optitrack over NatNet; `mocap` "natnet" stops
        the in-process feed, so position reaches the flight stack only from a mocap bridge; `ulog`
        False: of the logs in `log_dir`, the tlog alone."""
        if runner is None:
            from sitl.lockstep import Lockstep as runner  # compiled frame: imported with the world it runs

        self.natnet = None
        if natnet is not None:  # first: a port in use fails before any log or link is opened
            from sitl.natnet.stream import MocapStream

            self.natnet = MocapStream(world, natnet, vehicle)
        self.world = world
        self.fc = fc
        self.params = params
        self.speed = speed
        self.end_us = None if duration_s is None else world.t_us + int(round(duration_s * 1e6))
        self.commander = Commander(fc, params, vehicle, origin)
        stem = self._log_stem(log_dir, vehicle)
        epoch_us = int(time.time() * 1e6)
        tlog = TlogWriter(stem.with_suffix(".tlog"), epoch_us) if stem else None
        self._frame_signals = None  # fc.signals of the frame being logged (Sitl.step), for _rotors too
        self.endpoint = Endpoint(urls, self.commander, fc, params, self._rotors, signing_key, tlog)
        self.knobs = SimKnobs(world, params, self.endpoint)
        # the fault knobs need a world that can fail (the protocol tests' kinematic fake cannot)
        self.fault_knobs = FaultKnobs(world, params, self.endpoint) if hasattr(world, "faults") else None
        self.commander.health.link.signing = signing_key is not None
        self._adc_ok = (True,) * fc.n_rotors
        self._loadcells_seen: tuple | None = None  # (ADC flags, fault codes) the last frame acted on
        self.log = self._open_log(stem, world.t_us, vehicle, origin) if stem and ulog else None
        self._loadcell_rounds = self._loadcell_reader(world)
        self.lockstep = runner(world, _MocapOverMavlink(fc, self.endpoint, self.log, mocap == "internal"),
                               supervisor=self._supervise)
        self.log_paths = [str(stem.with_suffix(s)) for s in (".tlog", ".ulg")[: 2 if ulog else 1]] if stem else []
        self.stop_requested = False
        self.stop_reason = "--duration"  # or the signal's name
        self._hold_us: int | None = None  # SIM_HOLD_AT as the frame it holds at (None: runs), read every frame
        self._lead_us: int | None = None  # SIM_ACK_LEAD (None: off)
        self._on_param("SIM_HOLD_AT", params["SIM_HOLD_AT"])
        self._on_param("SIM_ACK_LEAD", params["SIM_ACK_LEAD"])
        params.subscribe(self._on_param)

    @staticmethod
    def _log_stem(log_dir: str | None, vehicle: str) -> Path | None:
        if log_dir is None:
            return None
        d = Path(log_dir)
        try:
            d.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise OSError(f"--log-dir {log_dir}: cannot create it ({e.strerror})") from None
        return d / f"flightstack-{vehicle}-{time.strftime('%Y%m%d-%H%M%S')}-{os.getpid()}"

    def _open_log(self, stem: Path, t_us: int, vehicle: str, origin: GeoOrigin) -> FlightLog:
        cmd = self.commander
        log = FlightLog(stem.with_suffix(".ulg"), t_us, vehicle, self.fc.n_rotors, origin,
                        lambda: cmd.prearm_problem() is None)
        for d in self.params:
            log.param(d.name, self.params[d.name])
        log.start()  # a Ctrl-C from here on leaves a readable log
        self.params.subscribe(log.param)
        self.endpoint.on_text = log.text
        self.endpoint.before_send = log.flush
        return log

    def _rotors(self) -> RotorTelemetry:
        s = self._frame_signals if self._frame_signals is not None else self.fc.signals
        return RotorTelemetry(s.thrust_meas, s.thrust_target, s.throttle)

    def _supervise(self, t_us: int, fc) -> None:
        self.endpoint.poll(t_us)
        self.knobs.step(t_us)
        self.commander.step(t_us)

    def _on_param(self, name: str, value) -> None:
        if name == "SIM_HOLD_AT":
            self._hold_us = round(value * 1e6 / FRAME_US) * FRAME_US if value > 0.0 else None
        elif name == "SIM_ACK_LEAD":
            self._lead_us = round(value * 1e6) if value > 0.0 else None

    @property
    def held(self) -> bool:
        return self._hold_us is not None and self.world.t_us >= self._hold_us

    def next_timed_us(self) -> int | None:
        """The first instant the frames' Python acts on by the clock alone: SIM_HOLD_AT, a SIM_
        schedule's start (None: none is set); sitl/quiet.py's runs stop before it."""
        times = [t for t in (self._hold_us, self.knobs.next_start_us()) if t is not None]
        return min(times) if times else None

    @property
    def loadcells_seen(self) -> tuple | None:
        """(ADC flags, fault codes) the last frame's load-cell health acted on (None before the first)."""
        return self._loadcells_seen

    @property
    def ahead(self) -> bool:
        """SIM_ACK_LEAD ahead of the ground station's echo: the clock waits for it."""
        return self._lead_us is not None and self.world.t_us - self.endpoint.acked_us >= self._lead_us

    def step(self, flush: bool = True) -> None:
        """One frame: mocap in, links read, commander, controller, world; then telemetry and logs.
        While held (SIM_HOLD_AT), only the links are read and answered (parameter echoes, and a
        heartbeat after any message so a mode change or arming shows without simulated time passing).
        SIM_ACK_LEAD past the ground station's echo, only the links are read and answered.
        `flush` False: the frame's telemetry and log rows stay queued for `flush` (links send a
        datagram when it is full; answers to what was read leave at once)."""
        t0 = self.endpoint.t_us = self.world.t_us
        if self.held:
            ep = self.endpoint
            if ep.poll(t0):  # answers now: parameter echoes, and a heartbeat for a new mode or arming
                ep.params.pump(ep.broadcast)
                ep.broadcast(ep.builder.heartbeat(t0))
                ep.flush()
            return
        if self.ahead:
            self.endpoint.poll(t0)  # only the links: the echo, and answers to anything else
            return
        if self.log is not None:
            self.log.now_us = t0
        wall0 = time.monotonic() if self.natnet is not None else 0.0
        self.lockstep.step_frame()
        if self.natnet is not None:
            self.natnet.after_frame(t0, wall0, self.speed)
        self.after_frame(flush)

    def after_frame(self, flush: bool = True) -> None:
        """A frame's end after the lockstep's: load-cell health, then telemetry and logs (`step`'s
        tail; sitl/quiet.py runs frames up to the lockstep's end)."""
        t = self.world.t_us
        self._loadcell_health()
        if self.log is None:
            self.endpoint.send_telemetry(t, flush)
            return
        # the frame's state and loop signals, read once for the telemetry and the log
        st, sig = self.fc.state, self.fc.signals
        self._frame_signals = sig
        try:
            self.endpoint.send_telemetry(t, False, st)
        finally:
            self._frame_signals = None
        c = self.commander
        self.log.frame(t, st, sig, c.setpoint, c.mode, self.fc.armed,
                       c.vehicle == "quad" and c.mocap_fresh(), self._position_variance())
        if flush:
            self.flush()  # the logs first: on disk, they are never behind what a link has sent

    def flush(self) -> None:
        """What `step(flush=False)` left queued: tlog and ULog to their files, then the packets out."""
        self.endpoint.flush()

    def _position_variance(self) -> tuple[float, float, float]:
        """The Kalman filter's position variance per NED axis (m^2, at its fusion horizon)."""
        fast = getattr(self.fc, "fast", None)  # the protocol tests' fake controller has no compiled path
        if fast is None:
            return (math.nan,) * 3
        P = fast.kf_P
        return (P[0, 0, 0], P[1, 0, 0], P[2, 0, 0])

    def _loadcell_health(self) -> None:
        """The ADC's per-cell health flags (saturated) and the load-cell detector's verdicts reach the
        commander, which drops that rotor to bypass and refuses to arm on it, as on hardware."""
        flags = self._new_loadcell_flags()
        if flags is None:
            return
        codes = self.fc.loadcell_codes()
        # the commander's loadcells_ok changes only here: with the same flags and verdicts as last
        # frame, every rotor already is as they say
        seen = (flags, codes)
        if seen == self._loadcells_seen:
            return
        self._loadcells_seen = seen
        for rotor, (flag, code, was) in enumerate(zip(flags, codes, self.commander.loadcells_ok)):
            now = flag and code == 0
            if now != was:
                self.commander.set_loadcell_health(rotor, now)
            if flag != self._adc_ok[rotor]:
                self.endpoint.say(4 if not flag else 6, f"load cell {rotor} ADC {'healthy' if flag else 'SATURATED'}")
        self._adc_ok = flags

    def _loadcell_reader(self, world):
        """now_us -> the newest round's ADC flags (None: none since the last call), every round to
        the log on the way, without a sample per round; None for a world without load cells (the
        protocol tests' kinematic fake), which `poll_loadcell` serves."""
        cells = getattr(world, "loadcells", None)
        if cells is None:
            return None
        if self.log is None:
            return cells.poll_health
        from sitl.logged_intake import log_loadcell_rounds

        return functools.partial(log_loadcell_rounds, self.log, cells)

    def _new_loadcell_flags(self) -> tuple[bool, ...] | None:
        """The newest load-cell round's ADC flags (None: no round since the last frame); every round
        goes to the log. Without a log only the flags are read, not a sample built per round."""
        if self._loadcell_rounds is not None:
            return self._loadcell_rounds(self.world.t_us)
        samples = self.world.poll_loadcell()
        if self.log is not None:
            for s in samples:
                self.log.on_loadcell(s)
        return samples[-1].healthy if samples else None

    def run(self) -> int:
        """Frames until --duration, SIGTERM or Ctrl-C; paced at --speed against the wall clock."""
        wall0, sim0 = time.monotonic(), self.lockstep.t_us
        queued = 0  # frames whose output is queued (OUTPUT_FRAMES)
        try:
            while not self.stop_requested and (self.end_us is None or self.lockstep.t_us < self.end_us):
                queued += 1
                self.step(flush=queued >= OUTPUT_FRAMES)
                if queued >= OUTPUT_FRAMES:
                    queued = 0
                if self.held or self.ahead:
                    self.flush()  # nothing waits while the vehicle does (cheap: no call when empty)
                    queued = 0
                    time.sleep(HOLD_POLL_S)
                elif self.speed != float("inf"):
                    ahead = (self.lockstep.t_us - sim0) / 1e6 / self.speed - (time.monotonic() - wall0)
                    if ahead > 0:
                        if ahead >= FLUSH_WAIT_S:
                            self.flush()
                            queued = 0
                        time.sleep(ahead)
                    elif ahead < -0.5:  # fell behind (slow machine, paused): pace from here, no burst
                        wall0, sim0 = time.monotonic(), self.lockstep.t_us
        finally:
            self.close()
        return 0

    def close(self) -> None:
        if self.log is not None:
            self.endpoint.before_send = None
            self.log.close()
            self.log = None
        if self.natnet is not None:
            self.natnet.close()
            self.natnet = None
        self.endpoint.close()


def make_params(vehicle: str, params_file: str | None = None, assignments: dict | None = None) -> ParamTable:
    """The vehicle's whole table: flight stack, commander and SIM_ parameters; a file, then NAME=VALUE sets."""
    from flightstack.params.defs import make_param_table

    params = make_param_table(vehicle)
    params.add(COMMANDER_PARAMS)
    params.add(sim_params(vehicle))
    if params_file:
        params.load(params_file)
    params.update(assignments or {})
    return params


def build_sim(vehicle: str, seed: int, urls, params: ParamTable | None = None,
              home: GeoOrigin | None = None, yaw_deg: float | None = None, overrides: dict | None = None,
              lock_level: bool = False, **options) -> Sitl:
    """The composition `flightstack sitl` runs (also for in-process use: `urls=[]`, `log_dir=None`).
    `yaw_deg`: the quad's initial heading (a rig's beam is fixed in the lab: ValueError);
    `overrides` and `lock_level` go to the World as they are."""
    from flightstack.controller import FlightController
    from sitl.world import World

    params = params if params is not None else make_params(vehicle)
    world = World(vehicle, seed=seed, lock_level=lock_level, overrides=overrides)
    if yaw_deg is not None:
        if vehicle != "quad":
            raise ValueError(f"--home: a heading (the 4th value) needs the quad; the {vehicle} rig's beam is fixed in the lab")
        world.place(world.truth().position, yaw=math.radians(yaw_deg))
    fc = FlightController(vehicle, params)
    return Sitl(world, fc, params, vehicle, home or parse_home(DEFAULT_HOME).origin, urls, **options)


def build(args) -> Sitl:
    params = make_params(args.vehicle, args.params, dict(args.param))
    key = key_from_passphrase(args.signing_key) if args.signing_key is not None else None
    return build_sim(args.vehicle, args.seed, args.mavlink or list(DEFAULT_URLS), params, args.home.origin,
                     args.home.yaw_deg, dict(args.world_set), args.lock_level, signing_key=key, log_dir=args.log_dir,
                     speed=args.speed, duration_s=args.duration, natnet=args.natnet, mocap=args.mocap,
                     ulog=not args.no_ulog)


def main(args) -> int:
    try:
        sim = build(args)
    except (ParamError, ValueError, OSError) as e:  # bad parameters, home, URL; unwritable --log-dir
        print(f"flightstack sitl: {e}", file=sys.stderr)
        return 2

    def request_stop(signum, frame):
        sim.stop_requested = True
        sim.stop_reason = signal.Signals(signum).name

    signal.signal(signal.SIGTERM, request_stop)
    signal.signal(signal.SIGINT, request_stop)
    o = sim.commander.origin
    heading = "" if args.home.yaw_deg is None else f", heading {args.home.yaw_deg:g} deg"
    print(f"flightstack sitl: {args.vehicle}, seed {args.seed}, speed {args.speed:g}, home "
          f"{o.lat_deg:.9g},{o.lon_deg:.9g},{o.alt_m:g}{heading}; "
          f"MAVLink on {', '.join(link.url for link in sim.endpoint.links)}", flush=True)
    if sim.natnet is not None:
        s = sim.natnet.server
        print(f"flightstack sitl: NatNet 4.1 on {s.host} command port {s.command_port}, data port {s.data_port}, "
              f"rigid body 1 {args.vehicle!r}; mocap {args.mocap}", flush=True)
    print(f"flightstack sitl: logs {', '.join(sim.log_paths) or 'none'}", flush=True)
    code = sim.run()
    print(f"flightstack sitl: stopped ({sim.stop_reason}) at {sim.lockstep.t_us / 1e6:.2f} s simulated time; "
          f"logs closed: {', '.join(sim.log_paths) or 'none'}", flush=True)
    return code
