"""One second-order low-pass section held in a flat array (coefficients and state by offset), compiled.

The FC cascade's gyro filter and INDI's twin filters run inside the 500 Hz path on flat parameter
and state arrays, so they take the five coefficients (b0, b1, b2, a1, a2) and the two states of a
transposed-direct-form-II section by offset instead of a (sections x 6) array per filter.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from flightstack.bundle import FRAME_JIT

from flightstack.control import butterworth

N_COEF = 5
N_STATE = 2


def lowpass(cutoff_hz: float, fs_hz: float) -> np.ndarray:
    """(b0, b1, b2, a1, a2) of a second-order Butterworth low-pass."""
    sos = butterworth.design(2, cutoff_hz, fs_hz)
    return np.array([sos[0, 0], sos[0, 1], sos[0, 2], sos[0, 4], sos[0, 5]])


@njit(**FRAME_JIT)
def bq_step(c, ic, z, iz, x):
    """x through the section with coefficients c[ic:ic+5] and state z[iz:iz+2]; the output."""
    y = c[ic] * x + z[iz]
    z[iz] = c[ic + 1] * x - c[ic + 3] * y + z[iz + 1]
    z[iz + 1] = c[ic + 2] * x - c[ic + 4] * y
    return y


@njit(**FRAME_JIT)
def bq_hold(c, ic, z, iz, x):
    """Set the state so that a constant input x gives output x from now (a start without a transient)."""
    b0, b1, b2, a1, a2 = c[ic], c[ic + 1], c[ic + 2], c[ic + 3], c[ic + 4]
    y = x * (b0 + b1 + b2) / (1.0 + a1 + a2)
    z[iz + 1] = b2 * x - a2 * y
    z[iz] = b1 * x - a1 * y + z[iz + 1]
