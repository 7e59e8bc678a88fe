"""FlightController: composition, live parameters, arming, per-rotor fallback, signals."""

from __future__ import annotations

import numpy as np
import pytest

from flightstack.control import thrust_loop as tl
from flightstack.controller import FlightController
from flightstack.params.defs import make_param_table
from flightstack.params.table import ParamError
from flightstack.types import AttitudeSetpoint, ImuSample, LoadCellSample, MocapSample, PositionSetpoint, PowerSample

G = 9.80665


def hovering_quad() -> FlightController:
    fc = FlightController("quad", make_param_table("quad"))
    fc.on_mocap(MocapSample(0, (0.0, 0.0, -1.0), (1.0, 0.0, 0.0, 0.0)))
    fc.on_imu(ImuSample(10_000, 0.0, 0.0, 0.0, (0.0, 0.0, 0.0), (0.0, 0.0, -G)))
    fc.on_mocap(MocapSample(10_000, (0.0, 0.0, -1.0), (1.0, 0.0, 0.0, 0.0)))
    return fc


def test_vehicles_and_bad_input():
    assert [FlightController(v, make_param_table(v)).n_rotors for v in ("quad", "seesaw", "single-rotor")] == [4, 2, 1]
    with pytest.raises(ValueError, match="vehicle"):
        FlightController("hexa", make_param_table("quad"))
    with pytest.raises(ValueError, match="vehicle"):
        make_param_table("hexa")
    fc = FlightController("seesaw", make_param_table("seesaw"))
    with pytest.raises(ValueError, match="rotor 2"):
        fc.set_loadcell_health(2, False)
    with pytest.raises(ValueError, match="position"):
        fc.set_position_setpoint(PositionSetpoint(0, (0.0, 0.0, 0.0)))
    with pytest.raises(ValueError):
        fc.on_loadcell(LoadCellSample(0, (0.1,), (True,)))


def test_hover_targets_are_the_feed_forward_and_disarm_zeroes():
    fc = hovering_quad()
    fc.set_position_setpoint(PositionSetpoint(0, (0.0, 0.0, -1.0)))
    assert fc.outer_step(10_000).thrust == (0.0,) * 4  # disarmed
    fc.set_armed(True)
    out = fc.outer_step(10_000)
    np.testing.assert_allclose(out.thrust, 0.6 * G / 4, rtol=1e-9)
    assert fc.signals.pos_error == (0.0, 0.0, 0.0)
    cmd = fc.thrust_step(10_000)
    # no load-cell round yet: the feedback terms are zero and the feed-forward alone drives the motors
    np.testing.assert_allclose(cmd.throttle, tl.feed_forward(0.6 * G / 4, fc.fast.params), rtol=1e-12)
    fc.set_armed(False)
    assert fc.thrust_step(12_000).throttle == (0.0,) * 4
    assert np.all(fc.fast.state["integ"] == 0.0)


def test_live_parameters_and_rejected_values():
    fc = FlightController("seesaw", make_param_table("seesaw"))
    assert fc.signals.tfb_on == (True, True)
    fc.params.set("TFB_ENABLE", 0)
    assert fc.signals.tfb_on == (False, False)
    fc.params.set("TFB_KI", 0.9)
    assert fc.fast.params[tl.P_KI] == 0.9
    sos = fc.fast.sos.copy()
    fc.params.set("TFB_FILT_ORD", 4)
    assert fc.fast.sos.shape == (2, 6) and fc.fast.zi.shape == (2, 2, 2)
    fc.params.set("TFB_FILT_ORD", 2)
    np.testing.assert_array_equal(fc.fast.sos, sos)
    with pytest.raises(ParamError):
        fc.params.set("TFB_KI", -1.0)
    assert fc.fast.params[tl.P_KI] == 0.9
    fc.on_power(PowerSample(0, 10.8, 3.0))
    assert fc.fast.params[tl.P_VBUS] == 10.8


def test_failed_load_cell_drops_only_its_rotor_to_bypass():
    fc = FlightController("quad", make_param_table("quad"))
    fc.set_loadcell_health(2, False)
    assert fc.signals.tfb_on == (True, True, False, True)
    fc.params.set("TFB_ENABLE", 0)
    fc.params.set("TFB_ENABLE", 1)
    assert fc.signals.tfb_on == (True, True, False, True)
    fc.set_loadcell_health(2, True)
    assert fc.signals.tfb_on == (True,) * 4


def test_rig_follows_attitude_setpoint_complementary():
    fc = FlightController("seesaw", make_param_table("seesaw"))
    fc.set_armed(True)
    fc.on_imu(ImuSample(0, 0.0, -0.1, 0.0, (0.0, 0.0, 0.0), (0.0, 0.0, -G)))  # rotor 0's end is low
    fc.set_attitude_setpoint(AttitudeSetpoint(0, 0.0, 0.0, 0.0, 1.2))
    t = fc.outer_step(0).thrust
    assert t[0] > 0.6 > t[1] and t[0] + t[1] == pytest.approx(1.2)
    assert fc.signals.att_error[1] == pytest.approx(0.1)
    with pytest.raises(ValueError):
        fc.set_attitude_setpoint(AttitudeSetpoint(0, 0.0, 0.0, 0.0, -1.0))


def test_loadcell_python_path_filters():
    fc = FlightController("single-rotor", make_param_table("single-rotor"))
    for k in range(3200):
        fc.on_loadcell(LoadCellSample(k * 1_000_000 // 320, (1.0,), (True,)))
    assert fc.signals.thrust_meas[0] == pytest.approx(1.0, abs=1e-9)


def test_the_every_frame_reads_are_the_full_ones_parts():
    """thrust_sum, loadcell_codes, pitch_position and rotor_outputs (read every frame by the commander,
    the SITL and a trial's recorder) against signals, loadcell_verdicts and state: a bypassed rotor
    counts with its target, the others with their cells."""
    fc = hovering_quad()
    fc.on_imu(ImuSample(20_000, 0.01, -0.03, 0.2, (0.0, 0.0, 0.0), (0.0, 0.0, -G)))
    fc.set_position_setpoint(PositionSetpoint(0, (0.0, 0.0, -1.0)))
    fc.set_armed(True)
    fc.outer_step(20_000)
    fc.on_loadcell(LoadCellSample(20_000, (1.1, 1.3, 1.7, 1.9), (True,) * 4))
    fc.thrust_step(22_000)
    fc.set_loadcell_health(2, False)  # rotor 2 in bypass: its target counts
    s = fc.signals
    assert s.tfb_on == (True, True, False, True)
    parts = [m if on else t for m, t, on in zip(s.thrust_meas, s.thrust_target, s.tfb_on)]
    assert fc.thrust_sum() == sum(parts) and parts[2] != s.thrust_meas[2]
    assert fc.rotor_outputs() == (s.thrust_meas, s.throttle)
    st = fc.state
    assert fc.pitch_position() == (st.pitch, st.position) and st.pitch == pytest.approx(-0.03, abs=1e-12)
    assert fc.loadcell_codes() == tuple(code for code, _ in fc.loadcell_verdicts()) == (0, 0, 0, 0)
    fc.fast.lc_det["fault"][1] = 2.0  # a verdict, as the detector latches it
    assert fc.loadcell_codes() == (0, 2, 0, 0) == tuple(code for code, _ in fc.loadcell_verdicts())
    blind = FlightController("quad", make_param_table("quad"))  # before any IMU sample: level
    assert blind.pitch_position() == (0.0, (0.0, 0.0, 0.0)) == (blind.state.pitch, blind.state.position)
