"""The dead-motor check over the fan's jet under the rotor-speed loop (issue 18): the rounds of
hover-over-fan under `rpm` (world seed 1, run 1 of the trial, 31.0-32.3 s vehicle time; recorded
by rpm_dip_record.py into rpm_dip.npz) replayed through the frame's health stage
(flightstack/frame.py health_round, the compiled code the flight runs).

At 32.15 s a turbulence dip took half of rotor 0's thrust for ~20 ms while the rotor-speed loop
held its speed, and the body turned towards it: before the ESC-speed gate the check read it as a
dead motor ("Motor 0 failed" at 32.16 s, the failed-rotor law and a landing with no motor fault).
The replay shows both: without the ESC's speed (the check as in the default modes) the verdict
comes at that round; with it, the speed says the motor turns the rotor and nothing is judged."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from flightstack import scheduler
from flightstack.control import thrust_loop as tl
from flightstack.control.outer import Q_MOT
from flightstack.control.thrust_map import thrust_for_throttle
from flightstack.controller import FlightController
from flightstack.frame import health_round
from flightstack.health import loadcell as lc
from flightstack.health.motor import M_FR, SPEED_FRESH_US
from flightstack.params.defs import make_param_table

DATA = Path(__file__).with_name("rpm_dip.npz")
VERDICT_S = 32.147  # the round of the trial's false verdict (announced with the next frame, 32.16 s)


@pytest.fixture(scope="module")
def dip():
    return dict(np.load(DATA))


def _replay(d: dict, speed: bool) -> tuple[list[tuple[int, float]], np.ndarray, np.ndarray]:
    """Every recorded round through health_round from the recorded state at the window's start;
    `speed` False: as if no ESC speed were read. Returns the verdicts (rotor, time s) as they came,
    the lagged throttles of every round and each round's count of rounds in a row that met the
    check's signs (cell and IMU) per rotor."""
    fc = FlightController("quad", make_param_table("quad"))
    a = fc.fast
    a.lc_q[:], a.outer_params[:] = d["lc_q"], d["oq"]
    for name in lc.DET.names:
        a.lc_det[name] = d[f"det_{name}"]
    o = a.outer[0]
    o["mot_u"][:4], o["mot_t"] = d["mot_u0"], d["mot_t0"]
    verdicts, lagged, runs = [], [], []
    for k, t in enumerate(d["t"]):
        a.params[:] = d["p"][k]  # the bus voltage the motor map uses follows the battery
        a.throttle[:], a.loadcell[:], a.inertial[:] = d["throttle"][k], d["loadcell"][k], d["inertial"][k]
        o["alpha"] = d["alpha"][k]
        a.rotor["w"], a.rotor["stamp"] = d["w"][k], d["stamp"][k]
        a.rotor["wseen"] = d["wseen"][k] if speed else 0.0
        before = a.lc_det["fault"].copy()
        health_round(a, float(t))  # the stage takes the frame's arrays as a named tuple (FastPath: the same names)
        lagged.append(o["mot_u"][:4].copy())
        runs.append(o["mot_n"][:4].copy())
        verdicts += [(i, t * 1e-6) for i in range(4) if before[i] == lc.OK and a.lc_det["fault"][i] != lc.OK]
    return verdicts, np.array(lagged), np.array(runs)


def _model(d: dict, k: int, u: float) -> float:
    p = d["p"][k]
    return np.vectorize(lambda x: thrust_for_throttle(x, p[tl.P_KT], p[tl.P_KQ], p[tl.P_LAM], p[tl.P_RES], p[tl.P_VBUS]))(u)


def test_the_recording_is_the_flight_and_holds_the_dip(dip):
    """The replay's lag model is the flight's to the bit, the ESC speed was read (fresh) in every
    round, and the dip is there: at its deepest rotor 0's cell read at most 0.6 of the thrust its
    reported speed makes on the map, kT w^2 (the air, not the motor)."""
    _, lagged, _ = _replay(dip, speed=True)
    np.testing.assert_array_equal(lagged, dip["mot_u"])
    assert np.all(dip["wseen"] == 1.0) and np.all(dip["t"][:, None] - dip["stamp"] <= SPEED_FRESH_US)
    kt = dip["p"][0, tl.P_KT]
    at_speed = (dip["loadcell"][:, 0] + dip["inertial"][:, 0]) / (kt * dip["w"][:, 0] ** 2)
    assert at_speed.min() <= 0.6
    assert np.all(dip["fault"] == lc.OK)  # the flight recorded (with the gate): no verdict


def test_without_the_esc_speed_the_dip_is_the_trials_false_dead_motor(dip):
    verdicts, lagged, _ = _replay(dip, speed=False)
    assert verdicts[:1] == [(0, pytest.approx(VERDICT_S, abs=1e-6))], verdicts
    k = int(np.argmin(np.abs(dip["t"] * 1e-6 - VERDICT_S)))
    model = _model(dip, k, lagged[k, 0])
    cell = dip["loadcell"][k, 0] + dip["inertial"][k, 0]
    speed_thrust = dip["p"][0, tl.P_KT] * dip["w"][k, 0] ** 2
    print(f"at {VERDICT_S} s: cell {cell:.3f} N = {cell / model:.2f} of the lagged model {model:.3f} N; "
          f"kT w^2 {speed_thrust:.3f} N = {speed_thrust / model:.2f} of it")
    fr = dip["oq"][Q_MOT + M_FR]
    assert fr == 0.5 and cell < fr * model  # MOT_FS_FR: read as dead
    assert speed_thrust >= 0.8 * model  # the speed says the motor made its thrust


def test_with_the_esc_speed_no_motor_is_judged(dip):
    """The speed held: the dip met the signs 2 rounds in a row at most, under MOT_FS_HELD_T's 4."""
    verdicts, _, runs = _replay(dip, speed=True)
    held = math.ceil(dip["lc_q"][lc.Q_MOT_HELD_T] * scheduler.LOADCELL_HZ)
    print(f"rounds in a row meeting the signs: at most {runs.max(axis=0)} per rotor; judged at {held}")
    assert verdicts == []
    assert held == 4 and runs[:, 0].max() == 2 and runs[:, 1:].max() == 0
