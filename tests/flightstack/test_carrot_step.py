"""The compiled carrot step (flightstack/commander/carrot_step.py) against trajectory.py's, bit for
bit: CPython's math.hypot over a million pairs of every magnitude a flight meets (where the C
library's hypot differs in the last bit for hundreds of them), and `shape` toward a goal from
random carrots, near and far, moving and at rest, on and off the limits."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from flightstack.commander import carrot_step
from flightstack.commander.trajectory import Carrot, Limits, same_bits, shape


@njit(cache=True)
def _hypots(a, b, out, libm):
    for i in range(a.shape[0]):
        out[i] = math.hypot(a[i], b[i]) if libm else carrot_step.hypot(a[i], b[i])


def test_hypot_is_cpythons_to_the_bit_where_the_c_librarys_is_not():
    rng = np.random.default_rng(7)
    n = 200_000
    a = np.concatenate([rng.standard_normal(n) * 10.0 ** rng.integers(-9, 4, n) for _ in range(5)])
    b = a * rng.choice([0.0, 1e-12, 1e-6, 1.0, -1.0, 3.0, 1e6], a.size) + rng.standard_normal(a.size) * 1e-3
    a[:4], b[:4] = (0.0, 0.0, 3.0, -0.0), (0.0, 4.0, 0.0, 1e-300)  # zeros, an exact triangle, a tiny one
    python = np.array([math.hypot(x, y) for x, y in zip(a.tolist(), b.tolist())])
    compiled, libm = np.empty_like(a), np.empty_like(a)
    _hypots(a, b, compiled, False)
    _hypots(a, b, libm, True)
    assert np.array_equal(compiled.view(np.int64), python.view(np.int64))
    assert (libm.view(np.int64) != python.view(np.int64)).sum() > 100  # what the C library's would have cost


def test_shape_toward_a_goal_is_pythons_to_the_bit():
    rng = np.random.default_rng(11)
    lim = Limits(0.5, 0.4, 0.3, 1.0, 0.8)
    dt = 10_000 * 1e-6
    for k in range(20_000):
        scale = 10.0 ** rng.integers(-8, 2)  # from a resolved hold to a leg metres long
        p = tuple((rng.standard_normal(3) * scale).tolist())
        v = tuple((rng.standard_normal(3) * rng.choice([0.0, 1e-6, 0.1, 1.0])).tolist())
        goal = tuple((np.asarray(p) + rng.standard_normal(3) * scale * rng.choice([0.0, 1e-9, 1.0], 3)).tolist())
        want = shape(Carrot(p, v), dt, lim, goal)
        got = carrot_step.shape_to_goal(*p, *v, *goal, lim.speed_xy, lim.speed_up, lim.speed_dn, lim.accel_xy,
                                        lim.accel_z, dt)  # fmt: skip
        assert same_bits(Carrot(*got), want), (k, p, v, goal, got, want)


def test_same_bits_tells_the_zeros_apart_as_trajectory_does():
    h = np.zeros(18)
    assert carrot_step.same_bits(h, 0, 9)
    h[12] = -0.0
    assert not carrot_step.same_bits(h, 0, 9)
    assert not same_bits(Carrot((0.0, 0.0, 0.0)), Carrot((0.0, 0.0, 0.0), (-0.0, 0.0, 0.0)))
    h[12], h[3] = math.nan, math.nan  # NaN is never the same (== is false), in both
    assert not carrot_step.same_bits(h, 0, 9)
