"""The assembled World: clocks and delivery, determinism, the paper's disturbances at a rotor."""

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from sitl.config import ConfigError
from sitl.environment.fan_params import P_STEP_US
from sitl.physics import layout as L
from sitl.physics.rotor import ground_effect, hover_induced
from sitl.world import TARE_US, World, world_tick

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "docs" / "validation"))
from rotor_in_fan_prediction import predict  # noqa: E402  (the sourced models' prediction, from the parameter files)


def trace(world, ticks, throttle, frame):
    """Truth and every sample over `ticks`, advancing `frame` ticks at a time."""
    out = []
    for _ in range(ticks // frame):
        world.advance(frame, throttle)
        out.append(world.truth())
    return out, world.poll_imu(), world.poll_mocap(), world.poll_power(), world.poll_loadcell()


def disturbed(seed):
    w = World("quad", seed)
    w.set_fan_throttle(60.0)
    w.set_wind(2.0, 90.0, 0.5)
    return w


def test_same_seed_is_bit_identical_whatever_the_frame_length():
    a = trace(disturbed(11), 1200, [0.56] * 4, 10)
    b = trace(disturbed(11), 1200, [0.56] * 4, 300)
    assert a[0][-1] == b[0][-1]
    assert a[1:] == b[1:]  # every IMU, mocap, power and load-cell sample, bit for bit


def test_different_seed_gives_a_different_trace():
    a = trace(disturbed(11), 600, [0.56] * 4, 100)
    b = trace(disturbed(12), 600, [0.56] * 4, 100)
    assert a[0][-1].position != b[0][-1].position
    assert a[4] != b[4]


def test_world_tick_contract_clock_and_loadcell_rounds():
    w = World("seesaw", 3)
    assert w.t_us == TARE_US  # load cells tared at rest first
    out = np.zeros(2)
    rounds, stamps = [], []
    for k in range(1000):
        t = w.t_us
        if world_tick(w.kernel, np.array([0.3, 0.3]), t, out):
            rounds.append(t + 1000)
        assert w.t_us == t + 1000
        if k % 10 == 9:  # a 10 ms frame, as the lockstep runs it
            w.sync()
            stamps += [s.t_us for s in w.poll_loadcell()]
    assert len(rounds) == 320  # 320 Hz over one second
    assert stamps == [(k * 1_000_000) // 320 for k in range(33, 353)]  # the round at 100 ms went into the tare
    # each round is written at the first tick at or after its stamp
    assert all(0 <= r - s < 1000 for r, s in zip(rounds, stamps))


def test_samples_arrive_after_their_latency_in_order():
    w = World("quad", 4)
    w.advance(20, [0.0] * 4)
    imu, mocap, power = w.poll_imu(), w.poll_mocap(), w.poll_power()
    assert all(s.t_us + w.imu.params[1] <= w.t_us for s in imu)
    assert all(s.t_us + w.mocap.params[1] <= w.t_us for s in mocap)
    assert all(s.t_us + w.power.params[1] <= w.t_us for s in power)
    w.advance(1000, [0.0] * 4)
    stamps = [s.t_us for s in w.poll_imu()]
    assert stamps == sorted(stamps) and len(stamps) == 100
    assert len(w.poll_power()) == 100


def test_samples_drained_while_nobody_polls_are_the_ones_polled_every_frame():
    # the plant alone for 3 s drains each half-full ring into the pending rows (World.sync) several
    # times (the FC gyro's ring holds ~1 s); polled at the end they are every sample, in order,
    # bit for bit those a world polled every 10 ms frame hands out
    polls = ("poll_imu", "poll_mocap", "poll_power", "poll_fc_gyro", "poll_esc")
    every_frame, at_the_end = World("quad", 5), World("quad", 5)
    got = {name: [] for name in polls}
    for _ in range(300):
        every_frame.advance(10, [0.56] * 4)
        for name in polls:
            got[name] += getattr(every_frame, name)()
    at_the_end.advance(3000, [0.56] * 4)
    for name in polls:
        assert repr(getattr(at_the_end, name)()) == repr(got[name]), name  # repr: exact floats, and a lost ESC reply's NaN
    assert [len(got[name]) for name in ("poll_imu", "poll_power", "poll_fc_gyro", "poll_esc")] == [300, 300, 3000, 1500]
    assert at_the_end.delivered_sensors() is not None  # nothing left pending


def test_quad_rests_on_the_ground_and_the_imu_reads_gravity():
    w = World("quad", 5)
    w.advance(500, [0.0] * 4)
    t = w.truth()
    assert t.position[2] == pytest.approx(-0.05) and t.velocity == (0.0, 0.0, 0.0)
    az = np.mean([s.accel[2] for s in w.poll_imu()])
    assert az == pytest.approx(-9.80665, abs=0.2)  # IMU bias std 0.05 m/s^2, noise averaged out
    lc = w.poll_loadcell()
    assert abs(np.mean([s.thrust for s in lc])) < 0.05  # tared, rotors stopped


STEADY_JET = {f"fan.jet.{k}": 0.0 for k in ("exit_intensity", "turbulence_intensity", "shear_intensity")}  # the mean jet alone: x is one number, the prediction's


def _batch_se(trace, batches=10):
    """Standard error of the mean of a correlated trace (batch means)."""
    means = np.asarray(trace)[: len(trace) // batches * batches].reshape(batches, -1).mean(axis=1)
    return float(np.std(means, ddof=1) / math.sqrt(batches))


def test_full_fan_under_a_locked_rotor_loses_thrust_as_measured():
    """The paper's open-loop test: constant PWM, beam held level, the fan at full throttle in the mean
    jet. The sourced models predict, from the parameter files alone (docs/validation/
    rotor_in_fan_prediction.py), the disc-averaged inflow of the Albertson jet, the rotor's v_h at its
    speed, x = V / v_h, and the measured curve's mean and RMS there (thrust over the calm thrust at
    that speed: the curve is at constant speed); the world must give them. At constant PWM the
    rotor speeds up in the jet, since its torque falls there (sitl/physics/rotor.py aero_torque)."""
    w = World("single-rotor", 6, lock_level=True, overrides=STEADY_JET)
    calm = World("single-rotor", 6, lock_level=True, overrides=STEADY_JET)
    w.set_fan_throttle(100.0)
    for world in (w, calm):
        world.advance(3000, [0.48])
    trace, calm_trace, ratio, speed, calm_speed = [], [], [], [], []
    for _ in range(300):
        for world, out, om in ((w, trace, speed), (calm, calm_trace, calm_speed)):
            world.advance(10, [0.48])
            out.append(world.truth().rotor_thrust[0])
            om.append(world.truth().rotor_speed[0])
        ratio.append(-w.plant.a[0, L.A_CLIMB] / hover_induced(w.plant.p, w.plant.x[L.X_OMEGA]))
    t_calm, w_calm, speed = np.mean(calm_trace), np.mean(calm_speed), np.array(speed)
    trace = np.array(trace) / (t_calm * (speed / w_calm) ** 2)
    assert 1.005 < speed.mean() / w_calm < 1.05  # measured 1.018: the jet's descent lowers the torque
    want = predict(t_calm * (speed.mean() / w_calm) ** 2, STEADY_JET)
    assert t_calm == pytest.approx(0.120 * 9.80665, rel=0.1)  # ~120 g at mid throttle
    assert np.mean(ratio) == pytest.approx(want["x"], rel=2e-3)  # the jet's inflow over the rotor's v_h
    assert abs(trace.mean() - want["ratio_at_x"]) < 3.0 * _batch_se(trace)  # the measured curve's mean there
    assert np.std(trace) == pytest.approx(want["rms_at_x"], rel=0.15)  # and its measured RMS


def test_steady_crosswind_at_rotor0_pitches_the_beam_nose_up():
    """Hub moment and H-force: a steady (turbulence-free) jet along the beam onto rotor 0 lifts the +x end
    (azimuth 0; the shipped reading blows across the beam, fan.toml jet.crosswind_azimuth)."""
    steady = {**STEADY_JET, "fan.jet.crosswind_azimuth": 0.0}
    calm = World("seesaw", 7, overrides=steady)
    wind = World("seesaw", 7, overrides=steady)
    wind.set_fan_placement("crosswind-rotor0")
    wind.set_fan_throttle(100.0)
    for w in (calm, wind):
        w.advance(4000, [0.33, 0.33])
    assert calm.truth().pitch == 0.0
    assert wind.truth().pitch > math.radians(0.2)


def test_plate_under_rotor0_gives_cheeseman_bennett_ground_effect():
    w = World("seesaw", 8, lock_level=True)
    w.advance(1500, [0.33, 0.33])
    before = w.truth().rotor_thrust
    w.start_plate_cycle(1)
    w.advance(2500, [0.33, 0.33])  # plate in (1.6 s travel), waiting under the rotor
    after = w.truth().rotor_thrust
    expected = ground_effect(w.plant.p, 0.11) / ground_effect(w.plant.p, w.plant.a[0, L.A_HUB + 2] * -1)
    assert after[0] / before[0] == pytest.approx(expected, rel=1e-3)
    assert after[1] == pytest.approx(before[1], rel=1e-6)  # the other rotor is not over the plate


def test_bad_arguments_and_overrides_fail_naming_the_key():
    with pytest.raises(ValueError, match="vehicle"):
        World("hexa", 0)
    with pytest.raises(ValueError, match="loadcell"):
        World("quad", 0, loadcell="strain")
    with pytest.raises(ConfigError, match="body.mass"):
        World("quad", 0, overrides={"quad.body.mass": -1.0})
    with pytest.raises(ConfigError, match="jet.test_speed"):
        World("quad", 0, overrides={"fan.jet.test_speed": -9.0})
    with pytest.raises(ConfigError, match="nosuch"):
        World("quad", 0, overrides={"rotor.nosuch": 1.0})
    w = World("quad", 0)
    with pytest.raises(ValueError, match="throttle"):
        w.advance(1, [0.5, 0.5])
    with pytest.raises(ValueError, match="placement"):
        w.set_fan_placement("above")


def test_fan_schedule_disturbs_thrust_at_the_top_and_it_recovers_after():
    """The paper's open-loop run: thrust is disturbed most at peak inflow and returns once the air settles."""
    w = World("single-rotor", 9, lock_level=True, overrides=STEADY_JET)
    w.advance(2000, [0.48])
    calm = w.truth().rotor_thrust[0]
    w.start_fan_schedule()
    trace = []
    for _ in range(w.fan_schedule_duration_us // 10_000):
        w.advance(10, [0.48])
        trace.append(w.truth().rotor_thrust[0])
    trace = np.array(trace)
    step = int(w.fan.params[P_STEP_US]) // 10_000  # schedule step length in 10 ms frames
    top = trace[10 * step + step // 2 : 11 * step] / calm  # the 100 % hold after ten ascending steps, spun up
    want = predict(calm, STEADY_JET)  # the mean falls at the top to the measured curve at the jet's x ...
    assert abs(top.mean() - want["ratio_at_x"]) < 3.0 * _batch_se(top, 5)
    assert np.std(top) == pytest.approx(want["rms_at_x"], rel=0.25)  # ... and fluctuates as measured there
    settled = trace[-100:]  # the last second of the schedule's settled air
    assert settled.mean() == pytest.approx(calm, rel=0.02)
