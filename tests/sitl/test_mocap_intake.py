"""The SITL's compiled intake (sitl/mocap_intake.py) against the Python path it stands in for
(sitl.process._MocapOverMavlink's methods: Endpoint.feed_mocap per frame): the same flight, with
every mocap fault the fault knobs make and a late stream, gives bit for bit the same estimate and
the same state of the mocap input, the gate, the failsafe's clock, the telemetry's innovation and
power, and the battery monitor, frame by frame. Both the compiled acceptance and the hand-over to
feed_mocap (freeze, jump, late frames, re-acquisition) are exercised, and counted."""

from __future__ import annotations

import numpy as np

from flightstack.commander.modes import Mode
from sitl import mocap_intake
from sitl.process import _MocapOverMavlink, build_sim

# (simulated s from the start, parameter, value): take-off, then each fault in turn, then a
# stream later than EST_MOC_AGE (dropped as late) and back
SCRIPT = [(6.0, "SIM_MOCAP_FAIL", 2), (7.0, "SIM_MOCAP_FAIL", 0), (9.0, "SIM_MOCAP_FAIL", 3), (11.0, "SIM_MOCAP_FAIL", 0),
          (13.0, "SIM_MOCAP_FAIL", 1), (13.5, "SIM_MOCAP_FAIL", 0), (15.0, "SIM_MOCAP_LAT", 300.0),
          (16.0, "SIM_MOCAP_LAT", 0.0)]
END_S = 19.0
PARAMS = {"FS_EKF_ACTION": 0, "EST_MOC_RETRY": 1.0}  # warn only: the faults do not land it; re-acquire soon


def _snapshot(sim) -> tuple:
    ep, cmd = sim.endpoint, sim.commander
    gate, b = cmd.health.gate, cmd.health.battery.state
    return (sim.fc.fast.kf_x.tobytes(), sim.fc.fast.kf_P.tobytes(), tuple(gate.counts), gate._prev_pose, gate._repeats,
            gate._run_start_us, gate._run_last, dict(ep.mocap.last_t_us), ep.mocap.rejected, ep.mocap.late,
            cmd.failsafes.last_mocap_us, ep.builder.innovation, ep.builder.power, b.consumed_mah, b.voltage)


def _fly(compiled: bool, monkeypatch, vehicle: str = "quad") -> tuple[list, int, int]:
    """Every frame's snapshot; the frames the compiled gate took and those it handed over."""
    taken, handed = [0], [0]
    if not compiled:
        monkeypatch.setattr(_MocapOverMavlink, "compiled_intake", lambda self, world: None)
    deliver = mocap_intake.deliver_gated

    def counting(k, f, now_us, g):
        code = deliver(k, f, now_us, g)
        taken[0] += int(g[mocap_intake.G_N])
        handed[0] += code == mocap_intake.STOPPED
        return code

    monkeypatch.setattr(mocap_intake, "deliver_gated", counting)
    sim = build_sim(vehicle, 61, urls=[], log_dir=None, speed=float("inf"))
    try:
        assert (sim.lockstep._gated is not None) == compiled
        for name, value in PARAMS.items():
            sim.params.set(name, value)
        sim.lockstep.run_until(1_000_000)  # the estimator settles on the first frames
        sim.commander.set_mode(Mode.GUIDED if vehicle == "quad" else Mode.STABILIZE)
        sim.commander.arm()
        if vehicle == "quad":
            sim.commander.takeoff(1.0)
        script, frames = list(SCRIPT), []
        while sim.world.t_us < END_S * 1e6:
            while script and sim.world.t_us >= script[0][0] * 1e6:
                sim.params.set(*script.pop(0)[1:])
            sim.step()
            frames.append(_snapshot(sim))
        return frames, taken[0], handed[0]
    finally:
        sim.close()


def test_the_compiled_gate_takes_what_feed_mocap_takes_to_the_bit(monkeypatch):
    with monkeypatch.context() as m:
        python, _, _ = _fly(False, m)
    compiled, taken, handed = _fly(True, monkeypatch)
    assert len(compiled) == len(python)
    first = next((i for i, (a, b) in enumerate(zip(compiled, python)) if a != b), None)
    assert first is None, f"frame {first}: {compiled[first]} != {python[first]}"
    counts = np.array(compiled[-1][2])
    # the faults were seen (frozen, jumps, a re-acquisition) and the late frames dropped
    assert counts[1] > 0 and counts[2] > 0 and counts[4] >= 1 and compiled[-1][9] > 0, (counts, compiled[-1][9])
    # most frames were taken compiled; every frame the Python gate judged otherwise was handed over
    assert taken > 0.9 * counts[0] and handed >= counts[1:].sum() + compiled[-1][8], (taken, handed, counts)


def test_the_wrapper_keeps_its_python_intake_where_it_does_more():
    """No feed (--mocap natnet): no compiled intake (with a log it has one: tests/sitl/test_logged_intake.py)."""
    sim = build_sim("quad", 1, urls=[], log_dir=None, speed=float("inf"), mocap="natnet")
    try:
        assert sim.lockstep._gated is None and not sim.lockstep._compiled_intake
    finally:
        sim.close()


def test_a_frame_no_newer_than_the_senders_last_is_handed_over_and_dropped():
    """The input's per-sender order (MocapInput.take): a frame stamped at the sender's last stamp
    is out of order; the compiled gate hands it to feed_mocap, which drops it and counts it."""
    from sitl.mocap_intake import SENDER
    from sitl.sensors.clock import H_COUNT, STAMP
    from sitl.world import READ_MOCAP

    sim = build_sim("quad", 3, urls=[], log_dir=None, speed=float("inf"))
    try:
        w, ep = sim.world, sim.endpoint
        reads, ring = w.kernel_arrays["reads"], w.mocap.ring
        for _ in range(100):
            sim.step()
        while w.mocap.state[H_COUNT] <= reads[READ_MOCAP]:  # a frame written, not yet delivered
            sim.step()
        row = int(reads[READ_MOCAP])
        stamp = int(ring[row % ring.shape[0], STAMP])
        ep.mocap.last_t_us[SENDER] = stamp
        accepted = sim.commander.health.gate.counts[0]
        while reads[READ_MOCAP] <= row:
            sim.step()
        assert ep.mocap.rejected == 1
        assert sim.commander.health.gate.counts[0] == accepted + int(reads[READ_MOCAP]) - row - 1
    finally:
        sim.close()


def test_a_rigs_frames_are_taken_compiled_as_on_the_ground(monkeypatch):
    """A rig's gate has no estimate to judge against (VehicleHealth.mocap_verdict): the compiled
    input takes its armed frames too, as feed_mocap does, bit for bit."""
    with monkeypatch.context() as m:
        python, _, _ = _fly(False, m, "seesaw")
    compiled, taken, _ = _fly(True, monkeypatch, "seesaw")
    first = next((i for i, (a, b) in enumerate(zip(compiled, python)) if a != b), None)
    assert len(compiled) == len(python) and first is None, f"frame {first}"
    counts = np.array(compiled[-1][2])
    assert counts[1:3].sum() == 0 and taken > 0.9 * counts[0], (taken, counts)
