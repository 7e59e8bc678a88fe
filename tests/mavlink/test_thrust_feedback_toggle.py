"""A pymavlink ground station toggles TFB_ENABLE while the vehicle flies and sees the per-rotor
telemetry change behaviour. The dual see-saw levels itself in STABILIZE with the fan at full
throttle under rotor 0 (the paper's inflow experiment): with thrust feedback rotor 0's measured
thrust follows its target; in bypass the inflow opens a steady gap between them. (On the quad the
position loop spreads the same jet over four rotors and the gap is not distinctive; there the test
is that the hover survives every switch.)"""

from __future__ import annotations

import math

import numpy as np
from pymavlink import mavutil

MAV = mavutil.mavlink
WINDOW_S = 4.0


def rotor0_gap(gcs) -> float:
    """|mean(THR0 - TGT0)| over WINDOW_S of simulated time (N)."""
    values: dict[tuple[int, str], float] = {}
    gaps: list[float] = []
    t_end = None
    while True:
        m = gcs.wait("NAMED_VALUE_FLOAT", lambda m: m.name in ("THR0", "TGT0"))
        t_end = t_end or m.time_boot_ms + WINDOW_S * 1000
        if m.time_boot_ms > t_end:
            return abs(float(np.mean(gaps)))
        values[(m.time_boot_ms, m.name)] = m.value
        thr, tgt = values.get((m.time_boot_ms, "THR0")), values.get((m.time_boot_ms, "TGT0"))
        if thr is not None and tgt is not None:
            gaps.append(thr - tgt)


def test_tfb_toggle_while_flying_changes_the_thrust_telemetry(sitl, gcs):
    proc = sitl("--vehicle", "seesaw", "--mavlink", gcs.url, "--speed", "5", "--param", "SIM_FAN_THR=100")
    gcs.wait_vehicle()
    assert gcs.command(MAV.MAV_CMD_SET_MESSAGE_INTERVAL, MAV.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT, 20_000).result == 0
    assert gcs.wait("HEARTBEAT").custom_mode == 0  # STABILIZE: level the beam
    assert gcs.command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == MAV.MAV_RESULT_ACCEPTED
    rotor0_gap(gcs)  # spin up and level
    with_feedback = rotor0_gap(gcs)
    assert gcs.set_param("TFB_ENABLE", 0).param_value == 0.0
    rotor0_gap(gcs)  # the switch fades over TFB_XFADE
    bypass = rotor0_gap(gcs)
    assert gcs.set_param("TFB_ENABLE", 1).param_value == 1.0
    rotor0_gap(gcs)
    again = rotor0_gap(gcs)
    print(f"rotor 0 |mean(THR - TGT)|: feedback {with_feedback:.3f} N, bypass {bypass:.3f} N, again {again:.3f} N")
    assert bypass > 5 * max(with_feedback, again)
    assert gcs.wait("HEARTBEAT").base_mode & MAV.MAV_MODE_FLAG_SAFETY_ARMED  # armed throughout
    assert proc.proc.poll() is None


def test_quad_keeps_its_hover_through_tfb_toggles(sitl, gcs):
    sitl("--mavlink", gcs.url, "--speed", "5")
    gcs.wait_vehicle()
    assert gcs.command(MAV.MAV_CMD_DO_SET_MODE, 1, 4).result == MAV.MAV_RESULT_ACCEPTED
    assert gcs.command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == MAV.MAV_RESULT_ACCEPTED
    assert gcs.command(MAV.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, 0, 0, 1.0).result == MAV.MAV_RESULT_ACCEPTED
    start = gcs.wait("GLOBAL_POSITION_INT", lambda m: m.relative_alt > 950, timeout=60).time_boot_ms
    heights = []
    for k, value in enumerate((0, 1, 0, 1)):
        assert gcs.set_param("TFB_ENABLE", value).param_value == value
        until = start + (k + 1) * 2000  # 2 s of simulated time in each mode
        while (m := gcs.wait("GLOBAL_POSITION_INT")).time_boot_ms < until:
            heights.append(m.relative_alt / 1000)
    assert max(abs(h - 1.0) for h in heights) < 0.15  # no bump, no loss of height at any switch
    assert gcs.wait("HEARTBEAT").base_mode & MAV.MAV_MODE_FLAG_SAFETY_ARMED
