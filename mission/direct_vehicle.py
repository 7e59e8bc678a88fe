"""The `--direct` way to fly a trial: the simulation `flightstack sitl` runs, in this process, driven
through the typed commander and parameter API that the vehicle's MAVLink endpoint calls, with the
record taken from the flight stack's own signals after every frame (no telemetry is encoded: no
ground station reads any).

It gives the numbers of the MAVLink trial to the bit (tests/mission/test_trial.py), because it
records exactly what the telemetry carries and applies what the messages would:
- the same signals the endpoint's messages are built from (mavlink.telemetry: ATTITUDE pitch and
  LOCAL_POSITION_NED from the estimate, THR<i> / MOT<i> from the rotor signals, the commander's
  set-point as POSITION_TARGET_LOCAL_NED), at the frames their streams fall on (the streams run on
  their own grid of simulated time, mavlink.streams) and rounded to float32 as the wire carries them;
- parameter values, commands' numbers likewise rounded to float32 (PARAM_SET, COMMAND_LONG are REAL32);
- every command at the instant the script asks (the MAVLink trial holds the clock there, SIM_HOLD_AT);
- a GCS heartbeat every simulated second, as the ground station sends one (the GCS failsafe).
"""

from __future__ import annotations

import numpy as np

from flightstack.scheduler import FRAME_US
from mission import events
from mission.gcs import MODES, GcsError
from mission.protocols import Protocol
from mission.record import Record, Series
from mission.settings import Settings

# the streams the MAVLink trial asks for (trial_vehicle.INTERVALS_US, FLIGHT_INTERVALS_US, and
# REQUEST_DATA_STREAM ALL at 10 Hz for the set-point): a sample at each frame on their grid
ATTITUDE_US = 10_000
ROTORS_US = 40_000
SETPOINT_US = 100_000
GCS_BEAT_US = 1_000_000  # the ground station's heartbeat (mission.gcs)
WAIT_LIMIT_US = 600_000_000  # guard for any one wait: simulated time, no wall clock
# frames between tries of a quiet run while the commander does more than hold (a take-off, a
# landing): a try costs ~5 us, and a hold that begins waits at most this long for its first run
QUIET_RETRY_FRAMES = 4


WARM_US = 200_000  # a warm-up flight: simulated time enough for the frames one by one and a quiet run


def warm_up() -> None:
    """A disarmed moment of the main job's vehicle, flown in-process: every compiled function a run
    flown so calls (quiet frames included) is loaded from numba's cache, or compiled into it, and a
    vehicle's set-up paid, before the first real run."""
    from mission.protocols import PROTOCOLS

    with DirectVehicle(PROTOCOLS["hover-over-fan"], seed=1) as vehicle:
        vehicle.run_until(WARM_US)


def f32(value: float) -> float:
    """A number as a MAVLink REAL32 field carries it."""
    return float(np.float32(value))


class _Recorder:
    """What the trial measures, sampled after each frame as the telemetry streams would carry it:
    three tables of float64 rows, frames (t, pitch, position), rotors (t, measured thrust and
    throttle per rotor) and set-points (t, position), kept as chunks (a quiet run's arrays, the
    rows of frames flown one by one) and joined once, at the end."""

    def __init__(self, flight: bool, n_rotors: int) -> None:
        self.flight = flight
        self.widths = (5, 1 + 2 * n_rotors, 4)
        self._chunks: tuple[list, list, list] = ([], [], [])
        self._rows: tuple[list, list, list] = ([], [], [])

    def frame(self, t_us: int, fc, commander) -> None:
        pitch, position = fc.pitch_position()
        frames, rotors, setpoints = self._rows
        frames.append((t_us, pitch, *position))
        if t_us % ROTORS_US == 0:
            thrust, throttle = fc.rotor_outputs()
            rotors.append((t_us, *thrust, *throttle))
        if self.flight and t_us % SETPOINT_US == 0 and commander.setpoint is not None:
            setpoints.append((t_us, *commander.setpoint.position))

    def extend(self, q, m: int) -> None:
        """The samples of m frames a quiet run recorded (sitl/quiet.py QuietFrames: rec, rot, spt)."""
        from sitl.quiet import O_ROTORS, O_SETPOINTS

        self._join_rows()
        frames, rotors, setpoints = self._chunks
        frames.append(q.rec[:m].copy())
        rotors.append(q.rot[: q.out[O_ROTORS]].copy())
        if self.flight:
            setpoints.append(q.spt[: q.out[O_SETPOINTS]].copy())

    def _join_rows(self) -> None:
        for chunks, rows, width in zip(self._chunks, self._rows, self.widths):
            if rows:
                chunks.append(np.array(rows, dtype=np.float64).reshape(-1, width))
                rows.clear()

    def table(self, k: int) -> np.ndarray:
        """Table k (0 frames, 1 rotors, 2 set-points), every row so far."""
        self._join_rows()
        chunks = [c for c in self._chunks[k] if len(c)]
        return np.concatenate(chunks) if chunks else np.zeros((0, self.widths[k]))

    @staticmethod
    def series(t: np.ndarray, values: np.ndarray) -> Series:
        # float32 as on the wire, then back to float64 as a ground station's parser gives it
        return Series(t.astype(np.int64), values.astype(np.float32).astype(float))


class DirectVehicle:
    """mission.script.Vehicle over an in-process `flightstack sitl` composition (sitl.process.build_sim)."""

    def __init__(self, protocol: Protocol, seed: int, world: Settings = Settings(), lock_level: bool | None = None,
                 quiet: bool = True) -> None:
        """`quiet` False: every frame through Sitl.step (the reference the quiet runs are held to)."""
        from sitl.environment import FAN_PLACEMENTS
        from sitl.process import build_sim
        from sitl.quiet import QuietFrames

        lock = protocol.lock_level if lock_level is None else lock_level
        self.sim = build_sim(protocol.vehicle, seed, urls=[], overrides=world.world, lock_level=lock, log_dir=None,
                             speed=float("inf"))
        ep = self.sim.endpoint
        for name in list(ep.streams.interval_us):  # no link: nothing would read a stream
            ep.streams.set_interval(name, -1, 0)
        self._texts: list[tuple[int, str]] = []
        previous = ep.on_text

        def on_text(t_us: int, severity: int, text: str) -> None:
            if previous is not None:
                previous(t_us, severity, text)
            self._texts.append((t_us, text))

        ep.on_text = on_text
        self._rec = _Recorder(protocol.flight, self.sim.fc.n_rotors)
        self._last_beat: int | None = None
        # frames the SITL's supervisor need not see fly in one compiled call (sitl/quiet.py); the
        # first frame after a request is always a whole Sitl.step (its texts, its parameter echoes)
        self._quiet = QuietFrames(self.sim, ROTORS_US, SETPOINT_US) if quiet else None
        self._asked = True
        self._retry_us = 0  # no quiet run tried before this time (QUIET_RETRY_FRAMES)
        if protocol.fan_placement is not None:
            self.set_param("SIM_FAN_POS", FAN_PLACEMENTS.index(protocol.fan_placement))

    def close(self) -> None:
        self.sim.close()

    def __enter__(self) -> "DirectVehicle":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- time ------------------------------------------------------------------------------------
    def _beat(self, t: int) -> None:
        """The ground station's heartbeat, every GCS_BEAT_US of simulated time from the first frame."""
        if self._last_beat is None or t - self._last_beat >= GCS_BEAT_US:
            self._last_beat = t
            self.sim.commander.on_gcs_heartbeat(t)

    def _frame(self) -> None:
        sim = self.sim
        t = sim.world.t_us  # the lockstep's clock
        self._beat(t)
        if sim.held:
            raise GcsError(f"the simulation is held (SIM_HOLD_AT={sim.params['SIM_HOLD_AT']:g} s) at {t * 1e-6:.2f} s")
        sim.step()
        self._rec.frame(sim.world.t_us, sim.fc, sim.commander)
        self._asked = False

    def _frames(self, end_us: int) -> None:
        """At least one frame, at most up to end_us: the quiet ones in one run (sitl/quiet.py), up to
        the next heartbeat; the frame a run stops at as _frame would fly it."""
        q, t = self._quiet, self.sim.world.t_us
        if q is None or self._asked or self._last_beat is None or t < self._retry_us:
            self._frame()
            return
        self._beat(t)  # a heartbeat is no request: its frame may fly quiet (a text it queues leaves the
        # endpoint not silent, and QuietFrames.run then flies none)
        from sitl.quiet import STOP_AFTER_LOOP, STOP_IN_FRAME, _frames_before

        m, code = q.run(min(_frames_before(end_us, t), _frames_before(self._last_beat + GCS_BEAT_US, t)))
        if not q.holding:
            self._retry_us = t + QUIET_RETRY_FRAMES * FRAME_US
        if m:
            self._rec.extend(q, m)
        if code == STOP_AFTER_LOOP:  # that frame's Python after its loop
            sim = self.sim
            sim.lockstep.after_frame()
            sim.after_frame()
            self._rec.frame(sim.world.t_us, sim.fc, sim.commander)
        elif code == STOP_IN_FRAME or not m:
            self._frame()

    def _until(self, done, what: str, end_us: int | None = None) -> None:
        """Frames until done() (checked before each; end_us: it holds from then on, not before)."""
        world = self.sim.world
        limit = world.t_us + WAIT_LIMIT_US
        while not done():
            if world.t_us >= limit:
                raise GcsError(f"{what}: not within {WAIT_LIMIT_US * 1e-6:g} s of simulated time")
            self._frames(limit if end_us is None else min(limit, end_us))

    # -- mission.script.Vehicle ------------------------------------------------------------------
    def set_param(self, name: str, value: float) -> None:
        from flightstack.params import ParamError

        self._asked = True
        try:
            self.sim.params.set(name, f32(value))
        except ParamError as e:
            raise GcsError(f"{name}: the vehicle refused {value}: {e}") from None

    def _command(self, what: str, action, *args) -> None:
        from flightstack.commander.commander import CommandRefused

        self._asked = True
        try:
            action(*args)
        except CommandRefused as e:
            raise GcsError(f"{what} refused: {e.reason}") from None

    def set_mode(self, name: str) -> None:
        from flightstack.commander.modes import mode_from_number

        mode = mode_from_number(MODES[name]) if name in MODES else None
        if mode is None:
            raise GcsError(f"{name}: not a mode of this vehicle")
        self._command(f"mode {name}", self.sim.commander.set_mode, mode)

    def arm(self) -> None:
        self._command("arming", self.sim.commander.arm, False)

    def takeoff(self, alt_m: float) -> None:
        self._command("take-off", self.sim.commander.takeoff, f32(alt_m))

    def run_until(self, t_us: int) -> None:
        world = self.sim.world
        self._until(lambda: world.t_us >= t_us, f"simulated time {t_us * 1e-6:.2f} s", t_us)

    def wait_start(self, k: int) -> int:
        found: list[int] = []

        def announced() -> bool:
            found[:] = events.disturbance_starts(self._texts)
            return len(found) > k

        self._until(announced, f"the announcement of disturbance {k + 1}")
        return found[k]

    def wait_disarmed(self) -> None:
        self._until(lambda: not self.sim.fc.armed, "the landing disarm")

    def record(self, mode: str, starts_us: tuple[int, ...]) -> Record:
        r = self._rec
        frames, rotors, targets = r.table(0), r.table(1), r.table(2)
        if len(frames) < 2 or len(rotors) < 2:
            raise GcsError("the vehicle has flown less than two samples of every signal")
        n = self.sim.fc.n_rotors
        return Record(
            mode=mode,
            pitch=r.series(frames[:, 0], frames[:, 1]),
            thrust=r.series(rotors[:, 0], rotors[:, 1 : 1 + n]),
            position=r.series(frames[:, 0], frames[:, 2:5]) if r.flight else None,
            setpoint=r.series(targets[:, 0], targets[:, 1:]) if r.flight and len(targets) else None,
            starts_us=starts_us,
            texts=tuple(self._texts),
        )

    def motor_commands(self) -> Series:
        """Every rotor's motor command 0..1 (telemetry MOT<i>), (n, rotors)."""
        rotors = self._rec.table(1)
        return self._rec.series(rotors[:, 0], rotors[:, 1 + self.sim.fc.n_rotors :])
