"""mission.stats against hand-computed cases."""

import math

import numpy as np
import pytest

from mission import stats


def t_pdf(x, df):
    """Student's t density, written out (not scipy's), to check the p-values by integration."""
    c = math.gamma((df + 1) / 2) / (math.sqrt(df * math.pi) * math.gamma(df / 2))
    return c * (1 + x**2 / df) ** (-(df + 1) / 2)


def test_t_interval_of_one_to_five():
    # mean 3, s = sqrt(2.5), se = s / sqrt(5) = 0.70711; t(0.975, 4) = 2.776445 (tables) -> half width 1.96324
    lo, hi = stats.t_interval([1, 2, 3, 4, 5])
    assert lo == pytest.approx(3 - 1.96324, abs=1e-5) and hi == pytest.approx(3 + 1.96324, abs=1e-5)
    assert stats.t_interval([4.0]) is None


def test_bootstrap_of_two_values_spans_them():
    # resampled means of (0, 1) are 0, 1/2, 1 with probabilities 1/4, 1/2, 1/4: the 2.5 and 97.5 % points are 0 and 1
    assert stats.bootstrap_ci([0.0, 1.0], seed=1) == (0.0, 1.0)
    assert stats.bootstrap_ci([2.5, 2.5, 2.5], seed=1) == (2.5, 2.5)
    assert stats.bootstrap_ci([1.0], seed=1) is None
    x = np.random.default_rng(7).normal(10.0, 1.0, 20)
    a, b = stats.bootstrap_ci(x, seed=3), stats.bootstrap_ci(x, seed=3)
    assert a == b  # seeded
    assert a[0] < x.mean() < a[1]
    # the percentile interval of the mean is close to the normal-theory one, +/- 1.96 s / sqrt(n) (within 15 %)
    half = 1.96 * x.std(ddof=1) / math.sqrt(x.size)
    assert (a[1] - a[0]) / 2 == pytest.approx(half, rel=0.15)


def test_paired_difference_by_hand():
    b = np.ones(5)
    a = b + np.array([1.0, 2.0, -0.5, 3.0, 4.0])
    p = stats.paired(a, b, seed=0)
    assert p.n == 5 and p.mean_a == pytest.approx(2.9) and p.mean_b == 1.0 and p.diff_mean == pytest.approx(1.9)
    # d: mean 1.9, sum of squared deviations 12.2 -> s^2 = 3.05, se = 0.781025, t = 2.432700
    se = math.sqrt(3.05 / 5)
    assert p.ci95 == pytest.approx([1.9 - 2.776445 * se, 1.9 + 2.776445 * se], abs=1e-5)
    t = 1.9 / se
    xs = np.linspace(t, 400.0, 400_001)
    tail = float(np.sum((t_pdf(xs[1:], 4) + t_pdf(xs[:-1], 4)) / 2 * np.diff(xs)))
    assert p.t_test_p == pytest.approx(2 * tail, rel=1e-3)
    # Wilcoxon, exact: |d| ranks 2, 3, 1, 4, 5; the one negative has rank 1, so W = 1; of the 2^5 sign
    # patterns, 2 have a rank sum <= 1 ({} and {1}): one-sided 2/32, two-sided 4/32
    assert p.wilcoxon_p == pytest.approx(4 / 32)
    assert p.ci95_bootstrap[0] < 1.9 < p.ci95_bootstrap[1]


def test_what_a_sample_cannot_support_is_none():
    p = stats.paired([1.0, 2.0], [1.0, 2.0], seed=0)  # no difference at all
    assert p.diff_mean == 0.0 and p.t_test_p is None and p.wilcoxon_p is None and p.ci95 == [0.0, 0.0]
    # a constant difference of 0.5, but of values computed apart: the differences' last bits differ
    b, a = np.array([8.1, 18.1, 28.1]) + 0.05, np.array([8.1, 18.1, 28.1]) - 0.45
    same = stats.paired(a, b, seed=0)
    assert np.ptp(a - b) > 0 and same.t_test_p is None and same.diff_mean == pytest.approx(-0.5)
    assert stats.paired(a + np.array([0.0, 1e-9, 0.0]), b, seed=0).t_test_p is not None  # a real spread
    one = stats.paired([3.0], [1.0], seed=0)
    assert one.diff_mean == 2.0 and one.ci95 is None and one.ci95_bootstrap is None and one.t_test_p is None
    with pytest.raises(ValueError):
        stats.paired([1.0, 2.0], [1.0], seed=0)
    with pytest.raises(ValueError):
        stats.t_interval([1.0, float("nan")])
