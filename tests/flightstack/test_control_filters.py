"""Butterworth load-cell filter: the compiled SOS step against scipy, and its design (numpy, no
scipy.signal at run time) against scipy.signal.butter and sosfilt_zi."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from flightstack.control import butterworth


# the settings flown: the thrust loop's 2 Hz on the 320 Hz load cells (TFB_FILT_*), the FC cascade's
# gyro and D-term filters and INDI's at 500 Hz (FC_GYR_HZ, FC_DTERM_HZ, INDI_FILT_HZ), all order 2
FLOWN = [(2, 2.0, 320.0), (2, 40.0, 500.0), (2, 30.0, 500.0), (2, 20.0, 500.0)]


@pytest.mark.parametrize("order", range(1, 9))  # TFB_FILT_ORD's range
@pytest.mark.parametrize("fs", [320.0, 500.0])
def test_design_is_scipys_butter_and_sosfilt_zi(order, fs):
    for cutoff in [*np.geomspace(0.1, 0.49 * fs, 25), 0.25 * fs]:
        sos = butterworth.design(order, cutoff, fs)
        ref = signal.butter(order, cutoff, btype="low", fs=fs, output="sos")
        assert sos.shape == ref.shape, (order, cutoff)
        np.testing.assert_allclose(sos, ref, rtol=0, atol=1e-12, err_msg=f"order {order}, {cutoff} Hz")
        np.testing.assert_allclose(butterworth.steady_state(sos, 0.7), signal.sosfilt_zi(ref) * 0.7,
                                   rtol=0, atol=1e-12, err_msg=f"order {order}, {cutoff} Hz")


@pytest.mark.parametrize("order, cutoff, fs", FLOWN)
def test_flown_designs_are_scipys_bit_for_bit(order, cutoff, fs):
    # bit for bit, so a trial's filtered thrust and summary.json are the same as with scipy's design
    ref = signal.butter(order, cutoff, btype="low", fs=fs, output="sos")
    assert np.array_equal(butterworth.design(order, cutoff, fs), ref)
    assert np.array_equal(butterworth.steady_state(ref, 1.3), signal.sosfilt_zi(ref) * 1.3)


@pytest.mark.parametrize("order", [1, 2, 4])
def test_sos_step_matches_scipy(order):
    sos = butterworth.design(order, 2.0, 320.0)
    x = np.random.default_rng(7).normal(size=2000)
    zi = np.zeros((sos.shape[0], 2))
    y = np.array([butterworth.sos_step(sos, zi, v) for v in x])
    np.testing.assert_allclose(y, signal.sosfilt(sos, x), rtol=0, atol=1e-12)


def test_design_cutoff_and_unit_dc_gain():
    sos = butterworth.design(2, 2.0, 320.0)
    w, h = signal.sosfreqz(sos, worN=[0.0, 2.0], fs=320.0)
    assert abs(h[0]) == pytest.approx(1.0, abs=1e-9)
    assert abs(h[1]) == pytest.approx(1 / np.sqrt(2), abs=1e-6)


def test_steady_state_start_has_no_transient():
    sos = butterworth.design(3, 2.0, 320.0)
    zi = butterworth.steady_state(sos, 0.7)
    ys = [butterworth.sos_step(sos, zi, 0.7) for _ in range(100)]
    np.testing.assert_allclose(ys, 0.7, atol=1e-12)


@pytest.mark.parametrize("order, cutoff", [(0, 2.0), (2, 0.0), (2, 160.0)])
def test_bad_design_is_refused(order, cutoff):
    with pytest.raises(ValueError):
        butterworth.design(order, cutoff, 320.0)


def test_a_design_is_a_fresh_array_each_time():
    """design() keeps scipy's result per (order, cut-off, rate): a caller changing its copy changes no later design."""
    a = butterworth.design(2, 2.0, 500.0)
    a[0, 0] = 99.0
    b = butterworth.design(2, 2.0, 500.0)
    np.testing.assert_array_equal(b, signal.butter(2, 2.0, btype="low", fs=500.0, output="sos"))
