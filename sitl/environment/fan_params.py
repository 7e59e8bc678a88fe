"""The fan's parameter file and array, without numba: the file's schema, the array's layout, and the
step schedule's fields and integer-time functions.

sitl/environment/fan.py loads the whole array (the jet's fields too, one of them from its compiled
centreline ratio) and compiles the schedule's functions for the world; a trial's parent reads a
protocol's timeline (mission.protocols: a run's length, the settled air, the schedule's levels on
the metric grid) from `schedule_params` and the same functions as Python, so it starts its vehicles
without importing numba. The functions are integer arithmetic and one product of an integer with
the step: the same values compiled or not (tests/sitl/test_fan_params.py).
"""

from __future__ import annotations

import numpy as np

from sitl.config import ConfigError, Spec, load_config

SCHEMA = {
    "jet.diameter": Spec("m", positive=True),
    "jet.test_distance": Spec("m", positive=True),
    "jet.test_speed": Spec("m/s", positive=True),
    "jet.mixing_rate": Spec("", positive=True, max=1.0),
    "jet.turbulence_intensity": Spec("", min=0.0, max=2.0),
    "jet.exit_intensity": Spec("", min=0.0, max=2.0),
    "jet.intensity_length": Spec("", positive=True),
    "jet.shear_intensity": Spec("", min=0.0, max=2.0),
    "jet.shear_width": Spec("", positive=True),
    "jet.turbulence_strouhal": Spec("", positive=True),
    "jet.crosswind_azimuth": Spec("deg", min=0.0, max=90.0),
    "jet.spinup_time": Spec("s", positive=True),
    "schedule.step": Spec("", min=0.01, max=1.0),
    "schedule.step_time": Spec("s", min=0.001),
    "schedule.top_hold": Spec("s", min=0.0),
    "schedule.settle_time": Spec("s", min=0.0),
}

# parameter array indices
P_D, P_L, P_UT, P_C, P_TI, P_TT, P_TAU, P_STEP, P_STEP_US, P_HOLD_US, P_SETTLE_US, P_N_UP, P_UEXIT, P_AZ = range(14)
P_TI0, P_TIL, P_TIS, P_TSW = range(14, 18)  # exit intensity, its development length (d), shear-layer peak and width
# fan_step's per-tick constants, computed by it for the tick length P_COEF_DT (NaN at load): spin-up
# gain 1 - exp(-dt / tau), turbulence decay a = exp(-dt / T) and its drive sqrt(1 - a^2) (two exp
# and a sqrt a tick otherwise)
P_COEF_DT, P_GAIN, P_DECAY, P_DRIVE = range(18, 22)
# jet_speeds' constants (computed at load): the reciprocals of the shear layer's width per sigma
# and of the intensity's development length, so that a point costs one division (1 / sigma), not five
P_INV_SHEAR_W, P_INV_TIL_D = range(22, 24)
N_PARAMS = 24  # P_UEXIT: exit speed, P_TT: turbulence time, both at full throttle (computed at load)


def set_schedule(p: np.ndarray, c: dict, name: str) -> np.ndarray:
    """The schedule's fields of the array p from the file's values c (load_config's); p. ConfigError
    when its step does not divide 100 % into whole steps."""
    n_up = round(1.0 / c["schedule.step"])
    if abs(n_up * c["schedule.step"] - 1.0) > 1e-9:
        raise ConfigError(f"{name}: 'schedule.step': {c['schedule.step']} must divide 100 % into whole steps")
    p[P_STEP] = c["schedule.step"]
    p[P_STEP_US] = round(c["schedule.step_time"] * 1e6)
    p[P_HOLD_US] = round(c["schedule.top_hold"] * 1e6)
    p[P_SETTLE_US] = round(c["schedule.settle_time"] * 1e6)
    p[P_N_UP] = n_up
    return p


def schedule_params(name: str = "fan", overrides: dict | None = None) -> np.ndarray:
    """The parameter array of a fan file with the schedule's fields alone (the jet's NaN): what a
    trial's timeline reads. The file is checked whole, as fan.load_fan_params checks it."""
    return set_schedule(np.full(N_PARAMS, np.nan), load_config(name, SCHEMA, overrides), name)


def schedule_throttle(params, elapsed_us):
    """Throttle fraction 0..1 of the step schedule `elapsed_us` after it started (0 after its end)."""
    step_us = np.int64(params[P_STEP_US])
    n_up = np.int64(params[P_N_UP])
    up_end = n_up * step_us
    hold_end = up_end + np.int64(params[P_HOLD_US])
    down_end = hold_end + (n_up - 1) * step_us
    if elapsed_us < 0 or elapsed_us >= down_end:
        return 0.0
    if elapsed_us < up_end:
        return (elapsed_us // step_us + 1) * params[P_STEP]
    if elapsed_us < hold_end:
        return 1.0
    return (n_up - 1 - (elapsed_us - hold_end) // step_us) * params[P_STEP]


def schedule_duration_us(params):
    """Length (us) of one schedule run including its trailing settled air."""
    step_us = np.int64(params[P_STEP_US])
    n_up = np.int64(params[P_N_UP])
    return (2 * n_up - 1) * step_us + np.int64(params[P_HOLD_US]) + np.int64(params[P_SETTLE_US])
