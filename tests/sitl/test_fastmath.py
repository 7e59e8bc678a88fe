"""The world tick's fast-math licence (sitl/fastmath.py) keeps the NaN and +inf logic it relies on."""

from __future__ import annotations

import math

import numpy as np

from sitl.environment import fan as F
from sitl.fastmath import FASTMATH
from sitl.physics import layout as L
from sitl.sensors import loadcell as C
from sitl.world import QUAD_HOVER_POINT, World, run_ticks


def test_no_flag_that_assumes_finite_numbers():
    assert not FASTMATH & {"nnan", "ninf", "nsz", "fast"}


def test_nan_sentinels_and_checks_survive_the_compiled_tick():
    w = World("quad", seed=2)
    w.set_fan_throttle(50.0)
    w.place(QUAD_HOVER_POINT, 1350.0)
    w.fan.params[F.P_COEF_DT] = math.nan  # the per-tick constants as at load: recomputed by the tick
    w.loadcells.state[C.S_ALPHA_DT] = math.nan
    out = np.zeros(4)
    run_ticks(w.kernel, np.array([math.nan, 0.5, 0.5, 0.5]), w.t_us, 1, out)
    dt = w.plant.p[L.P_DT]
    assert w.plant.throttle[0] == 0.0 and w.plant.throttle[1] == 0.5  # an ESC given NaN stops its motor
    assert w.fan.params[F.P_COEF_DT] == dt
    assert abs(w.fan.params[F.P_GAIN] - (1.0 - math.exp(-dt / w.fan.params[F.P_TAU]))) < 1e-15
    assert w.loadcells.state[C.S_ALPHA_DT] == dt
    assert 0.0 < w.loadcells.state[C.S_ALPHA] < 1.0
    assert np.all(np.isfinite(w.plant.x)) and w.fan.state[F.S_BEND_X] == math.inf  # no bend: +inf kept
