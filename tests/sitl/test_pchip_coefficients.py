"""rotor.segment_coefficients gives scipy.interpolate.PchipInterpolator's segment cubics to the bit
(the world is built from them: the descent curves of rotor.toml), without importing scipy.interpolate
in the simulation: for the shipped knots and for seeded random ones with every shape PCHIP treats
apart (extrema, flat runs, end slopes clipped to 0 or to 3 m, two and three knots)."""

import tomllib
from pathlib import Path

import numpy as np
import pytest
from scipy.interpolate import PchipInterpolator

from sitl.physics.rotor import segment_coefficients

ROT = tomllib.loads((Path(__file__).resolve().parents[2] / "sitl" / "config" / "rotor.toml").read_text())["descent"]


def _scipy(x, y):
    return PchipInterpolator(x, y).c[::-1].T.ravel()


def _same_bits(x, y):
    ours, theirs = segment_coefficients(x, y), _scipy(x, y)
    assert ours.dtype == theirs.dtype and ours.shape == theirs.shape
    assert ours.tobytes() == theirs.tobytes(), (x, y, ours - theirs)


@pytest.mark.parametrize("name", ["mean", "rms"])
def test_the_shipped_descent_curves(name):
    _same_bits(np.array(ROT[f"{name}_at"]["value"]), np.array(ROT[f"{name}_ratio"]["value"]))


def test_seeded_random_knots_of_every_shape():
    rng = np.random.default_rng(19)
    for n in [2, 3, 4, 5, 8, 13] * 40:
        x = np.cumsum(rng.uniform(0.05, 2.0, n)) - 0.3
        y = rng.normal(0.0, 1.0, n)
        if rng.random() < 0.3:  # flat runs and repeated values: slope 0 by the rule
            y[rng.integers(0, n, max(1, n // 2))] = y[0]
        if rng.random() < 0.3:  # monotone: no extremum, the harmonic mean everywhere inside
            y = np.sort(y)
        _same_bits(x, y)


@pytest.mark.parametrize("x, y", [
    ([0.0, 1.0], [2.0, 5.0]),  # two knots: the line
    ([0.0, 1.0, 2.0], [0.0, 1.0, 0.0]),  # an extremum inside
    ([0.0, 0.1, 3.0], [0.0, 1.0, 1.5]),  # an end slope that overshoots: clipped to 3 m
    ([0.0, 2.0, 2.1], [0.0, 1.0, -5.0]),  # an end slope of the other sign than its segment: 0
    ([0.0, 1.0, 2.0, 3.0], [1.0, 1.0, 1.0, 1.0]),  # flat
])
def test_the_shapes_pchip_treats_apart(x, y):
    _same_bits(np.array(x), np.array(y))


def test_non_finite_knots_are_refused():
    with pytest.raises(ValueError, match="finite"):
        segment_coefficients(np.array([0.0, 1.0, 2.0]), np.array([0.0, np.nan, 1.0]))
