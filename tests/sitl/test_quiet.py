"""Quiet frames (sitl/quiet.py, flightstack/commander/hold.py) against the frames they stand for:
the same `--direct` flight flown frame by frame through Sitl.step and with the quiet runs gives
every recorded sample (each frame's pitch and position, the rotors', the set-points, the texts
with their times) and the whole state at each of the script's instants and at the end (the
controller's and the world's arrays, the commander, its health monitors and failsafes, the mocap
input and gate, the battery, the load-cell reader, the lockstep's frame count) bit for bit.

The script asks for things mid-hold, where a run would be under way: a gain change, a load-cell
fault (its ADC saturates: the run stops after that frame's loop), a mode change and a SIM_ knob
past the vehicle's API (their texts leave with the next frame's telemetry either way), a frozen mocap
stream (the intake hands frames over: a run stops inside the frame), a stream that stops (the
hold ends inside a frame once the mocap is no longer fresh), a battery limit above the bus
voltage (its timer runs out: a run stops before the frame that sets the verdict) and the landing
it starts; each lands on the frame it lands on frame by frame."""

from __future__ import annotations

import collections

import numpy as np
import pytest

from flightstack.commander import hold
from flightstack.commander.commander import LAND_PUSH_M, ON_GROUND_ALT_M, ON_GROUND_VZ
from flightstack.commander.modes import Mode
from mission import protocols
from mission.direct_vehicle import DirectVehicle
from sitl import quiet

# (simulated s, what): requests at the instant run_until reaches
SCRIPT = [(7.0, ("param", "POS_XY_P", 1.2)), (9.0, ("param", "SIM_LC_FTYPE", 3)), (9.0, ("param", "SIM_LC_FAIL", 2)),
          (11.5, ("commander", "LOITER")), (12.0, ("knob", "SIM_MOCAP_LAT", 0.0)),
          (13.0, ("param", "SIM_MOCAP_FAIL", 2)), (13.3, ("param", "SIM_MOCAP_FAIL", 0)),
          (14.0, ("param", "SIM_MOCAP_FAIL", 1)), (14.8, ("param", "SIM_MOCAP_FAIL", 0)),
          (16.0, ("param", "BATT_LOW_TIMER", 1.5)), (16.0, ("param", "BATT_LOW_VOLT", 20.0)), (19.0, ("mode", "LAND"))]


def _state(v: DirectVehicle) -> str:
    sim = v.sim
    cmd, ep = sim.commander, sim.endpoint
    health, gate, b = cmd.health, cmd.health.gate, cmd.health.battery
    arrays = [a.tobytes() for a in sim.fc.fast] + [a.tobytes() for a in sim.world.kernel_arrays.values()]
    skip = {"fc", "params", "_p", "health", "failsafes", "executor", "_memo", "_memo_of", "_limits_now", "origin"}
    commander = {k: x for k, x in vars(cmd).items() if k not in skip}
    fs = cmd.failsafes
    rest = (fs.last_gcs_us, fs.last_mocap_us, fs.gcs_lost, fs.mocap_lost, b.counts.tobytes(), b.state,
            health.lc_faults, health.avoiding, health.breached, health.log,
            tuple(gate.counts), gate._prev_pose, gate._repeats,
            dict(ep.mocap.last_t_us), ep.builder.innovation, ep.builder.power, ep.t_us, sim._loadcells_seen,
            sim.world.loadcells.delivery.read, sim.lockstep.frames, sim.world.t_us)
    return repr((arrays, commander, rest))


# the seesaw rig levelled in STABILIZE: plate cycles, a gain change and a load-cell fault mid-run
RIG_SCRIPT = [(3.0, ("param", "SIM_PLATE_SEQ", 2)), (5.0, ("param", "ATT_P_P", 0.3)),
              (7.0, ("param", "SIM_LC_FAIL", 1)), (9.0, ("param", "SIM_LC_FAIL", 0))]


def _fly(use_quiet: bool, rig: bool = False) -> tuple[list[str], object, object]:
    v = DirectVehicle(protocols.get("seesaw-inflow" if rig else "hover-over-fan"), seed=3, quiet=use_quiet)
    states = []
    try:
        v.set_param("FS_EKF_ACTION", 0)  # the mocap's loss is announced, not landed on
        v.set_mode("STABILIZE" if rig else "GUIDED")
        v.run_until(500_000)
        v.sim.params.set("SIM_MOCAP_LAT", 0.0)  # a knob past the vehicle's API while disarmed: its text waits
        v.run_until(1_000_000)
        states.append(_state(v))
        v.arm()
        if not rig:
            v.takeoff(1.0)
        for t_s, (kind, *what) in RIG_SCRIPT if rig else SCRIPT:
            v.run_until(int(t_s * 1e6))
            states.append(_state(v))
            if kind == "param":
                v.set_param(*what)
            elif kind == "mode":
                v.set_mode(*what)
            elif kind == "commander":  # past the vehicle's API: the commander's text waits for a whole frame
                v.sim.commander.set_mode(Mode[what[0]])
            else:  # a SIM_ knob past the vehicle's API: its announcement too
                v.sim.params.set(*what)
        v.run_until(12_000_000) if rig else v.wait_disarmed()
        states.append(_state(v))
        return states, v.record("thrust", ()), v.motor_commands()
    finally:
        v.close()


def _both(rig: bool) -> tuple:
    stops = collections.Counter()
    run, frame = quiet.QuietFrames.run, DirectVehicle._frame

    def counting(self, limit):
        m, code = run(self, limit)
        stops["frames"] += m
        stops[code, m > 0] += 1
        return m, code

    def one_by_one(self):  # a frame through Sitl.step armed on the ground (after a landing's touchdown)
        if self.sim.fc.armed and self.sim.commander.landed:
            stops["landed", self._quiet is not None] += 1
        frame(self)

    quiet.QuietFrames.run, DirectVehicle._frame = counting, one_by_one
    try:
        python = _fly(False, rig)
        assert set(stops) <= {("landed", False)}
        batched = _fly(True, rig)
    finally:
        quiet.QuietFrames.run, DirectVehicle._frame = run, frame
    return python, batched, stops


@pytest.fixture(scope="module")
def flights():
    return _both(False)


def _assert_same(python, batched) -> None:
    (states, rec, mot), (q_states, q_rec, q_mot) = python, batched
    assert len(q_states) == len(states)
    first = next((i for i, (a, b) in enumerate(zip(q_states, states)) if a != b), None)
    assert first is None, f"state differs at the script's step {first}"
    for name in ("pitch", "thrust", "position", "setpoint"):
        a, b = getattr(q_rec, name), getattr(rec, name)
        if b is None:  # a rig's record has no position or set-point
            assert a is None, name
            continue
        assert np.array_equal(a.t_us, b.t_us) and a.values.tobytes() == b.values.tobytes(), name
    assert np.array_equal(q_mot.t_us, mot.t_us) and q_mot.values.tobytes() == mot.values.tobytes()
    assert q_rec.texts == rec.texts


def test_quiet_runs_fly_the_frames_of_sitl_step_to_the_bit(flights):
    python, batched, _ = flights
    _assert_same(python, batched)
    texts = [text for _, text in python[1].texts]
    # the script's events happened (so the comparison covers them): the saturated ADC's bypass, the
    # frozen stream's rejections, the battery failsafe and its landing
    assert any("load cell 1 ADC SATURATED" in s for s in texts), texts
    assert (510_000, "SIM: mocap latency +0 ms at t_us=500000") in python[1].texts, python[1].texts
    assert (11_510_000, "Mode LOITER") in python[1].texts, python[1].texts
    assert (12_010_000, "SIM: mocap latency +0 ms at t_us=12000000") in python[1].texts, python[1].texts
    assert any("EKF failsafe: mocap position lost" in s for s in texts), texts
    assert any("Battery failsafe" in s for s in texts) and "Landed: disarming" in texts[-1], texts


def test_most_frames_fly_quiet_and_every_stop_is_met(flights):
    (_, rec, _), _, stops = flights
    frames = len(rec.pitch.t_us)
    assert stops["frames"] > 0.5 * frames, (stops, frames)
    # runs stopped by the Python side's work inside a frame and after a frame's loop (besides their
    # last frames), and before a frame (the battery verdict) after flying some
    assert stops[quiet.STOP_IN_FRAME, True] >= 1 and stops[quiet.STOP_AFTER_LOOP, True] >= 20, stops
    assert stops[quiet.STOP_BEFORE, True] >= 1, stops


def test_the_ground_between_touchdown_and_disarm_flies_quiet(flights):
    """CMD_DISARM_DLY (1 s) on the ground after the landing's touchdown: frame by frame ~100 frames,
    with quiet runs only the disarm's frame goes through Sitl.step."""
    *_, stops = flights
    assert stops["landed", False] >= 90 and stops["landed", True] == 1, stops


def test_a_new_load_cell_round_with_other_flags_or_codes_ends_a_run_where_sitl_reads_it():
    """`_after_loop_quiet` against Sitl._loadcell_health's reader (LoadCells.poll_health): with the
    flags and codes it saw last, it reads the rounds to where poll_health reads them; one flag or
    code other than those, and it stops with nothing read."""
    v = DirectVehicle(protocols.get("hover-over-fan"), seed=3)
    try:
        sim, qf = v.sim, v._quiet
        v.run_until(300_000)
        qf._load(sim.lockstep.compiled_gated_intake())
        sim.lockstep.step_frame()  # a frame up to the end of its loop: its rounds wait for the reader
        now, d = sim.world.t_us, sim.world.loadcells.delivery
        before = d.read

        def after_loop():
            return quiet._after_loop_quiet(sim.fc.frame, qf.q, *qf._lc, now)

        for index in (quiet.Q_SEEN_FLAGS + 1, quiet.Q_SEEN_CODES + 2, quiet.Q_LC_FAULTS, quiet.Q_FAILED):
            was = qf.q[index]
            qf.q[index] = 1.0 - was if index == quiet.Q_SEEN_FLAGS + 1 else 3.0
            assert not after_loop() and d.read == before, index
            qf.q[index] = was
        assert after_loop() and d.read > before
        read = d.read
        d.read = before
        assert sim.world.loadcells.poll_health(now) == sim._loadcells_seen[0] and d.read == read
    finally:
        v.close()


def test_a_levelled_rig_flies_quiet_to_the_bit():
    python, batched, stops = _both(True)
    _assert_same(python, batched)
    texts = [text for _, text in python[1].texts]
    assert any("plate cycle x2 started" in s for s in texts) and any("Load cell 0" in s for s in texts), texts
    assert stops["frames"] > 0.8 * len(python[1].pitch.t_us), stops


@pytest.mark.parametrize("height, vz, after_s, quiet_frame", [
    (0.0, 0.0, 0.5, True),  # resting, the disarm not yet due: a hold
    (0.5 * ON_GROUND_ALT_M, -0.5 * ON_GROUND_VZ, 0.99, True),
    (1.5 * ON_GROUND_ALT_M, 0.0, 0.5, False),  # lifted off the rest: _detect_landing forgets the touchdown
    (0.0, 1.5 * ON_GROUND_VZ, 0.5, False),  # moving
    (0.0, 0.0, 1.0, False),  # CMD_DISARM_DLY reached: the disarm
])
def test_the_ground_step_holds_only_what_detect_landing_leaves_alone(height, vz, after_s, quiet_frame):
    """`_moving_step` on the ground after the touchdown (CMD_DISARM_DLY 1 s) against
    Commander._detect_landing's rule: a hold while resting (within ON_GROUND_ALT_M of home, vertical
    speed under ON_GROUND_VZ) and before the disarm is due, else the frame goes to Commander.step."""
    h = np.zeros(hold.H_LEN)
    h[hold.H_LANDING] = h[hold.H_LANDED] = 1.0
    h[hold.H_HOME_Z], h[hold.H_GROUND_SINCE], h[hold.H_DISARM_US] = 0.0, 20_000_000.0, 1e6
    h[hold.H_GOAL + 2], h[hold.H_DT] = LAND_PUSH_M, 0.01
    h[hold.H_LIM : hold.H_LIM + 5] = 1.0, 1.0, 0.5, 2.0, 2.0
    kx = np.zeros((3, 3))
    kx[2, 0], kx[2, 1] = -height, vz  # NED: up is -z
    assert hold._moving_step(h, kx, np.int64(20_000_000 + round(after_s * 1e6))) is quiet_frame
