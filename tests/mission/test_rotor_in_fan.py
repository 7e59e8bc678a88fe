"""`flightstack trial rotor-in-fan`: the paper's open-loop test (rig locked level, the rotor at the
fixed command of the controller's calm-air balance, the fan's step schedule), and `--set` changing
the world for a run, in process and over MAVLink alike."""

import json
import sys
from pathlib import Path

import numpy as np
import pytest
from pyulog import ULog

from flightstack.cli import main
from mission import protocols, script
from mission.direct_vehicle import DirectVehicle
from mission.trial import run_trial

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "docs" / "validation"))
from rotor_in_fan_prediction import predict  # noqa: E402  (the sourced models' prediction, from the parameter files)

SHORT = dict(runs=1, seed=2)


@pytest.fixture(scope="module")
def default():
    return run_trial("rotor-in-fan", **SHORT)


def calm_thrust(seed):
    """The measured thrust of the free rig held level by the classic controller in calm air."""
    p = protocols.get("rotor-in-fan")
    with DirectVehicle(p, seed, lock_level=False) as v:
        v.set_param("TFB_ENABLE", 0)
        v.run_until(script.ARM_AT_US)
        v.set_mode("STABILIZE")
        v.arm()
        v.run_until(45_000_000)
        thr = v.record("classic", ()).thrust
    return float(np.mean(thr.values[thr.t_us >= 30_000_000, 0]))


def test_open_loop_fields_and_the_calm_balance(default):
    o = default["open_loop"]
    assert o["runs"] == 1 and 0.0 < o["command_throttle"] < 1.0
    # the fixed command makes the thrust the controller holds the free rig with (the paper's "approximately
    # the same thrust as the PID controller without disturbance"): within 1 %
    assert o["thrust_before_n"] == pytest.approx(calm_thrust(SHORT["seed"]), rel=0.01)
    # the air settles after the schedule: the thrust comes back to within 3 % of the value before
    assert o["thrust_after_ratio"] == pytest.approx(1.0, abs=0.03)
    # at 100 % the rotor sits at x = V / v_h past the measured dip (docs/validation/rotor_in_fan_prediction.py,
    # from the parameter files): the mean jet predicts the measured curve's value there. The trial's hold
    # window (the spin-up from 90 % and the 2 Hz filter inside its 1.5 s) reads 0.016 below it in the mean
    # jet (fan_sensitivity, turbulence off: x0.857 against 0.873), one run's spread over the hold is ~0.02,
    # and the jet's turbulence at the rig (0.056 of the mean, in the core) moves it by a few hundredths
    # only; the far-field 0.25 applied at the rig filled it in to x0.96 (dea205c), outside this band.
    # And it fluctuates well above calm air (the 2 Hz-filtered measurement)
    want = predict(o["thrust_before_n"])["ratio_at_x"]
    assert want - 0.045 < o["thrust_at_peak_ratio"] < want + 0.03 and o["thrust_rms_at_peak_ratio"] > 0.03
    # the beam is held: no pitch beyond the IMU's noise
    assert default["modes"]["open-loop"]["max_abs_pitch_deg"] < 1.0 and "comparison" not in default


def test_a_weak_fan_set_from_the_command_line_leaves_the_rotor_in_calm_air(tmp_path, default):
    """--set reaches the world the same way over MAVLink (the child's --set) and in process, and the
    parameters reach the vehicle over the parameter protocol (the SITL's own .ulg logs them)."""
    args = ["trial", "rotor-in-fan", "--runs", "1", "--seed", "2", "--quiet", "--set", "fan.jet.test_speed=0.2", "--set", "TFB_FILT_HZ=3"]
    assert main([*args, "--direct", "--out", str(tmp_path / "d")]) == 0
    assert main([*args, "--ulog", "--out", str(tmp_path / "m")]) == 0  # its vehicle's .ulg, read below
    d, m = (json.loads((tmp_path / k / "summary.json").read_text()) for k in "dm")
    assert d["open_loop"] == m["open_loop"]  # bit-identical both ways
    assert d["set"] == {"fan.jet.test_speed": 0.2, "TFB_FILT_HZ": 3}
    o = d["open_loop"]
    assert o["thrust_at_peak_ratio"] == pytest.approx(1.0, abs=0.02) and o["thrust_rms_at_peak_ratio"] < 0.02
    assert o["thrust_rms_at_peak_ratio"] < default["open_loop"]["thrust_rms_at_peak_ratio"] / 3
    ulog = ULog(str(next((tmp_path / "m" / "logs-open-loop").glob("*.ulg"))))
    changed = {name: value for _, name, value in ulog.changed_parameters}
    assert changed["TFB_FILT_HZ"] == pytest.approx(3.0)
    assert changed["TFB_OUT_MIN"] == pytest.approx(o["command_throttle"], abs=1e-6) == changed["TFB_OUT_MAX"]
    assert {p.name for p in (tmp_path / "d").glob("*.png")} == {"thrust.png"}


def test_the_rotor_side_dropping_is_positive_paper_pitch():
    """The unpowered single-rotor rig: its rotor carries the bias weight, so that end falls to the stop.
    The world says +x end down (internal pitch < 0); the trial reports it positive, as the paper."""
    from mission.analysis import align_record
    from mission.metrics import time_grid

    p = protocols.get("single-rotor-inflow")
    with DirectVehicle(p, 1) as v:
        v.run_until(3_000_000)
        truth = v.sim.world.truth()
        rec = v.record("classic", (2_000_000,))
    assert truth.pitch < 0  # the world's own convention: +x end up positive, so the +x end is down
    hub_x = v.sim.world.plant.vehicle.rotors[0, 0]
    assert hub_x > 0  # rotor 0 sits on the +x end
    a = align_record(rec, time_grid(0.0, 0.5, 100.0), p.pitch_sign)
    assert np.all(a.pitch_deg == pytest.approx(p.limit_deg, abs=2.0))  # at the stop, positive
