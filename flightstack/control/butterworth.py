"""Butterworth low-pass on the load-cell thrust: designed once in numpy, applied as compiled SOS.

The paper filters the 320 Hz load-cell samples with a Butterworth low-pass, 2 Hz cut-off. The
design (order, cut-off, sampling rate) happens in Python at init or on a parameter change; the
per-sample step is a compiled, pure function over the second-order-section coefficients and one
rotor's state, so the 500 Hz path never calls into Python.

The design is the textbook bilinear transform, written out in the steps and floating-point
operations of scipy.signal.butter(..., output='sos') and sosfilt_zi, so its coefficients and start
states are scipy's bit for bit (tests/flightstack/test_control_filters.py compares them): importing
scipy.signal, which loads all of it and scipy.stats, took 2.3 s of a vehicle process's 3.6 s start.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numba import njit

from flightstack.bundle import FRAME_JIT


def design(order: int, cutoff_hz: float, fs_hz: float) -> np.ndarray:
    """SOS coefficients (n_sections x 6) of a digital Butterworth low-pass.

    The analog prototype's N poles -exp(i pi m / 2N), m = -N+1, -N+3 .. N-1, scaled to the
    pre-warped cut-off w = 4 tan(pi Wn / 2) (Wn the cut-off over Nyquist, time unit 1/fs = 1/2),
    mapped by s -> 4 (z - 1) / (z + 1) to p_z = (4 + p) / (4 - p) with all N zeros at z = -1 and the
    gain w^N / prod(4 - p). Sections pair a pole with its conjugate (numerator 1 + 2/z + 1/z^2,
    denominator 1 - 2 Re p_z / z + |p_z|^2 / z^2); an odd order's real pole gets 1 + 1/z over
    1 - p_z / z. As scipy's zpk2sos orders them, the section whose pole lies nearest the unit circle
    comes last, and the gain multiplies the first section's numerator. A fresh array each call.
    """
    if order < 1:
        raise ValueError(f"filter order {order} must be >= 1")
    if not (0.0 < cutoff_hz < fs_hz / 2):
        raise ValueError(f"cut-off {cutoff_hz} Hz must lie in (0, {fs_hz / 2}) Hz (Nyquist)")
    return _design(order, cutoff_hz, fs_hz).copy()


@lru_cache(maxsize=32)
def _design(order: int, cutoff_hz: float, fs_hz: float) -> np.ndarray:
    # every controller derives its parameters several times a flight, a sweep builds one a flight:
    # the design once per distinct filter
    wn = np.float64(cutoff_hz) / (fs_hz / 2)
    warped = float(2 * 2.0 * np.tan(np.pi * wn / 2.0))
    m = np.arange(-order + 1, order, 2, dtype=np.float64)
    p = warped * -np.exp(1j * np.pi * m / (2 * order))
    gain = 1.0 * warped**order * np.real(np.prod(4.0 - np.zeros(0)) / np.prod(4.0 - p))
    pz = (4.0 + p) / (4.0 - p)
    poles = list(pz[pz.imag > 0]) + ([pz[order // 2].real] if order % 2 else [])  # m = 0: the real pole
    poles.sort(key=lambda q: abs(1 - abs(q)))  # the pole nearest the unit circle first, its section last
    rows, zero_left = [], order % 2 == 1  # an odd order's numerator pairs one zero at -1 with one at 0
    for i, q in enumerate(poles):
        # scipy pairs each pole, nearest the unit circle first, with the two zeros nearest to it
        takes_zero = zero_left and (abs(q) < abs(q + 1) or i == len(poles) - 1)
        zero_left &= not takes_zero
        den = (1.0, -q, 0.0) if isinstance(q, float) else (1.0, -2.0 * q.real, q.real * q.real + q.imag * q.imag)
        rows.append(((1.0, 1.0, 0.0) if takes_zero else (1.0, 2.0, 1.0)) + den)
    sos = np.array(rows[::-1])
    sos[0, :3] *= gain
    return sos


def steady_state(sos: np.ndarray, value: float) -> np.ndarray:
    """Filter state (n_sections x 2) that outputs `value` for a constant input `value`: used to
    start or re-design the filter without a transient. Each section's state solves
    z = A z + B for its transposed-direct-form-II update, scaled by the DC gain of the sections
    before it (scipy's sosfilt_zi, with the same 2 x 2 solve)."""
    zi = np.empty((sos.shape[0], 2))
    scale = 1.0
    for s in range(sos.shape[0]):
        b, a = sos[s, :3], sos[s, 3:]
        i_minus_a = np.array([[1.0 + a[1], -1.0], [a[2], 1.0]])
        zi[s] = scale * np.linalg.solve(i_minus_a, b[1:] - a[1:] * b[0])
        scale *= np.sum(b) / np.sum(a)
    return zi * value


@njit(**FRAME_JIT)
def steady_state_into(sos, zi, x):
    """steady_state compiled, written into zi (n_sections x 2): each transposed-direct-form-II
    section's state for a constant input x, in closed form (for a start inside the compiled path)."""
    for s in range(sos.shape[0]):
        b0, b1, b2, a1, a2 = sos[s, 0], sos[s, 1], sos[s, 2], sos[s, 4], sos[s, 5]
        y = x * (b0 + b1 + b2) / (1.0 + a1 + a2)
        zi[s, 1] = b2 * x - a2 * y
        zi[s, 0] = b1 * x - a1 * y + zi[s, 1]
        x = y


@njit(**FRAME_JIT)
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
