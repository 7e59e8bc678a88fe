"""Frames the SITL's supervisor need not see, flown in one compiled call (the `--direct` runner's).

Every frame of `flightstack sitl` (sitl/process.py Sitl.step) runs Python between its compiled
parts: the mocap input's write-back and the battery count after the intake, the commander, the
load-cell health after the frame, and a trial's recorder. While the commander holds a position
(flightstack/commander/hold.py) and nothing else has work, that Python does the same on every
frame; `QuietFrames.run` flies such frames in `run_quiet`, each exactly as `Sitl.step` would
(the same compiled intake, commander step and frame, in the same order), and writes the Python
side's state back once at the end. A frame stops the run where its Python side would do more:

- STOP_BEFORE: the frame would set the battery's low verdict (its power readings are checked
  before the intake), or a ring overran: nothing of it ran;
- STOP_IN_FRAME: its intake met a mocap frame only the Python input judges (GatedIntake), or the
  commander would do more than hold (hold_frame False): the intake ran (in part), `Sitl.step`
  flies the frame again from there (its intake is a merge by stamp: it goes on where it stopped);
- STOP_AFTER_LOOP: after its closed loop, a load-cell flag, fault code or failed motor changed
  (the commander and `Sitl._loadcell_health` act on it), or it is the run's last frame: the frame's
  Python after the loop (`Lockstep.after_frame`, `Sitl.after_frame`, the recorder) is the caller's.

What bounds a run (a heartbeat due, SIM_HOLD_AT, a SIM_ schedule's start, World.sync, the GCS
failsafe's timeout, the caller's own horizon) is decided before it, in Python; a request, a
parameter or a fault knob comes only between runs, from the script: it lands on the frame it
would land on frame by frame (tests/sitl/test_quiet.py).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from flightstack.commander.hold import H_FUSED, H_HAS_SP, H_SP, hold_commit, hold_frame, hold_plan
from flightstack.health.battery import C_LEN, NOT_LOW, count_step
from flightstack.scheduler import FRAME_US
from sitl.lockstep import deliver_gated, run_frame
from sitl.mocap_accept import DONE, G_LAST_T, G_N, G_NOW
from sitl.mocap_intake import GatedIntake
from sitl.sensors.clock import H_COUNT, STAMP, visible_end
from sitl.sensors.loadcell import MAX_ROTORS, RING_HEALTHY
from sitl.sensors.power import RING_I, RING_V
from sitl.world import READ_POWER

STOP_BEFORE, STOP_AFTER_LOOP, STOP_IN_FRAME, STOP_OVERRUN = 0, 1, 2, -1
MAX_FRAMES = 100  # most frames a run flies (its arrays' length)
# the run array q (float64): the battery monitor's count (flightstack/health/battery.py C_*, in and
# out) and a copy a frame's power readings are tried on, its limits, and what the frames' Python
# side last saw (in)
Q_COUNT, Q_TRY = 0, C_LEN
Q_LOW_V, Q_TIMER, Q_CAP, Q_LOW_MAH = range(2 * C_LEN, 2 * C_LEN + 4)
Q_ACCEPTED, Q_POWER_N, Q_FAILED = range(Q_LOW_MAH + 1, Q_LOW_MAH + 4)  # out: mocap frames accepted, power readings counted; in: failed field
Q_LC_FAULTS = Q_FAILED + 1  # in: the verdicts the commander announced (VehicleHealth.lc_faults), per rotor
Q_SEEN_FLAGS = Q_LC_FAULTS + MAX_ROTORS  # in: the ADC flags and codes Sitl._loadcell_health saw last
Q_SEEN_CODES = Q_SEEN_FLAGS + MAX_ROTORS
Q_LEN = Q_SEEN_CODES + MAX_ROTORS
O_FRAMES, O_CODE, O_ROTORS, O_SETPOINTS = range(4)  # the out array: frames flown whole, stop, rows written


@njit(cache=True)
def _battery(c, q, ring, first, end):
    """BatteryMonitor.count (its count_step) on the power ring's rows first..end into the count c
    (a view of q: an index would be a literal, a specialisation each): False at the first row that
    sets the low verdict."""
    low_v, timer, cap, low_mah = q[Q_LOW_V], q[Q_TIMER], q[Q_CAP], q[Q_LOW_MAH]
    for j in range(first, end):
        r = j % ring.shape[0]
        if count_step(c, np.int64(ring[r, STAMP]), ring[r, RING_V], ring[r, RING_I], low_v, timer, cap, low_mah) != NOT_LOW:
            return False
    return True


@njit(cache=True)
def _after_loop_quiet(f, q, lc_ring, lc_state, lc_cur, lc_slot, now_us):
    """Whether the Python after this frame's loop has nothing to act on (the commander's load-cell
    verdicts and failed motor, Sitl._loadcell_health's newest round); then the load-cell rounds
    visible at now_us are read (`LoadCells.poll_health`'s cursor advanced)."""
    n = f.enabled.shape[0]
    det = f.lc_det
    for i in range(n):
        if det[i].fault != q[Q_LC_FAULTS + i]:
            return False
    if f.outer[0].failed != q[Q_FAILED]:
        return False
    read = lc_cur[lc_slot]
    k = visible_end(lc_ring, lc_state, np.int64(H_COUNT), read, now_us)
    if k < 0:
        return False  # an overrun: the Python reader raises it
    if k > read:
        r = (k - 1) % lc_ring.shape[0]
        for i in range(n):
            flag = lc_ring[r, RING_HEALTHY + i] != 0.0
            if flag != (q[Q_SEEN_FLAGS + i] > 0.5) or det[i].fault != q[Q_SEEN_CODES + i]:
                return False
    lc_cur[lc_slot] = k
    return True


@njit(cache=True)
def _record(f, h, rec, rot, spt, out, j, now_us, rotors_us, setpoint_us):
    """A trial's recorder after the frame (mission/direct_vehicle.py _Recorder.frame)."""
    o, kx = f.outer[0], f.kf_x
    rec[j, 0], rec[j, 1] = now_us, (o.att[1] if o.imu >= 0.5 else 0.0)
    rec[j, 2], rec[j, 3], rec[j, 4] = kx[0, 0], kx[1, 0], kx[2, 0]
    if now_us % rotors_us == 0:
        r, n = out[O_ROTORS], f.enabled.shape[0]
        rot[r, 0] = now_us
        for i in range(n):
            rot[r, 1 + i], rot[r, 1 + n + i] = f.state[i].meas, f.throttle[i]
        out[O_ROTORS] = r + 1
    if now_us % setpoint_us == 0 and h[H_HAS_SP] > 0.5:
        s = out[O_SETPOINTS]
        spt[s, 0], spt[s, 1], spt[s, 2], spt[s, 3] = now_us, h[H_SP], h[H_SP + 1], h[H_SP + 2]
        out[O_SETPOINTS] = s + 1


@njit(cache=True)
def run_quiet(k, f, g, h, q, lc_ring, lc_state, lc_cur, lc_slot, rec, rot, spt, out, t0_us, n, rotors_us, setpoint_us):
    """Up to n frames from t0_us as Sitl.step flies them while its supervisor holds (module doc);
    out: frames flown whole, the stop (the n-th frame always stops after its loop), rows recorded."""
    out[O_FRAMES] = out[O_ROTORS] = out[O_SETPOINTS] = 0
    reads = k.reads
    # the battery's count, and a copy a frame's power readings are tried on: nothing of a frame that stops before it runs
    count, trial = q[Q_COUNT : Q_COUNT + C_LEN], q[Q_TRY : Q_TRY + C_LEN]
    for j in range(n):
        t = t0_us + j * FRAME_US
        out[O_FRAMES] = j
        p_first = reads[READ_POWER]
        p_end = visible_end(k.pow_r, k.pow_s, np.int64(H_COUNT), p_first, t)
        if p_end > p_first:
            trial[:] = count
        if p_end < 0 or not _battery(trial, q, k.pow_r, p_first, p_end):
            out[O_CODE] = STOP_BEFORE
            return
        g[G_NOW] = t  # Endpoint.t_us during the frame's intake: its start
        code = deliver_gated(k, f, t, g)
        if g[G_N] > 0.0:
            q[Q_ACCEPTED] += g[G_N]
            h[H_FUSED] = max(h[H_FUSED], g[G_LAST_T])  # the failsafe's newest fused exposure
        if code != DONE:
            out[O_CODE] = STOP_IN_FRAME
            return
        _battery(count, q, k.pow_r, p_first, reads[READ_POWER])  # the same rows: no verdict
        q[Q_POWER_N] += reads[READ_POWER] - p_first
        if not hold_frame(h, f, t):
            out[O_CODE] = STOP_IN_FRAME
            return
        if not run_frame(k, f, t, False):
            out[O_CODE] = STOP_OVERRUN
            return
        now = t + FRAME_US
        if j == n - 1 or not _after_loop_quiet(f, q, lc_ring, lc_state, lc_cur, lc_slot, now):
            out[O_CODE] = STOP_AFTER_LOOP
            return
        _record(f, h, rec, rot, spt, out, j, now, rotors_us, setpoint_us)
    out[O_FRAMES] = n  # not reached: the last frame stops after its loop


class QuietFrames:
    """`run_quiet` over a Sitl built for in-process use (no logs or NatNet; no frame is quiet while a
    link or a tlog is on: their telemetry is sent every frame), for a recorder sampling rotors every
    `rotors_us` and the set-point every `setpoint_us`."""

    def __init__(self, sim, rotors_us: int, setpoint_us: int) -> None:
        cells = getattr(sim.world, "loadcells", None)
        if sim.log is not None or sim.natnet is not None or cells is None:
            raise ValueError("quiet frames need the in-process SITL: no logs or NatNet")
        self.sim, self.rotors_us, self.setpoint_us = sim, rotors_us, setpoint_us
        d = cells.delivery
        self._lc = (cells.ring, d.state, d.cursor, d.slot)
        n = sim.fc.n_rotors
        self.rec = np.zeros((MAX_FRAMES, 5))  # t, pitch, position
        self.rot = np.zeros((MAX_FRAMES, 1 + 2 * n))  # t, measured thrust, throttle per rotor
        self.spt = np.zeros((MAX_FRAMES, 4))  # t, set-point position
        self.out = np.zeros(4, dtype=np.int64)
        self.q = np.zeros(Q_LEN)
        self.holding = True  # whether the last run's commander held (False: not worth trying again at once)

    def run(self, limit: int) -> tuple[int, int]:
        """At most `limit` frames: (frames flown whole, the next frame's STOP_*); (0, STOP_BEFORE)
        where the next one is not quiet (`holding` False: the commander's step would not hold).
        Records of the whole frames: rec/rot/spt[:out[...]]."""
        sim = self.sim
        ls, world, cmd = sim.lockstep, sim.world, sim.commander
        t = world.t_us
        self.holding = True
        if limit < 2:
            return 0, STOP_BEFORE
        # a link or tlog reads every frame's telemetry; texts queued (a request, a knob) leave with a whole frame's
        plan = hold_plan(cmd, t) if sim.endpoint.silent else None
        if plan is None:
            self.holding = False
            return 0, STOP_BEFORE
        n = min(limit, MAX_FRAMES, ls.frames_to_sync(), self._bound(t))
        intake = ls.compiled_gated_intake()
        if n < 2 or type(intake) is not GatedIntake or sim.loadcells_seen is None:
            return 0, STOP_BEFORE
        h, carry = plan
        self._load(intake)
        out, q = self.out, self.q
        run_quiet(world.kernel, sim.fc.frame, intake.g, h, q, *self._lc, self.rec, self.rot, self.spt, out, t, n,
                  self.rotors_us, self.setpoint_us)  # fmt: skip
        m, code = int(out[O_FRAMES]), int(out[O_CODE])
        stepped = m + (code == STOP_AFTER_LOOP)  # frames whose commander step ran
        if stepped:
            hold_commit(cmd, h, carry, t + (stepped - 1) * FRAME_US, stepped)
            sim.endpoint.t_us = t + m * FRAME_US  # as a whole frame's telemetry or the next one's poll leaves it
        if q[Q_ACCEPTED] > 0.0:
            intake._accepted(int(q[Q_ACCEPTED]))
        if q[Q_POWER_N] > 0.0:
            self._commit_battery()
        ls.frames += m
        if code == STOP_OVERRUN:
            raise RuntimeError("sensor ring overrun: samples pending beyond a ring's length; poll more often")
        return m, code

    def _bound(self, t: int) -> int:
        """Frames from t before anything the Python side does by the clock: SIM_HOLD_AT, a SIM_
        schedule's start, the GCS failsafe's timeout."""
        sim, n = self.sim, MAX_FRAMES
        due = sim.next_timed_us()
        if due is not None:
            n = min(n, _frames_before(due, t))
        fs, p = sim.commander.failsafes, sim.params.floats
        if int(p["FS_GCS_ENABLE"]) and fs.last_gcs_us is not None:  # frames with t - last <= the timeout
            n = min(n, max(0, int((fs.last_gcs_us + p["FS_GCS_TIMEOUT"] * 1e6 - t) // FRAME_US) + 1))
        return n

    def _load(self, intake: GatedIntake) -> None:
        """q as the Python side stands before the run."""
        sim, q = self.sim, self.q
        # the gate array as feed_mocap would read it: GatedIntake's own halves around its compiled call
        # (`_load` here, `_accepted` after the run), called as its `deliver` calls them; this module is
        # that call's second caller, in the same package, not a reader of the intake's state
        intake._load()
        p = sim.params.floats
        q[Q_COUNT : Q_COUNT + C_LEN] = sim.commander.health.battery.counts
        q[Q_LOW_V], q[Q_TIMER] = p["BATT_LOW_VOLT"], p["BATT_LOW_TIMER"]
        q[Q_CAP], q[Q_LOW_MAH] = p["BATT_CAPACITY"], p["BATT_LOW_MAH"]
        q[Q_ACCEPTED] = q[Q_POWER_N] = 0.0
        failed = sim.commander.failed_motor
        q[Q_FAILED] = 0.0 if failed is None else failed + 1.0
        flags, codes = sim.loadcells_seen
        n = len(flags)
        q[Q_LC_FAULTS : Q_LC_FAULTS + n] = sim.commander.health.lc_faults
        q[Q_SEEN_FLAGS : Q_SEEN_FLAGS + n] = flags
        q[Q_SEEN_CODES : Q_SEEN_CODES + n] = codes

    def _commit_battery(self) -> None:
        """The monitor's state and the newest power reading as the run's counts left them."""
        b = self.sim.commander.health.battery
        b.counts[:] = self.q[Q_COUNT : Q_COUNT + C_LEN]
        self.sim.endpoint.builder.power = b.last


def _frames_before(t_end: int, t: int) -> int:
    """Frames starting at t, t + FRAME_US, ... before t_end."""
    return max(0, -((t - t_end) // FRAME_US))
