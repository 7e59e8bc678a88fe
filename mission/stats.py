"""Statistics over runs or seeds: confidence intervals of a mean and of a paired difference, and
paired tests (scipy.stats). Pure functions of the samples; the bootstrap takes its seed.

- `t_interval`: mean +/- t(1 - a/2, n - 1) s / sqrt(n), Student's t (the trial's ci95);
- `bootstrap_ci`: percentile bootstrap of the mean (scipy.stats.bootstrap), seeded;
- `paired`: a - b per pair: its mean, both intervals, the paired t-test and the Wilcoxon signed-rank
  test (two-sided p-values).
An interval or test a sample cannot support (fewer than 2 values, no spread, all differences zero)
is None, never a number made up.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

LEVEL = 0.95
N_RESAMPLES = 10_000  # bootstrap resamples: the percentiles' Monte Carlo error is well under the interval's width


def _scipy_stats():
    """scipy.stats, imported at the first statistic: ~1 s of imports that a sweep's workers, which
    fly runs and never compute one, and its parent until the report, would otherwise pay first."""
    from scipy import stats

    return stats


def _sample(x) -> np.ndarray:
    a = np.asarray(x, dtype=float).ravel()
    if not np.all(np.isfinite(a)):
        raise ValueError("samples must be finite")
    return a


def t_interval(x, level: float = LEVEL) -> tuple[float, float] | None:
    """Student-t confidence interval of the mean; None for fewer than 2 values."""
    a = _sample(x)
    if a.size < 2:
        return None
    m = float(np.mean(a))
    half = float(_scipy_stats().t.ppf(0.5 + level / 2, a.size - 1)) * float(np.std(a, ddof=1)) / math.sqrt(a.size)
    return (m - half, m + half)


def bootstrap_ci(x, seed: int, level: float = LEVEL, n_resamples: int = N_RESAMPLES) -> tuple[float, float] | None:
    """Percentile-bootstrap confidence interval of the mean, resampling the values with replacement
    (numpy Generator seeded with `seed`); None for fewer than 2 values."""
    a = _sample(x)
    if a.size < 2:
        return None
    if np.all(a == a[0]):
        return (float(a[0]), float(a[0]))
    r = _scipy_stats().bootstrap((a,), np.mean, confidence_level=level, n_resamples=n_resamples, method="percentile",
                        vectorized=True, random_state=np.random.default_rng(seed))
    return (float(r.confidence_interval.low), float(r.confidence_interval.high))


@dataclass(frozen=True, slots=True)
class Paired:
    n: int
    mean_a: float
    mean_b: float
    diff_mean: float  # mean of a - b
    ci95: list[float] | None  # Student-t interval of the mean difference
    ci95_bootstrap: list[float] | None  # percentile bootstrap of the mean difference (seeded)
    t_test_p: float | None  # paired t-test, two-sided
    wilcoxon_p: float | None  # Wilcoxon signed-rank, two-sided (exact for small n without ties)

    def as_dict(self) -> dict:
        return asdict(self)


def _p(value) -> float | None:
    v = float(value)
    return v if math.isfinite(v) else None


def _spread(d, x, y) -> bool:
    """Whether the differences vary by more than their own rounding (a few ulps of the values they
    were taken from): a constant difference computed in floating point has a spread of ~1e-16, over
    which a t statistic is rounding noise (and scipy warns of catastrophic cancellation)."""
    scale = max(float(np.max(np.abs(x))), float(np.max(np.abs(y))))
    return float(np.ptp(d)) > 8 * np.finfo(float).eps * scale


def paired(a, b, seed: int, level: float = LEVEL) -> Paired:
    """Statistics of the paired difference a - b (a[k] and b[k] are one pair)."""
    x, y = _sample(a), _sample(b)
    if x.shape != y.shape or x.size == 0:
        raise ValueError(f"paired samples need equal, non-zero lengths (got {x.size} and {y.size})")
    d = x - y
    t_p = w_p = None
    if d.size >= 2 and _spread(d, x, y):
        t_p = _p(_scipy_stats().ttest_rel(x, y).pvalue)
    if d.size >= 2 and np.any(d != 0):
        w_p = _p(_scipy_stats().wilcoxon(x, y).pvalue)
    ci = t_interval(d, level)
    bs = bootstrap_ci(d, seed, level)
    return Paired(
        n=int(d.size), mean_a=float(np.mean(x)), mean_b=float(np.mean(y)), diff_mean=float(np.mean(d)),
        ci95=None if ci is None else list(ci), ci95_bootstrap=None if bs is None else list(bs), t_test_p=t_p, wilcoxon_p=w_p,
    )
