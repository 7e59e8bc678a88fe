"""Rotor aerodynamics at a fixed rotor speed: inflow damping, ground effect, VRS, flapping."""

import numpy as np
import pytest

from sitl.physics import layout as L
from sitl.physics.dynamics import derivative, hold_inputs
from sitl.physics.plant import Plant, plant_outputs
from sitl.physics.rotor import hover_induced, translational_inflow_drop
from sitl.physics.vehicle import load_vehicle

NO_FLUCT = {"rotor.vrs.fluctuation": 0.0}


def rotor_at(speed, overrides=None):
    """Locked single-rotor rig with its rotor at `speed`, far above any surface, in still air."""
    plant = Plant(load_vehicle("single-rotor", lock_level=True, overrides=overrides), np.random.default_rng(7))
    plant.x[L.X_OMEGA] = speed
    plant.a[:, L.A_SURF] = 1e6  # "surface" far below
    return plant


def thrust(plant):
    plant_outputs(plant.x, plant.throttle, plant.p, plant.g, plant.a, plant.b, False)
    return plant.a[0, L.A_THRUST]


def hub_height(plant):
    plant_outputs(plant.x, plant.throttle, plant.p, plant.g, plant.a, plant.b, False)
    return plant.a[0, L.A_HUB + 2]


W = 1200.0  # rad/s, ~120 g


def test_still_air_thrust_is_kt_w_squared():
    plant = rotor_at(W)
    assert thrust(plant) == pytest.approx(plant.p[L.P_KT] * W * W, rel=1e-5)  # GE at 1e6 m: 1 + 1e-15


def test_ground_effect_ratio_at_one_diameter_and_clamp():
    plant = rotor_at(W)
    free = thrust(plant)
    r = plant.p[L.P_RADIUS]
    plant.a[0, L.A_SURF] = hub_height(plant) + 2 * r  # surface one diameter below the hub
    assert thrust(plant) / free == pytest.approx(1 / (1 - (1 / 8) ** 2), rel=1e-9)
    plant.a[0, L.A_SURF] = hub_height(plant) + 0.1 * r  # below the clamp at z = R / 2
    assert thrust(plant) / free == pytest.approx(4 / 3, rel=1e-9)


def test_upward_air_outside_vrs_raises_thrust_linearly():
    plant = rotor_at(W, NO_FLUCT)
    free = thrust(plant)
    vh = hover_induced(plant.p, W)
    up = 2.2 * vh  # windmill brake state, far outside the VRS region: no VRS loss
    plant.a[0, L.A_AIR + 2] = -up
    # air rising through the disc is a descent relative to the air: dv = -up, more thrust
    assert thrust(plant) == pytest.approx(free + plant.p[L.P_KC] * W * up, rel=1e-9)
    assert plant.a[0, L.A_VRS] == 0.0


@pytest.mark.parametrize("ratio", [-0.3, -1.0, -1.4, -1.8])
def test_vrs_region_loses_thrust_beyond_the_linear_term(ratio):
    plant = rotor_at(W, NO_FLUCT)
    free = thrust(plant)
    vh = hover_induced(plant.p, W)
    plant.a[0, L.A_AIR + 2] = ratio * vh  # NED: negative z = air moving up through the disc
    linear = free + plant.p[L.P_KC] * W * (-ratio * vh)
    shape = plant.a[0, L.A_VRS] if thrust(plant) else 0.0
    assert 0.0 < shape <= 1.0
    assert thrust(plant) == pytest.approx(linear * (1 - plant.p[L.P_VRS_LOSS] * shape), rel=1e-9)
    if ratio == -1.4:
        assert shape > 0.9  # near the peak of Leishman's curve


@pytest.mark.parametrize("edgewise", [3.0, 9.0])
def test_edgewise_air_gives_glauert_translational_lift(edgewise):
    plant = rotor_at(W, NO_FLUCT)
    free = thrust(plant)
    vh = hover_induced(plant.p, W)
    vi = np.roots([1.0, 0.0, edgewise**2, 0.0, -(vh**4)])  # v_i^4 + V^2 v_i^2 - v_h^4 = 0
    vi = max(r.real for r in vi if abs(r.imag) < 1e-9)
    plant.a[0, L.A_AIR] = edgewise  # air along body x, in the disc plane
    assert thrust(plant) == pytest.approx(free + 2 * plant.p[L.P_KC] * W * (vh - vi), rel=1e-6)
    assert plant.a[0, L.A_VRS] == 0.0


def test_climb_far_outside_vrs_has_no_loss_or_fluctuation():
    plant = rotor_at(W)
    plant.a[0, L.A_FLUCT] = 2.0  # a large fluctuation sample must have no effect outside VRS
    vh = hover_induced(plant.p, W)
    plant.a[0, L.A_AIR + 2] = 2.0 * vh  # air moving down: the rotor climbs through it
    # climbing relative to the air: inflow damping takes thrust away
    assert thrust(plant) == pytest.approx(plant.p[L.P_KT] * W * W - plant.p[L.P_KC] * W * 2.0 * vh, rel=1e-9)
    assert plant.a[0, L.A_VRS] == 0.0


def test_vrs_fluctuation_is_low_frequency_and_only_inside_the_region():
    plant = Plant(load_vehicle("single-rotor", lock_level=True), np.random.default_rng(8))
    plant.run(1500, [0.48])
    vh = hover_induced(plant.p, plant.x[L.X_OMEGA])
    thrusts = {}
    for name, air in (("inside", -1.2 * vh), ("outside", 2.2 * vh)):
        plant.a[0, L.A_AIR + 2] = air
        plant.run(500, [0.48])
        trace = []
        for _ in range(4000):
            plant.run(1, [0.48])
            trace.append(plant.a[0, L.A_THRUST])
        thrusts[name] = np.array(trace)
    inside = thrusts["inside"] - np.convolve(thrusts["inside"], np.ones(1001) / 1001, mode="same")
    assert np.std(inside[600:-600]) / np.mean(thrusts["inside"]) > 0.03
    assert np.std(thrusts["outside"]) < 1e-6 * np.mean(thrusts["outside"])
    # low-frequency: strongly correlated from one tick to the next (white noise would give ~0)
    dev = inside[600:-600]
    assert np.corrcoef(dev[:-1], dev[1:])[0, 1] > 0.95


def test_headwind_flapping_gives_backward_force_and_nose_up_moment():
    plant = Plant(load_vehicle("quad"), np.random.default_rng(9))
    plant.x[L.X_POS + 2] = -10.0
    plant.x[L.X_OMEGA : L.X_OMEGA + 4] = W
    dx = np.zeros(L.NX)
    still = np.zeros(L.NX)
    hold_inputs(plant.x, plant.p, plant.g, plant.a)
    derivative(plant.x, np.zeros(4), plant.p, plant.g, plant.a, still)
    plant.a[:, L.A_AIR] = -6.0  # 6 m/s from the front (air moving south)
    hold_inputs(plant.x, plant.p, plant.g, plant.a)
    derivative(plant.x, np.zeros(4), plant.p, plant.g, plant.a, dx)
    assert dx[L.X_RATE + 1] - still[L.X_RATE + 1] > 0.0  # nose-up
    assert dx[L.X_VEL] - still[L.X_VEL] < 0.0  # pushed downwind
    t = plant.p[L.P_KT] * W * W + 2 * plant.p[L.P_KC] * W * translational_inflow_drop(plant.p, W, 6.0)
    tilt = plant.p[L.P_FLAP_A] * 6.0 / (W * plant.p[L.P_RADIUS])
    drag = plant.p[L.P_DRAG] * 6.0
    assert (dx[L.X_VEL] - still[L.X_VEL]) * plant.p[L.P_MASS] == pytest.approx(-4 * t * tilt - drag, rel=1e-6)  # small angle
