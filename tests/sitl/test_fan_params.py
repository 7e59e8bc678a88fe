"""sitl/environment/fan_params.py: the fan's schedule read without numba gives a trial's parent the
timeline the world flies. The schedule's functions as Python equal the compiled ones the world
runs (fan.py) at every instant of a schedule's edges, on the shipped file and seeded random
schedules; `schedule_params` holds load_fan_params' schedule fields and refuses what it refuses;
a fan trial's timeline is read without importing numba (a child process)."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from sitl.config import ConfigError
from sitl.environment import fan
from sitl.environment import fan_params as FP

SCHEDULE = (FP.P_STEP, FP.P_STEP_US, FP.P_HOLD_US, FP.P_SETTLE_US, FP.P_N_UP)


def _edges(p: np.ndarray) -> np.ndarray:
    """Every step's start and the instants 1 us either side, from before the start to past the end."""
    n, step, hold = int(p[FP.P_N_UP]), int(p[FP.P_STEP_US]), int(p[FP.P_HOLD_US])
    starts = [k * step for k in range(n + 1)] + [n * step + hold + k * step for k in range(n)]
    end = int(fan.fan_schedule_duration_us(p))
    return np.array(sorted({t + d for t in [*starts, end] for d in (-1, 0, 1)}), dtype=np.int64)


def _same(p: np.ndarray) -> None:
    assert FP.schedule_duration_us(p) == fan.fan_schedule_duration_us(p)
    for u in _edges(p):
        assert FP.schedule_throttle(p, u) == fan.fan_schedule_throttle(p, u), u


def test_the_python_schedule_is_the_compiled_one_on_the_shipped_file():
    p = fan.load_fan_params("fan")
    _same(p)
    assert fan.fan_schedule_throttle(p, np.int64(p[FP.P_STEP_US])) == 2 * p[FP.P_STEP]  # the second step's level


def test_the_python_schedule_is_the_compiled_one_on_random_schedules():
    rng = np.random.default_rng(19)
    for _ in range(200):
        p = fan.load_fan_params("fan", {"schedule.step": 1.0 / rng.integers(1, 40),
                                        "schedule.step_time": round(float(rng.uniform(0.001, 5.0)), 6),
                                        "schedule.top_hold": round(float(rng.uniform(0.0, 5.0)), 6),
                                        "schedule.settle_time": round(float(rng.uniform(0.0, 5.0)), 6)})
        _same(p)


def test_schedule_params_hold_the_full_arrays_schedule_and_nothing_of_the_jet():
    changes = {"schedule.step": 0.25, "schedule.top_hold": 2.5}
    full, alone = fan.load_fan_params("fan", changes), FP.schedule_params("fan", changes)
    assert alone.shape == full.shape
    assert [alone[i] for i in SCHEDULE] == [full[i] for i in SCHEDULE]
    rest = [i for i in range(FP.N_PARAMS) if i not in SCHEDULE]
    assert np.isnan(alone[rest]).all()
    for bad in ({"schedule.step": 0.3}, {"jet.diameter": -1.0}):  # a step that does not divide 100 %; the jet's own check
        for load in (fan.load_fan_params, FP.schedule_params):
            with pytest.raises(ConfigError):
                load("fan", bad)


def test_a_fan_trials_timeline_needs_no_numba():
    code = ("import sys\n"
            "from mission import analysis, protocols, script\n"
            "from mission.metrics import time_grid\n"
            "p = protocols.get('hover-over-fan').with_world({'fan.schedule.top_hold': 3.0})\n"
            "script.check_timeline(p)\n"
            "analysis.check_windows(p)\n"
            "levels = p.disturbance_level(time_grid(p.before[0], p.window[1], analysis.RATE_HZ))\n"
            "print(p.run_s, p.before[0], levels.max(), 'numba' in sys.modules)\n")
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_DISABLE_JIT"}
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    run_s, before, peak, numba = done.stdout.split()
    p = fan.load_fan_params("fan", {"schedule.top_hold": 3.0})
    assert float(run_s) == fan.fan_schedule_duration_us(p) * 1e-6
    assert float(before) == -p[FP.P_SETTLE_US] * 1e-6
    assert float(peak) == 1.0
    assert numba == "False"
