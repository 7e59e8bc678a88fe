"""The compiled position/velocity Kalman filter against filterpy's KalmanFilter, sample by sample."""

from __future__ import annotations

import numpy as np
import pytest
from filterpy.common import Q_discrete_white_noise
from filterpy.kalman import KalmanFilter

from flightstack.estimation.kalman import PosVelKalman

G = 9.80665


def test_matches_filterpy_and_tracks_velocity():
    rng = np.random.default_rng(3)
    dt, pos_std, acc_std = 0.01, 5e-4, 0.5
    kf = PosVelKalman(pos_std, acc_std)
    kf.reset((0.0, 0.0, -1.0), 0)
    refs = []
    for k in range(3):
        f = KalmanFilter(dim_x=2, dim_z=1)
        f.x = np.array([[kf.x[k, 0]], [0.0]])
        f.F = np.array([[1.0, dt], [0.0, 1.0]])
        f.B = np.array([[0.5 * dt * dt], [dt]])
        f.H = np.array([[1.0, 0.0]])
        f.P = np.diag([1.0, 1.0])
        f.R = np.array([[pos_std**2]])
        f.Q = Q_discrete_white_noise(dim=2, dt=dt, var=acc_std**2)
        refs.append(f)
    # true motion: constant acceleration 0.3 m/s^2 north, level attitude; IMU specific force
    a_true = np.array([0.3, 0.0, 0.0])
    p, v = np.array([0.0, 0.0, -1.0]), np.zeros(3)
    for n in range(1, 301):
        v += a_true * dt
        p += v * dt - 0.5 * a_true * dt * dt + 0.5 * a_true * dt * dt
        f_body = (a_true[0], 0.0, -G)  # specific force at level attitude, FRD
        kf.propagate(n * 10_000, (0.0, 0.0, 0.0), f_body, G)
        z = p + rng.normal(0, pos_std, 3)
        kf.fuse(tuple(z))
        for k, f in enumerate(refs):
            f.predict(u=np.array([[(a_true[0], 0.0, 0.0)[k]]]))
            f.update(np.array([[z[k]]]))
    for k, f in enumerate(refs):
        np.testing.assert_allclose(kf.x[k], f.x[:, 0], rtol=0, atol=1e-12)
        np.testing.assert_allclose(kf.P[k], f.P, rtol=0, atol=1e-15)
    assert kf.x[0, 1] == pytest.approx(v[0], abs=0.01)


def test_gravity_is_removed_through_the_attitude():
    """A vehicle at rest tilted 10 deg: the rotated specific force plus gravity is zero acceleration."""
    kf = PosVelKalman(5e-4, 0.5)
    kf.reset((0.0, 0.0, 0.0), 0)
    roll = np.radians(10)
    f_body = (0.0, -G * np.sin(roll), -G * np.cos(roll))
    for n in range(1, 101):
        kf.propagate(n * 10_000, (roll, 0.0, 0.7), f_body, G)
    np.testing.assert_allclose(kf.x, 0.0, atol=1e-12)
