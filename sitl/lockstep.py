"""The in-process lockstep runner: World + FlightController, no sockets, simulated time only.

    r = Lockstep(world, fc, supervisor=None)
        supervisor: Callable[[int, FlightController], None], called once per 10 ms frame with the
        frame's start time, after the frame's sensor samples reached the controller and before
        its outer step (the commander plugs in here)
    r.t_us            simulated time, integer us (the world's clock)
    r.step_frame()    one outer-loop period: samples -> supervisor -> outer step -> ticks
    r.run_frames(n)   n frames, as n step_frame() calls: those with no Python between them (no
                      supervisor, the compiled intake) up to each World.sync in one compiled call
    r.run_until(t_us) frames until r.t_us >= t_us (through run_frames)
    r.after_frame()   step_frame's tail after the loop (the count, World.sync when due), for a
                      runner that flew the frame's compiled part itself (sitl/quiet.py)
    r.frames          frames run
    r.counts          (thrust-loop steps, load-cell rounds) run by the controller's frame

The frame (docs/architecture.md, "The one frame"): `deliver` hands the IMU/mocap/power samples
that became visible to the controller's compiled intake (flightstack.control.outer) in time-stamp
order, IMU before mocap on equal stamps, so the Kalman filter predicts and fuses in sequence; the
supervisor runs; then `run_frame` runs the controller's frame stages (flightstack/frame.py: the
ones FlightController's typed methods call) between the world's ticks: the outer stage, then per
base tick the thrust tick on every THRUST_DIV-th, the world tick, and each new load-cell round.
Before every thrust tick `deliver_fast` moves the FC gyro samples and ESC replies visible then
into the frame's intake (flightstack/control/modes.py gyro_intake / esc_intake, the code
FlightController.on_gyro / on_esc call), as a hardware port's drivers would at 500 Hz; while no law
or rotor loop reads them (the default modes) the world stops those two sensors and the intake is
skipped (sitl/world.py set_fast_sensors). All take
the world's kernel and the controller's frame bundle (fc.frame, a new one after a filter re-design)
and the time. Without a supervisor `run_frame` runs `deliver` first itself: one compiled call a
frame. Rates come from flightstack.scheduler.

A controller that overrides on_imu/on_mocap/on_power (a recording subclass, the SITL's mocap-over-
MAVLink wrapper with a log), or a world with samples pending in poll_*, gets that frame's samples as
flightstack.types dataclasses through its methods instead (the FC gyro and ESC samples visible at
the frame's start too; later ones always through deliver_fast); the outer step and ticks are the same.
A controller whose `compiled_intake(world)` gives an object keeps the compiled intake: that object's
`deliver(frame, t_us)` does what its methods would (sitl/mocap_intake.py: the SITL's wrapper without
a log, its mocap input compiled for the frames it accepts).
"""

from __future__ import annotations

from typing import Callable

import numpy as np
from numba import njit

from flightstack import scheduler
from flightstack.control.modes import esc_intake, gyro_intake, intake_restart, modes_active
from flightstack.control.outer import imu_in, mocap_in, power_in
from flightstack.controller import FlightController
from flightstack.frame import frame_arrays, loadcell_round_on, outer_stage_on, thrust_tick_on
from flightstack.types import ImuSample
from sitl.mocap_accept import DONE, G_LAST_T, G_N, G_PREV, OVERRUN, STOPPED, accept
from sitl.sensors import esc as esc_sensor
from sitl.sensors.clock import H_COUNT, STAMP, visible_end
from sitl.sensors.fc_gyro import RING_RATES
from sitl.sensors.imu import RING_VALUES
from sitl.sensors.mocap import RING_POS
from sitl.sensors.power import RING_V
from sitl.world import (READ_ESC, READ_GYRO, READ_IMU, READ_MOCAP, READ_POWER, SYNC_TICKS, World, fast_sensors_on,
                        set_fast_sensors, world_tick)  # fmt: skip

Supervisor = Callable[[int, FlightController], None]
# World.sync (noise-block refills) is due at least every SYNC_TICKS base ticks; calling it only
# that often keeps its few microseconds off the other frames. Sensor polls do not depend on it.
SYNC_FRAMES = SYNC_TICKS * scheduler.BASE_TICK_US // scheduler.FRAME_US
_HANDLERS = ("on_imu", "on_mocap", "on_power")
FS = float(scheduler.LOADCELL_HZ)
_OUTER_DIV, _TICK_US, _THRUST_DIV = scheduler.OUTER_DIV, scheduler.BASE_TICK_US, scheduler.THRUST_DIV
_THRUST_DT, _OUTER_DT, _FRAME_US = scheduler.THRUST_DT, scheduler.OUTER_DT, scheduler.FRAME_US
_ESC_VALUES, _ESC_CH = esc_sensor.RING_VALUES, esc_sensor.CH
_OVERRUN = "sensor ring overrun: samples pending beyond a ring's length; poll more often"


@njit(cache=True)
def deliver_gated(k, f, now_us, g):
    """The samples visible at now_us from the world kernel k's IMU, mocap and power rings into the
    frame bundle f's intake (a FlightController's on_imu / on_mocap / on_power); advances k.reads.
    g None: every mocap frame fused as the world gives it. Else each goes through the SITL's mocap
    input first (sitl/mocap_accept.py `accept`, its state in g): STOPPED at a frame it would not
    take (k.reads[READ_MOCAP] is its row; the IMU samples before it are in, the power readings not
    yet). DONE; OVERRUN if a ring overran (nothing read)."""
    reads = k.reads
    i_end = visible_end(k.imu_r, k.imu_s, np.int64(H_COUNT), reads[READ_IMU], now_us)
    m_end = visible_end(k.moc_r, k.moc_s, np.int64(H_COUNT), reads[READ_MOCAP], now_us)
    p_end = visible_end(k.pow_r, k.pow_s, np.int64(H_COUNT), reads[READ_POWER], now_us)
    if i_end < 0 or m_end < 0 or p_end < 0:
        return OVERRUN
    imu_ring, mocap_ring = k.imu_r, k.moc_r
    o, q, kx, kp, kc = f.outer, f.outer_params, f.kf_x, f.kf_P, f.kf_clock
    i, m = reads[READ_IMU], reads[READ_MOCAP]
    ni, nm = imu_ring.shape[0], mocap_ring.shape[0]
    v = RING_VALUES
    if g is not None:
        g[G_N] = 0.0
    while i < i_end or m < m_end:
        if m >= m_end or (i < i_end and imu_ring[i % ni, STAMP] <= mocap_ring[m % nm, STAMP]):
            r = i % ni
            imu_in(o, q, kx, kp, kc, f.inertial, imu_ring[r, STAMP], imu_ring[r, v], imu_ring[r, v + 1],
                   imu_ring[r, v + 2], (imu_ring[r, v + 3], imu_ring[r, v + 4], imu_ring[r, v + 5]),
                   (imu_ring[r, v + 6], imu_ring[r, v + 7], imu_ring[r, v + 8]))  # fmt: skip
            i += 1
        else:
            r = m % nm
            if g is None:  # pruned at compile time: one specialisation each
                position = (mocap_ring[r, RING_POS], mocap_ring[r, RING_POS + 1], mocap_ring[r, RING_POS + 2])
                mocap_in(o, q, kx, kp, kc, mocap_ring[r, STAMP], position)
            else:
                if not accept(g, mocap_ring[r], kx):
                    reads[READ_IMU], reads[READ_MOCAP] = i, m
                    return STOPPED
                mocap_in(o, q, kx, kp, kc, np.float64(g[G_LAST_T]), (g[G_PREV], g[G_PREV + 1], g[G_PREV + 2]))
            m += 1
    power_ring = k.pow_r
    for j in range(reads[READ_POWER], p_end):
        power_in(o, f.params, power_ring[j % power_ring.shape[0], RING_V])
    reads[READ_IMU], reads[READ_MOCAP], reads[READ_POWER] = i_end, m_end, p_end
    return DONE


@njit(cache=True)
def deliver(k, f, now_us):
    """`deliver_gated` without the SITL's mocap input; False (nothing read) if a ring overran."""
    return deliver_gated(k, f, now_us, None) != OVERRUN


@njit(cache=True)
def deliver_fast(k, f, now_us):
    """The FC gyro samples and ESC replies visible at now_us from the world kernel k's rings into the
    frame's intake (flightstack/control/modes.py gyro_intake / esc_intake: FlightController.on_gyro /
    on_esc's code), before a thrust tick; advances k.reads. False if a ring overran."""
    reads = k.reads
    g_end = visible_end(k.gyr_r, k.gyr_s, np.int64(H_COUNT), reads[READ_GYRO], now_us)
    e_end = visible_end(k.esc_r, k.esc_s, np.int64(H_COUNT), reads[READ_ESC], now_us)
    if g_end < 0 or e_end < 0:
        return False
    ls = f.law
    if g_end > reads[READ_GYRO]:
        gr = k.gyr_r
        for j in range(reads[READ_GYRO], g_end):
            r = j % gr.shape[0]
            gyro_intake(ls, gr[r, STAMP], gr[r, RING_RATES], gr[r, RING_RATES + 1], gr[r, RING_RATES + 2])
        reads[READ_GYRO] = g_end
    if e_end > reads[READ_ESC]:
        er, esc = k.esc_r, f.esc
        width = _ESC_CH * esc.shape[0]
        for j in range(reads[READ_ESC], e_end):
            r = j % er.shape[0]
            esc_intake(ls, esc, er[r, STAMP], er[r, _ESC_VALUES : _ESC_VALUES + width])
        reads[READ_ESC] = e_end
    return True


@njit(cache=True)
def run_frame(k, f, t0_us, intake):
    """The controller's frame f (flightstack/frame.py) against the world kernel k from t0_us: with
    `intake`, first the IMU/mocap/power samples visible at t0_us into the controller's intake
    (deliver, in the same compiled call: one call a frame to dispatch and unbox), then the outer
    stage, then OUTER_DIV base ticks: on every THRUST_DIV-th the FC gyro / ESC samples visible then
    into the intake (while a law reads them; the world stops those sensors otherwise) and the thrust
    tick, the world tick (on the throttles), and the load-cell round it converted, if any, stamped
    at the tick's end. False (stopped there) if a ring overran. The rates are flightstack.scheduler's
    (module constants, folded in at compile time)."""
    if intake and not deliver(k, f, t0_us):
        return False
    # the FC gyro and ESC telemetry sample only while a law or rotor loop reads them (modes_active:
    # chosen or handing back; the default modes read neither); one check a frame, none a tick
    fast = modes_active(f.law_q, f.law[0])
    if fast != fast_sensors_on(k):
        set_fast_sensors(k, fast, t0_us)
        if fast:
            intake_restart(f.law[0], f.rotor)
    a = frame_arrays(f)  # the stages' arrays, read once a frame (flightstack/frame.py FrameArrays)
    outer_stage_on(a, t0_us, _OUTER_DT)
    throttle, loadcell = a.throttle, a.loadcell
    for j in range(_OUTER_DIV):
        t = t0_us + j * _TICK_US
        if (t // _TICK_US) % _THRUST_DIV == 0:
            if fast and not deliver_fast(k, f, t):
                return False
            thrust_tick_on(a, t, _THRUST_DT)
        if world_tick(k, throttle, t, loadcell):
            loadcell_round_on(a, t + _TICK_US, FS)
    return True


@njit(cache=True)
def run_frames(k, f, t0_us, n):
    """n frames from t0_us, each `run_frame` with its intake, in one compiled call (for frames with no
    Python between them: no supervisor, no World.sync). The frames flown whole: n, or the index of the
    one in which a ring overran (stopped there, as run_frame stops)."""
    for j in range(n):
        if not run_frame(k, f, t0_us + j * _FRAME_US, True):
            return j
    return n


class Lockstep:
    def __init__(self, world: World, fc: FlightController, supervisor: Supervisor | None = None) -> None:
        if world.n_rotors != fc.n_rotors:
            raise ValueError(f"world has {world.n_rotors} rotors, flight controller {fc.n_rotors}")
        if world.t_us % scheduler.FRAME_US:
            raise ValueError(f"world time {world.t_us} us is not on a {scheduler.FRAME_US} us frame boundary")
        self.world = world
        self.fc = fc
        self.supervisor = supervisor
        self.frames = 0
        # samples go through the compiled intake unless the controller handles them itself; a
        # wrapper that does may give its own compiled equivalent (sitl.process: the mocap input)
        make_intake = getattr(fc, "compiled_intake", None)
        self._gated = make_intake(world) if make_intake is not None else None
        self._compiled_intake = self._gated is not None or all(
            getattr(type(fc), h, None) is getattr(FlightController, h) for h in _HANDLERS)

    @property
    def t_us(self) -> int:
        return self.world.t_us

    @property
    def counts(self) -> np.ndarray:
        return self.fc.fast.counts

    def _compiled_now(self) -> bool:
        """Whether the next frame's samples go through the compiled intake (the world delivers them
        to its rings, and the controller handles none itself)."""
        return self._compiled_intake and self.world.delivered_sensors() is not None

    def _deliver(self, t_us: int) -> None:
        w, fc = self.world, self.fc
        if self._compiled_now():
            gated = self._gated
            if not (gated.deliver(fc.frame, t_us) if gated is not None else deliver(w.kernel, fc.frame, t_us)):
                raise RuntimeError(_OVERRUN)
            return
        for s in sorted(w.poll_imu() + w.poll_mocap(), key=_stamp):
            if type(s) is ImuSample:
                fc.on_imu(s)
            else:
                fc.on_mocap(s)
        for s in w.poll_power():
            fc.on_power(s)
        for s in w.poll_fc_gyro():  # those visible now; the frame's later ones go in before each
            fc.on_gyro(s)  # thrust tick (deliver_fast)
        for s in w.poll_esc():
            fc.on_esc(s)

    def _fused(self) -> bool:
        """Whether the next frame is one compiled call (`run_frame` with its intake inside): no
        supervisor between the samples and the outer step, no SITL mocap input in front of the
        fusion, the samples through the compiled intake (each call costs ~1.5 us to dispatch and unbox)."""
        return self.supervisor is None and self._gated is None and self._compiled_now()

    def step_frame(self) -> None:
        w = self.world
        t = w.t_us
        fused = self._fused()
        if not fused:
            self._deliver(t)
            if self.supervisor is not None:
                self.supervisor(t, self.fc)
        if not run_frame(w.kernel, self.fc.frame, t, fused):
            raise RuntimeError(_OVERRUN)
        self.after_frame()

    def after_frame(self) -> None:
        """A frame's end after its closed loop: counted, the world synced when due (step_frame's
        tail; sitl/quiet.py runs frames up to here)."""
        self.frames += 1
        if self.frames % SYNC_FRAMES == 0:
            self.world.sync()

    def frames_to_sync(self) -> int:
        """Frames up to and including the next one that ends with World.sync."""
        return SYNC_FRAMES - self.frames % SYNC_FRAMES

    def compiled_gated_intake(self):
        """The controller's compiled intake object (`compiled_intake`) while the next frame's samples
        go through it, else None."""
        return self._gated if self._gated is not None and self._compiled_now() else None

    def run_frames(self, n: int) -> None:
        """n frames, exactly as n step_frame() calls fly them. While they are fused (`_fused`: no
        Python of the runner's between its samples and its ticks), the frames up to the next
        World.sync go in one compiled call (`run_frames`): ~3 us of dispatch, unboxing and Python
        a frame saved (docs/architecture.md "Speed"); otherwise frame by frame."""
        if n < 0:
            raise ValueError(f"frames to run must be >= 0, got {n}")
        w = self.world
        while n > 0:
            if not self._fused():  # nothing but World.sync and the polls' pending rows change it
                self.step_frame()
                n -= 1
                continue
            m = min(n, self.frames_to_sync())
            done = run_frames(w.kernel, self.fc.frame, w.t_us, m)
            self.frames += done  # after_frame's count; m <= frames_to_sync: no sync falls inside the batch
            if done < m:
                raise RuntimeError(_OVERRUN)
            if self.frames % SYNC_FRAMES == 0:
                w.sync()
            n -= m

    def run_until(self, t_us: int) -> None:
        """Frames until t_us (run_frames: the frames left, rounded up)."""
        left = t_us - self.world.t_us
        if left > 0:
            self.run_frames(-(-left // scheduler.FRAME_US))


def _stamp(s) -> int:
    return s.t_us
