"""The world tick's array-only callees compile without numba's reference counting (sitl/borrowed.py).

Without NRT no NRT_incref/NRT_decref call (and the register spills around it) is emitted per array
argument or view: ~10 % of the world tick (docs/architecture.md "Keeping the compiled path cheap").
The functions only borrow their arguments for the call, so any caller's arrays stay intact.
"""

from __future__ import annotations

import sys

import numpy as np
import pytest
from numba.core import config

from sitl.environment import fan, noise, plate, wind
from sitl.physics import dynamics, plant, rotor
from sitl.physics import layout as L
from sitl.sensors import clock, esc, fc_gyro, imu, loadcell, mocap, power
from sitl.world import QUAD_HOVER_POINT, World

NRT_FREE = (
    plant.plant_outputs, dynamics.hold_inputs, dynamics.rotors_aero, dynamics.at_the_ground, dynamics.ground_contact,
    rotor.fluctuation_step, fan.fan_step, fan.fan_disc_shape, fan.fan_compose, fan.fan_set_deflection,
    plate.plate_step, plate.plate_cover, plate.plate_moving, plate.plate_placed,
    wind.wind_step, wind.wind_velocity, wind.wind_gusty, noise.take_row,
    loadcell.loadcell_update, loadcell.loadcell_convert, imu.imu_sample, mocap.mocap_sample,
    power.power_sample, fc_gyro.fc_gyro_sample, esc.esc_sample,
    clock.open_sample, clock.due_stamp, clock.stamp_row, clock.ring_row,
)  # fmt: skip


@pytest.mark.skipif(config.DISABLE_JIT, reason="compile options exist only under the JIT")
def test_the_tick_s_array_only_callees_compile_without_nrt():
    assert [f.py_func.__name__ for f in NRT_FREE if f.targetoptions.get("_nrt") is not False] == []


@pytest.mark.skipif(config.DISABLE_JIT, reason="compile options exist only under the JIT")
def test_the_integrator_keeps_nrt():
    # compiled without it, the midpoint step rounds differently under the fast-math licence: the
    # world traces (test_world_trace.py) would no longer be main's bit for bit
    for f in (plant.plant_tick, dynamics.midpoint_step):
        assert f.targetoptions.get("_nrt") is not False


def test_owned_arrays_passed_from_python_keep_their_references_and_values():
    w = World("quad", seed=4)
    w.set_fan_throttle(80.0)
    w.place(QUAD_HOVER_POINT, 1350.0)
    w.advance(20, np.full(4, 0.54))
    pl = w.plant
    x, a, b, thr = pl.x.copy(), pl.a.copy(), pl.b.copy(), np.full(4, 0.54)
    counts = [sys.getrefcount(v) for v in (x, a, b, thr, pl.p, pl.g)]
    plant.plant_outputs(x, thr, pl.p, pl.g, a, b, pl.work, 1e-3)
    first = (a.copy(), b.copy())
    for _ in range(2000):
        plant.plant_outputs(x, thr, pl.p, pl.g, a, b, pl.work, 1e-3)
        dynamics.hold_inputs(x, pl.p, pl.g, a)
    assert [sys.getrefcount(v) for v in (x, a, b, thr, pl.p, pl.g)] == counts
    # the same state gives the same outputs (the hub velocity it differences is its own by then)
    np.testing.assert_array_equal(a[:, L.A_THRUST], first[0][:, L.A_THRUST])
    assert np.all(a[:, L.A_THRUST] > 0.5) and abs(b[L.B_CURR]) > 1.0  # flying: real thrust and current
