"""Per-run 3D position error traces from recorded positions, aligned on each run's disturbance start."""

from __future__ import annotations

import numpy as np

from mission import metrics
from mission.record import Series


def _held(target: Series, t_us: np.ndarray) -> np.ndarray:
    """The set-point in force at each instant: the latest target sent at or before it (a target
    holds until replaced); before the first one, the first one."""
    k = np.searchsorted(target.t_us, t_us, side="right") - 1
    return target.values[np.clip(k, 0, target.t_us.size - 1)]


def run_errors(position: Series, setpoint: Series | np.ndarray, starts_us: list[int] | tuple[int, ...], tau: np.ndarray) -> np.ndarray:
    """e_r(t) of shape (runs, len(tau)): |p - p_sp| with p resampled on `tau` seconds after each start.

    `setpoint` is a fixed NED point (3,) or a logged target series (held between updates)."""
    out = np.empty((len(starts_us), tau.size))
    for r, start in enumerate(starts_us):
        p = metrics.align(position.t_us, position.values, start, tau)
        if isinstance(setpoint, Series):
            sp = _held(setpoint, start + np.round(tau * 1e6).astype(np.int64))
        else:
            sp = np.asarray(setpoint, dtype=float)
        out[r] = metrics.position_error(p, sp)
    return out
