"""The plant's midpoint (RK2) step against classic RK4 (the scheme it replaced, kept here as the
reference) and against the 0.05 ms solution.

Scenes: the quad in the fan jet at 100 %, tumbling (1, -0.5, 0.3) rad/s under a throttle step that
spins two rotors up and two down; the see-saw driven into its deflection stop. Two questions:
- is it the rule it claims (second order: halving the step quarters the error, with the inputs
  frozen so that only the integrator errs), and how far from RK4 is it at the 1 ms tick?
- does the choice matter next to the inputs the plant holds over a tick (air and ground effect
  from the tick's start state, a first-order hold)? The held inputs' error is the same for both
  schemes, so the midpoint step may not be much further from the fine solution than RK4 is.
Tolerances are stated per quantity after 0.5 s (docs/architecture.md "Numerics").
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from flightstack.control.thrust_map import throttle_for_thrust
from sitl.physics import layout as L
from sitl.physics.dynamics import derivative, hold_inputs, midpoint_step
from sitl.physics.quaternion import normalise
from sitl.world import QUAD_HOVER_POINT, World

T = 0.5  # s
FINE = 5e-5  # s, the reference step


def _rk4(x, thr, p, g, a, h):
    k = [np.zeros(L.NX) for _ in range(4)]
    w = np.zeros((L.NW, L.NWC))
    derivative(x, thr, p, g, a, k[0], w)
    derivative(x + 0.5 * h * k[0], thr, p, g, a, k[1], w)
    derivative(x + 0.5 * h * k[1], thr, p, g, a, k[2], w)
    derivative(x + h * k[2], thr, p, g, a, k[3], w)
    x += h / 6.0 * (k[0] + 2.0 * k[1] + 2.0 * k[2] + k[3])
    normalise(x, L.X_Q)
    n = g.shape[0]
    x[L.X_OMEGA : L.X_OMEGA + n] = np.maximum(x[L.X_OMEGA : L.X_OMEGA + n], 0.0)


def _integrate(scheme, scene, h, held):
    """The state after T s of steps h; held: inputs re-held each step from its start state (as the
    plant does), else frozen at the start."""
    x0, thr, p0, g, a0 = scene
    x, a, p = x0.copy(), a0.copy(), p0.copy()
    p[L.P_DT] = h
    work = np.zeros((L.NW, L.NWC))
    hold_inputs(x, p, g, a)
    for _ in range(int(round(T / h))):
        if held:
            hold_inputs(x, p, g, a)
        if scheme == "rk4":
            _rk4(x, thr, p, g, a, h)
        else:
            midpoint_step(x, thr, p, g, a, work)
    return x


def _quad():
    """Spun up for 0.2 s at the calm-air hover of the quad's parameter files (speed and throttle from
    its mass, kT and motor), then stepped."""
    w = World("quad", seed=3)
    w.set_fan_throttle(100.0)
    p = w.plant.p
    thrust = p[L.P_MASS] * p[L.P_GRAV] / 4.0
    w.place(QUAD_HOVER_POINT, math.sqrt(thrust / p[L.P_KT]))
    w.advance(200, np.full(4, throttle_for_thrust(thrust, p[L.P_KT], p[L.P_KQ], p[L.P_LAMBDA], p[L.P_RES], p[L.P_EMF])))
    pl = w.plant
    x = pl.x.copy()
    x[L.X_RATE : L.X_RATE + 3] = (1.0, -0.5, 0.3)
    return x, np.array([0.7, 0.4, 0.6, 0.5]), pl.p.copy(), pl.g, pl.a.copy()


def _seesaw():
    w = World("seesaw", seed=3)
    pl = w.plant
    x = pl.x.copy()
    x[L.X_OMEGA : L.X_OMEGA + 2] = 900.0
    x[L.X_RATE + 1] = 3.0  # rad/s towards the +x end's stop
    return x, np.array([0.2, 0.5]), pl.p.copy(), pl.g, pl.a.copy()


def _errors(x, ref):
    d = np.abs(x - ref)
    return np.array([d[L.X_POS : L.X_POS + 3].max(), d[L.X_VEL : L.X_VEL + 3].max(), d[L.X_Q : L.X_Q + 4].max(),
                     d[L.X_RATE : L.X_RATE + 3].max(), d[L.X_OMEGA : L.X_OMEGA + 4].max()])  # fmt: skip


# after 0.5 s at the 1 ms tick, inputs frozen: position m, velocity m/s, quaternion, rates rad/s, rotor rad/s
# (measured: quad 9.1e-6, 1.6e-4, 1.3e-4, 3.4e-4, 2.9e-3; see-saw well inside). The rotor's torque
# follows its thrust and climb through the air (sitl/physics/rotor.py aero_torque), so the body's
# integration error reaches the rotor speed (5.6e-6 rad/s while the torque was kQ w^2 alone)
TOL = np.array([5e-5, 1e-3, 1e-3, 2e-3, 5e-3])


@pytest.mark.parametrize("make", [_quad, _seesaw], ids=["quad", "seesaw"])
def test_midpoint_step_within_tolerance_of_rk4_at_the_tick(make):
    scene = make()
    ref = _integrate("rk4", scene, 1e-3, held=False)
    assert np.all(_errors(_integrate("mid", scene, 1e-3, held=False), ref) < TOL)


def test_midpoint_step_is_second_order():
    scene = _quad()
    ref = _integrate("rk4", scene, FINE, held=False)
    coarse = _errors(_integrate("mid", scene, 1e-3, held=False), ref)
    fine = _errors(_integrate("mid", scene, 5e-4, held=False), ref)
    ratio = coarse[[0, 1, 3, 4]] / fine[[0, 1, 3, 4]]  # position, velocity, rates, rotor speed
    assert np.all((ratio > 3.5) & (ratio < 4.5)), ratio  # 4 for a second-order rule (2 for Euler)


def test_held_inputs_not_the_integrator_set_the_error_at_the_tick():
    scene = _quad()
    ref = _integrate("rk4", scene, FINE, held=True)
    rk4 = _errors(_integrate("rk4", scene, 1e-3, held=True), ref)
    mid = _errors(_integrate("mid", scene, 1e-3, held=True), ref)
    # position, velocity, attitude, rates, rotor speed: both within 25 % of each other (rotor speed
    # measured 0.021 rad/s for both: the held air reaches it through the torque; far below the
    # 0.1 rad/s of one ESC step)
    assert np.all(mid < 1.25 * rk4), (mid, rk4)
    assert mid[4] < 0.1
