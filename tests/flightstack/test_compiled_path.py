"""The compiled frame against the readable Python one: the same closed loop, seeded, with NUMBA_DISABLE_JIT=1
in a child process (every law, the estimator, the intake and the world run as plain Python there), and
the lockstep's compiled sample intake against the typed on_imu/on_mocap/on_power path.

The flight: the quad takes off to a position hold, and in flight a supervisor (where the commander
plugs in) makes the mocap frames 100 ms late, drifts one load cell (the thrust-sum check's
residuals), moves the set-point, switches TFB_ENABLE off and on, changes gains, fails one load cell,
stops the mocap (dead reckoning on the horizon) and disarms; the see-saw holds level under the same
kind of changes; and the quad loses motor 0 in the hold, is found by the dead-motor check and flies
the failed-rotor law (spinning up), with its thrust loops bypassed half-way and a design weight
changed. Every frame records the thrust loops' outputs and the outer path's signals, the estimate
with its acceleration bias, the thrust-sum residuals and the load-cell verdicts (and the failed
rotor and the body rates).
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np

from flightstack.controller import FlightController
from flightstack.params.defs import make_param_table
from flightstack.types import AttitudeSetpoint, PositionSetpoint
from sitl.faults import LC_DRIFT, MOC_LATENCY, MOC_STOP
from sitl.lockstep import Lockstep
from sitl.world import QUAD_HOVER_POINT, World

FRAMES = 120  # 1.2 s of flight: short enough for the pure-Python world in the child


def _events(vehicle: str):
    """frame -> action on (fc, params, world), the in-flight changes the trace must follow the same frame."""
    if vehicle == "quad":
        return {
            0: lambda fc, p, w: (fc.set_position_setpoint(PositionSetpoint(0, (0.0, 0.0, -1.0))), fc.set_armed(True)),
            20: lambda fc, p, w: w.faults.set_mocap(MOC_LATENCY),  # frames 100 ms late: fused at their stamps
            25: lambda fc, p, w: w.faults.set_loadcell(1 << 1, LC_DRIFT, w.t_us),
            40: lambda fc, p, w: fc.set_position_setpoint(PositionSetpoint(0, (0.2, -0.1, -1.1), (0.1, 0.0, 0.0), 0.3)),
            50: lambda fc, p, w: p.set("TFB_ENABLE", 0),
            65: lambda fc, p, w: (p.set("ATT_P_P", 0.9 * p["ATT_P_P"]), p.set("POS_Z_P", 1.2 * p["POS_Z_P"])),
            75: lambda fc, p, w: p.set("TFB_ENABLE", 1),
            85: lambda fc, p, w: fc.set_loadcell_health(2, False),
            95: lambda fc, p, w: p.set("TFB_FILT_HZ", 3.0),
            100: lambda fc, p, w: w.faults.set_mocap(MOC_STOP),
            110: lambda fc, p, w: fc.set_armed(False),
        }
    if vehicle == "quad-motor":
        return {
            0: lambda fc, p, w: (fc.set_position_setpoint(PositionSetpoint(0, (0.0, 0.0, -1.0))), fc.set_armed(True)),
            30: lambda fc, p, w: w.faults.set_motor(0b0001),
            70: lambda fc, p, w: p.set("TFB_ENABLE", 0),
            90: lambda fc, p, w: p.set("FRC_LQR_W", 1.5),
        }
    return {
        0: lambda fc, p, w: (fc.set_attitude_setpoint(AttitudeSetpoint(0, 0.0, 0.0, 0.0, p["ATT_THR_DEF"])), fc.set_armed(True)),
        50: lambda fc, p, w: p.set("TFB_ENABLE", 0),
        60: lambda fc, p, w: fc.set_attitude_setpoint(AttitudeSetpoint(0, 0.0, 0.05, 0.0, p["ATT_THR_DEF"])),
        75: lambda fc, p, w: (p.set("TFB_ENABLE", 1), p.set("TFB_KP", 0.8 * p["TFB_KP"])),
        90: lambda fc, p, w: fc.set_loadcell_health(0, False),
    }


class _TypedIntake(FlightController):
    """Takes its samples through the typed methods (overriding them turns the compiled intake off)."""

    def on_imu(self, s):
        super().on_imu(s)

    def on_mocap(self, s):
        super().on_mocap(s)

    def on_power(self, s):
        super().on_power(s)


def trace(scenario: str, typed_intake: bool = False) -> np.ndarray:
    vehicle = scenario.split("-")[0]
    params = make_param_table(vehicle)
    fc = (_TypedIntake if typed_intake else FlightController)(vehicle, params)
    events = _events(scenario)
    frame = [0]

    def supervise(t_us, fc):
        action = events.get(frame[0])
        if action is not None:
            action(fc, params, r.world)
        frame[0] += 1

    world = World(vehicle, seed=7)
    if scenario == "quad-motor":
        world.place(QUAD_HOVER_POINT, 1350.0)  # in the hold already: the failure happens in the air
    r = Lockstep(world, fc, supervise)
    rows = []
    for _ in range(FRAMES):
        r.step_frame()
        s, st = fc.signals, fc.state
        rows.append([*s.throttle, *s.thrust_target, *s.thrust_meas, *s.att_error, *s.torque, s.collective,
                     *s.pos_error, *st.position, *st.velocity, *r.world.truth().position, *r.world.truth().q,
                     *fc.fast.kf_x[:, 2], fc.fast.lc_sum[0]["r_sum"], *fc.fast.lc_sum[0]["tau"],
                     *(c for c, _ in fc.loadcell_verdicts()), fc.fast.outer[0]["failed"], *r.world.truth().rates])
    return np.array(rows)


def _python_trace(vehicle: str) -> np.ndarray:
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    out = subprocess.run([sys.executable, __file__, vehicle], env=env, capture_output=True, check=True, timeout=600)
    return np.frombuffer(out.stdout, dtype=np.float64).reshape(FRAMES, -1)


def _check(vehicle: str) -> np.ndarray:
    compiled = trace(vehicle)
    python = _python_trace(vehicle)
    assert np.all(np.isfinite(compiled)) and np.ptp(compiled[:, 0]) > 0.05  # it flew: throttle moved
    # the same operations; the compiled world tick may fuse multiply-adds and multiply by
    # reciprocals (sitl/fastmath.py), so the paths part at rounding level (2.1e-12 relative at
    # most in these flights; 50x below the tolerance); the rotors' gyroscopic term flipped in one
    # path alone is off by 30x
    np.testing.assert_allclose(compiled, python, rtol=1e-10, atol=1e-12)
    return compiled


def test_quad_compiled_frame_matches_python():
    _check("quad")


def test_seesaw_compiled_frame_matches_python():
    _check("seesaw")


def test_failed_rotor_compiled_frame_matches_python():
    compiled = _check("quad-motor")
    engaged = compiled[:, -4] > 0.5  # outer.failed: the law flies from the frame after the verdict
    assert not engaged[:30].any() and engaged[40:].all()
    assert abs(compiled[-1, -1]) > 5.0  # spinning up (rad/s)


def test_compiled_intake_is_bit_identical_to_the_typed_methods():
    for vehicle in ("quad", "seesaw"):
        np.testing.assert_array_equal(trace(vehicle), trace(vehicle, typed_intake=True))


if __name__ == "__main__":  # the child: one trace as raw float64 on stdout
    sys.stdout.buffer.write(np.ascontiguousarray(trace(sys.argv[1]), dtype=np.float64).tobytes())
