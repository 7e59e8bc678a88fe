"""Butterworth low-pass on the load-cell thrust: designed once with scipy, applied as compiled SOS.

The paper filters the 320 Hz load-cell samples with a Butterworth low-pass, 2 Hz cut-off. The
design (order, cut-off, sampling rate) happens in Python at init or on a parameter change; the
per-sample step is a compiled, pure function over the second-order-section coefficients and one
rotor's state, so the 500 Hz path never calls into Python.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numba import njit
from scipy import signal


def design(order: int, cutoff_hz: float, fs_hz: float) -> np.ndarray:
    """SOS coefficients (n_sections x 6) of a digital Butterworth low-pass (a fresh array)."""
    if order < 1:
        raise ValueError(f"filter order {order} must be >= 1")
    if not (0.0 < cutoff_hz < fs_hz / 2):
        raise ValueError(f"cut-off {cutoff_hz} Hz must lie in (0, {fs_hz / 2}) Hz (Nyquist)")
    return _design(order, cutoff_hz, fs_hz).copy()


@lru_cache(maxsize=32)
def _design(order: int, cutoff_hz: float, fs_hz: float) -> np.ndarray:
    # every controller derives its parameters several times a flight, a sweep builds one a flight:
    # scipy's design (~3 ms) once per distinct filter
    return np.ascontiguousarray(signal.butter(order, cutoff_hz, btype="low", fs=fs_hz, output="sos"))


def steady_state(sos: np.ndarray, value: float) -> np.ndarray:
    """Filter state (n_sections x 2) that outputs `value` for a constant input `value`: used to
    start or re-design the filter without a transient."""
    return np.ascontiguousarray(signal.sosfilt_zi(sos) * value)


@njit(cache=True)
def steady_state_into(sos, zi, x):
    """steady_state compiled, written into zi (n_sections x 2): each transposed-direct-form-II
    section's state for a constant input x, in closed form (for a start inside the compiled path)."""
    for s in range(sos.shape[0]):
        b0, b1, b2, a1, a2 = sos[s, 0], sos[s, 1], sos[s, 2], sos[s, 4], sos[s, 5]
        y = x * (b0 + b1 + b2) / (1.0 + a1 + a2)
        zi[s, 1] = b2 * x - a2 * y
        zi[s, 0] = b1 * x - a1 * y + zi[s, 1]
        x = y


@njit(cache=True)
def sos_step(sos, zi, x):
    """One sample through cascaded biquads (transposed direct form II, scipy's sosfilt);
    updates `zi` (n_sections x 2) in place and returns the output."""
    y = x
    for s in range(sos.shape[0]):
        b0 = sos[s, 0]
        b1 = sos[s, 1]
        b2 = sos[s, 2]
        a1 = sos[s, 4]
        a2 = sos[s, 5]
        out = b0 * y + zi[s, 0]
        zi[s, 0] = b1 * y - a1 * out + zi[s, 1]
        zi[s, 1] = b2 * y - a2 * out
        y = out
    return y
