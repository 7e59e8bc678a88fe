"""6-DOF rigid body: hover equilibrium, free fall, torque-free rotation, ground contact."""

import math

import numpy as np
import pytest

from sitl.physics import layout as L
from sitl.physics.plant import Plant
from sitl.physics.quaternion import rotate
from sitl.physics.rotor import ground_effect
from sitl.physics.vehicle import load_vehicle


def quad(overrides=None, altitude=None):
    plant = Plant(load_vehicle("quad", overrides=overrides), np.random.default_rng(2))
    if altitude is not None:
        plant.x[L.X_POS + 2] = -altitude
        plant.a[:, L.A_SURF] = 0.0
    return plant


def test_hover_equilibrium_matches_analytic_speed_and_voltage():
    plant = quad(altitude=20.0)
    p = plant.p
    m, g = p[L.P_MASS], p[L.P_GRAV]
    ge = ground_effect(p, 20.0 - 0.03)  # hub 3 cm above the CoG
    w = math.sqrt(m * g / (4 * p[L.P_KT] * ge))
    volts = (p[L.P_LAMBDA] ** 2 / p[L.P_RES] * w + p[L.P_KQ] * w * w) * p[L.P_RES] / p[L.P_LAMBDA]
    current = (volts - p[L.P_LAMBDA] * w) / p[L.P_RES]
    # V_bus = EMF - R_int * 4 (V / V_bus) I  ->  V_bus^2 - EMF V_bus + 4 R_int V I = 0
    emf, rint = p[L.P_EMF], p[L.P_RINT]
    vbus = 0.5 * (emf + math.sqrt(emf * emf - 16 * rint * volts * current))
    throttle = volts / vbus
    assert 0.4 < throttle < 0.6  # the chosen motor/prop/mass give a mid-range hover throttle
    plant.x[L.X_OMEGA : L.X_OMEGA + 4] = w
    plant.run(2000, [throttle] * 4)
    assert np.allclose(plant.x[L.X_OMEGA : L.X_OMEGA + 4], w, rtol=1e-9)
    assert abs(plant.x[L.X_POS + 2] + 20.0) < 1e-6
    assert np.all(np.abs(plant.x[L.X_VEL : L.X_VEL + 3]) < 1e-6)
    assert np.all(np.abs(plant.x[L.X_RATE : L.X_RATE + 3]) < 1e-6)  # rounding of cos 45 deg only
    assert plant.b[L.B_VOLT] == pytest.approx(vbus, rel=1e-9)
    assert plant.a[:, L.A_THRUST].sum() == pytest.approx(m * g, rel=1e-7)


def test_free_fall_follows_g_t_squared_over_two():
    plant = quad({"quad.body.drag": 0.0}, altitude=100.0)
    plant.run(1000, [0.0] * 4)
    g = plant.p[L.P_GRAV]
    assert plant.x[L.X_POS + 2] == pytest.approx(-100.0 + 0.5 * g * 1.0**2, abs=1e-9)
    assert plant.x[L.X_VEL + 2] == pytest.approx(g * 1.0, abs=1e-9)
    assert np.allclose(plant.b[L.B_ACC : L.B_ACC + 3], 0.0, atol=1e-6)  # an IMU feels nothing


def test_torque_free_rotation_conserves_angular_momentum_and_energy():
    inertia = np.array([2e-3, 3e-3, 5e-3])
    plant = quad({"quad.body.drag": 0.0, "quad.body.yaw_drag": 0.0, "quad.body.inertia": inertia.tolist()}, altitude=1e4)
    plant.x[L.X_RATE : L.X_RATE + 3] = [3.0, -2.0, 5.0]  # tumbling near the intermediate axis

    def invariants():
        w = plant.x[L.X_RATE : L.X_RATE + 3]
        h = inertia * w
        return np.array(rotate(plant.x, L.X_Q, *h)), 0.5 * float(np.dot(w, h))

    h0, e0 = invariants()
    plant.run(10_000, [0.0] * 4)  # 10 s
    h1, e1 = invariants()
    assert np.linalg.norm(h1 - h0) / np.linalg.norm(h0) < 1e-6
    assert abs(e1 - e0) / e0 < 1e-6
    assert not np.allclose(plant.x[L.X_RATE : L.X_RATE + 3], [3.0, -2.0, 5.0], atol=0.1)  # it did tumble


def test_yaw_spin_decays_with_the_airframe_rotational_drag():
    """A free spin about body z with the rotors stopped: I_zz r' = -gamma r (plus the rotors' own
    H-force drag, zero with the rotors still), so r(t) = r0 exp(-gamma t / I_zz) to RK4 accuracy."""
    plant = quad({"quad.body.drag": 0.0}, altitude=1e4)
    gamma, izz = plant.p[L.P_YAW_DRAG], plant.p[L.P_IZZ]
    assert gamma == 1.78e-3  # quad.toml: Mueller & D'Andrea's 2.75e-3 scaled by m l^2
    plant.x[L.X_RATE + 2] = 20.0
    plant.run(1000, [0.0] * 4)  # 1 s
    assert plant.x[L.X_RATE + 2] == pytest.approx(20.0 * math.exp(-gamma * 1.0 / izz), rel=1e-6)


def test_rests_on_the_ground_at_idle():
    plant = quad()
    plant.run(1000, [0.1] * 4)
    assert plant.x[L.X_POS + 2] == -plant.p[L.P_CONTACT_H]
    assert np.all(plant.x[L.X_VEL : L.X_VEL + 3] == 0.0)
    assert plant.b[L.B_CONTACT] == 1.0


def test_lands_without_bouncing_or_sinking():
    plant = quad()
    floor = -plant.p[L.P_CONTACT_H]
    plant.x[L.X_POS + 2] = floor - 0.5
    plant.x[L.X_VEL] = 1.0  # sliding forward on touchdown
    heights = []
    for _ in range(800):
        plant.run(1, [0.0] * 4)
        heights.append(plant.x[L.X_POS + 2])
    touch = next(i for i, z in enumerate(heights) if z == floor)
    assert all(z == floor for z in heights[touch:])  # no bounce, never through the ground
    assert plant.x[L.X_VEL + 2] == 0.0
    assert plant.x[L.X_VEL] == 0.0  # friction stopped the slide (mu g = 4.9 m/s^2)


def test_takes_off_when_thrust_exceeds_weight():
    plant = quad()
    plant.run(1000, [0.8] * 4)
    assert plant.x[L.X_POS + 2] < -plant.p[L.P_CONTACT_H] - 0.1
    assert plant.b[L.B_CONTACT] == 0.0


@pytest.mark.parametrize(
    "throttle, axis, sign",
    [
        ([0.6, 0.5, 0.6, 0.5], 1, +1),  # front rotors (0 FR, 2 FL) harder: nose up, +pitch rate
        ([0.6, 0.5, 0.5, 0.6], 0, -1),  # right rotors (0 FR, 3 RR) harder: roll left, -roll rate
        ([0.6, 0.6, 0.5, 0.5], 2, +1),  # CCW rotors (0, 1) harder: reaction yaws clockwise, +yaw rate
    ],
)
def test_quad_x_rotor_order_and_spin_give_arducopter_signs(throttle, axis, sign):
    plant = quad(altitude=20.0)
    plant.x[L.X_OMEGA : L.X_OMEGA + 4] = 1350.0
    plant.run(100, throttle)
    rates = plant.x[L.X_RATE : L.X_RATE + 3]
    assert sign * rates[axis] > 0.05
    assert np.all(np.abs(np.delete(rates, axis)) < 0.05 * abs(rates[axis]))


@pytest.mark.parametrize("rate, speed", [(1.0, 5.0), (3.0, 5.0), (3.0, 0.0)])
def test_load_cell_axial_specific_force_of_a_rotating_translating_body(rate, speed):
    """Free fall (no drag, rotors stopped) while pitching steadily and moving north: the hub's
    specific force is only the centripetal a = w x (w x r), so along the rotor axis (body -z) it is
    w^2 r_z (r_z the hub's body z). Differencing v.u instead would add -v.(w x u), ~speed * rate."""
    plant = quad({"quad.body.drag": 0.0}, altitude=100.0)
    plant.x[L.X_VEL] = speed
    plant.x[L.X_RATE + 1] = rate  # about body y, a principal axis: torque-free and steady
    plant.run(1, [0.0] * 4)  # one tick so the hub velocity of the previous tick is known
    for _ in range(300):
        plant.run(1, [0.0] * 4)
        rz = plant.g[:, L.G_X + 2]
        assert np.allclose(plant.a[:, L.A_FAXIAL], rate**2 * rz, atol=2e-3)
    assert plant.x[L.X_RATE + 1] == pytest.approx(rate, rel=1e-9)


def test_body_drag_pulls_towards_the_rotors_mean_air():
    """m v' = m g e_z - c_d (v - v_air), v_air the mean of the air at the rotors (dynamics.derivative):
    from rest with the rotors stopped, v(t) = (v_air + m g e_z / c_d)(1 - exp(-c_d t / m)) per axis."""
    c = 0.2
    plant = quad({"quad.body.drag": c}, altitude=100.0)
    plant.a[:, L.A_AIR : L.A_AIR + 3] = [[1.0, 0.0, 0.0], [3.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 2.0, -4.0]]
    plant.run(1000, [0.0] * 4)
    m, g = plant.p[L.P_MASS], plant.p[L.P_GRAV]
    settle = 1.0 - math.exp(-c * 1.0 / m)
    expected = (np.array([1.0, 1.0, -1.0]) + [0.0, 0.0, m * g / c]) * settle
    np.testing.assert_allclose(plant.x[L.X_VEL : L.X_VEL + 3], expected, rtol=1e-6)
