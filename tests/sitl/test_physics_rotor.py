"""Rotor aerodynamics at a fixed rotor speed against the measurements each model was taken from:
climb (kc), descent (mean T/T_h and RMS, Veismann et al. 2023 / Shetty & Selig 2011), the
fluctuation band, ground effect by covered share, translational lift, H-force and hub moment
(NASA/TM-2018-219758)."""

import tomllib
from pathlib import Path

import numpy as np
import pytest
from scipy.interpolate import PchipInterpolator
from scipy.signal import welch

from sitl.config import ConfigError, load_config

from sitl.physics import layout as L
from sitl.physics.dynamics import derivative, hold_inputs
from sitl.physics.plant import Plant, plant_outputs
from sitl.physics.rotor import (
    covered_ground_effect,
    ground_effect,
    hover_induced,
    axial_thrust_cv,
    axial_thrust_ratio,
    axial_thrust_rms,
    hub_moment_ratio,
    mean_ratio,
    rms_ratio,
    translational_inflow_drop,
)
from sitl.physics.vehicle import ROTOR, load_vehicle

STEADY = {"rotor.descent.rms_ratio": [0.0, 0.0, 0.0]}  # no fluctuation: the mean curve alone


def rotor_at(speed, overrides=None, seed=7):
    """Locked single-rotor rig with its rotor at `speed`, far above any surface, in still air."""
    plant = Plant(load_vehicle("single-rotor", lock_level=True, overrides=overrides), np.random.default_rng(seed))
    plant.x[L.X_OMEGA] = speed
    plant.a[:, L.A_SURF] = 1e6  # floor far below
    return plant


def thrust(plant):
    plant_outputs(plant.x, plant.throttle, plant.p, plant.g, plant.a, plant.b, plant.work, 0.0)
    return plant.a[0, L.A_THRUST]


W = 1200.0  # rad/s, ~120 g


def test_still_air_thrust_is_kt_w_squared():
    plant = rotor_at(W, STEADY)
    assert thrust(plant) == pytest.approx(plant.p[L.P_KT] * W * W, rel=1e-5)  # GE at 1e6 m: 1 + 1e-15


def test_climb_loses_thrust_by_the_measured_inflow_slope():
    plant = rotor_at(W, STEADY)
    vh = hover_induced(plant.p, W)
    plant.a[0, L.A_AIR + 2] = 0.5 * vh  # air moving down: the rotor climbs through it
    assert thrust(plant) == pytest.approx(plant.p[L.P_KT] * W * W - plant.p[L.P_KC] * W * 0.5 * vh, rel=1e-9)
    # thrust sensitivity s = (v_h / T) |dT/dV_c| of the shipped kc: 0.40, inside the 0.27-0.67
    # measured for small propellers (issue #8); halving or doubling kc leaves that range
    s = plant.p[L.P_KC] * vh / (plant.p[L.P_KT] * W)
    assert 0.27 <= s <= 0.67 and s == pytest.approx(0.40, abs=0.01)


def axial_curve(plant, xs):
    vh = hover_induced(plant.p, W)
    free = plant.p[L.P_KT] * W * W
    out = []
    for x in xs:
        plant.a[0, L.A_AIR + 2] = -x * vh  # NED: negative z = air rising through the disc
        out.append(thrust(plant) / free)
    return np.array(out)


# The measured points (figure read-offs, second-hand) the rotor's curves were taken from
MEASURED = tomllib.loads((Path(__file__).resolve().parents[2] / "docs/validation/rotor_measured.toml").read_text())
# issue #16's table, constant-speed T/T_h over the 4-6 in. rotors: x -> (low, high); 2.4: the 6x3 alone
MEASURED_BANDS = {0.5: (1.03, 1.07), 0.75: (0.99, 1.02), 1.0: (0.88, 0.90), 1.25: (0.70, 0.78),
                  1.5: (0.88, 0.93), 1.75: (0.97, 1.08), 2.0: (0.98, 1.15), 2.4: (1.33, 1.33)}


@pytest.mark.parametrize("x", sorted(MEASURED_BANDS))
def test_descent_mean_lies_in_the_measured_band(x):
    low, high = MEASURED_BANDS[x]
    assert low - 0.03 <= axial_thrust_ratio(x) <= high + 0.03


def test_descent_mean_has_the_measured_shape():
    xs = np.linspace(0.0, 2.4, 2401)
    ratio = axial_thrust_ratio(xs)
    assert np.all(np.abs(ratio[xs <= 0.75] - 1.0) <= 0.06)  # flat (slightly above 1) to 0.75
    k = int(np.argmin(ratio))
    assert xs[k] == pytest.approx(1.25, abs=0.01) and 0.70 <= ratio[k] <= 0.78  # minimum at 1.2-1.3
    assert np.all(ratio[(xs <= 0.85) | (xs >= 1.65)] > 0.95)  # the dip is narrow
    assert axial_thrust_ratio(2.4) > 1.25 and np.all(np.diff(ratio[xs >= 1.25]) > 0.0)  # windmill-brake rise
    assert axial_thrust_ratio(3.0) == axial_thrust_ratio(2.4)  # no measurement beyond: held


def test_descent_knots_are_the_means_of_the_read_offs():
    rot = load_config("rotor", ROTOR)
    v = MEASURED["descent"]["veismann_2023"]
    rotors = np.array([v["HQ 6x3"], v["HQ 5x4"], v["Gemfan 4x4.5"]])
    for x, band in MEASURED_BANDS.items():  # the read-offs are the table
        k = v["x"].index(x)
        assert (np.nanmin(rotors[:, k]), np.nanmax(rotors[:, k])) == pytest.approx(band)
    assert rot["descent.mean_at"] == pytest.approx([0.0, *v["x"]])
    assert rot["descent.mean_ratio"] == pytest.approx([1.0, *np.nanmean(rotors, axis=0)], abs=5e-4)  # hover: 1


def test_climb_side_keeps_kc():
    p = load_vehicle("single-rotor").params
    s = p[L.P_KC] * p[L.P_VH_GAIN] / p[L.P_KT]
    assert axial_thrust_ratio([-1.0, -0.5, 0.0]) == pytest.approx([1.0 - s, 1.0 - 0.5 * s, 1.0], rel=1e-12)


def test_compiled_curve_is_the_pchip_through_the_knots():
    rot = load_config("rotor", ROTOR)
    xs = np.linspace(0.0, 2.4, 977)
    mean = PchipInterpolator(rot["descent.mean_at"], rot["descent.mean_ratio"])(xs)
    rms = PchipInterpolator(rot["descent.rms_at"], rot["descent.rms_ratio"])(np.minimum(xs, 2.0))
    assert axial_thrust_ratio(xs) == pytest.approx(mean, abs=1e-12)
    assert axial_thrust_cv(xs) == pytest.approx(rms, abs=1e-12)
    assert axial_thrust_rms(xs) == pytest.approx(rms * mean, abs=1e-12)  # in T_h units: sigma / mean x mean


def test_world_thrust_follows_the_python_curve():
    """The plant's thrust at constant speed in axial air over the whole range (climb and descent)
    is kT w^2 axial_thrust_ratio(x), climb included: one definition for both."""
    plant = rotor_at(W, STEADY)
    xs = np.linspace(-1.0, 2.6, 181)
    assert axial_curve(plant, xs) == pytest.approx(axial_thrust_ratio(xs), rel=1e-9)


def test_fluctuation_curve_has_the_measured_values():
    """The measurements (Veismann et al. 2023 Fig. 7, Shetty & Selig 2011, as read second-hand)
    give sigma(T) / mean T, so issue #16's bands (0.12-0.18 at 1.25, 0.04-0.10 at 2) hold for
    axial_thrust_cv; the RMS of T/T_h is that times the mean T/T_h (0.73 at the minimum)."""
    assert axial_thrust_cv(0.0) < 0.02  # Veismann et al.: below 0.02 at hover (their balance's noise included)
    assert 0.12 <= axial_thrust_cv(1.25) <= 0.18  # peak 0.13-0.16 (Shetty & Selig 0.18)
    assert 0.04 <= axial_thrust_cv(2.0) <= 0.10  # still 0.06-0.08 at x = 2
    assert axial_thrust_cv(2.4) == axial_thrust_cv(2.0) > 0.04  # not zero past 2
    assert axial_thrust_cv(-1.0) == axial_thrust_cv(0.0)
    cv = axial_thrust_cv(np.linspace(0.0, 1.25, 126))
    assert np.all(np.diff(cv) > 0.0)  # rising from hover to the peak
    # in T_h units the three rotors' peaks are 0.16 x 0.71, 0.13 x 0.78, 0.14 x 0.70 = 0.098-0.114
    assert 0.098 <= axial_thrust_rms(1.25) <= 0.114 and axial_thrust_rms(1.25) < axial_thrust_cv(1.25) - 0.03
    assert axial_thrust_rms(2.0) == pytest.approx(axial_thrust_cv(2.0) * axial_thrust_ratio(2.0), rel=1e-12)


@pytest.mark.parametrize("bad, match", [
    ({"rotor.descent.mean_ratio": [0.9, 1.043, 1.057, 1.003, 0.893, 0.73, 0.903, 1.027, 1.087, 1.33]}, "start at 1"),
    ({"rotor.descent.mean_at": [0.0, 0.25, 0.5, 0.75, 1.0, 1.0, 1.5, 1.75, 2.0, 2.4]}, "increase"),
    ({"rotor.descent.rms_at": [0.5, 1.25, 2.0]}, "start at 0"),
])
def test_bad_descent_knots_are_refused(bad, match):
    with pytest.raises(ConfigError, match=match):
        load_vehicle("single-rotor", overrides=bad)


def fluctuation_trace(x, seconds=60.0, seed=3):
    """Thrust at constant rotor speed held at descent ratio x (the rotor speed frozen by a huge
    rotor inertia so the ESC cannot follow the fluctuation)."""
    plant = rotor_at(W, {"rotor.inertia": 1e6}, seed=seed)
    vh = hover_induced(plant.p, W)
    plant.a[0, L.A_AIR + 2] = -x * vh
    plant.throttle[0] = 0.0
    plant.run(2000, [0.0])
    n = int(seconds * 1000)
    out = np.empty(n)
    for k in range(n):
        plant.run(1, [0.0])
        out[k] = plant.a[0, L.A_THRUST]
    return out, vh, plant.p[L.P_KT] * plant.x[L.X_OMEGA] ** 2 * mean_ratio(plant.p, x)


@pytest.mark.parametrize("x, cv", [(0.0, 0.0), (0.6, None), (1.25, 0.143), (2.0, 0.07)])
def test_fluctuation_rms_at_hover_near_the_minimum_and_past_it(x, cv):
    """Simulated sigma(T) / mean T against the model's and the measured 0.143 (mean of the three
    rotors' peaks, the figures' basis) near the minimum and 0.07 at x = 2; and the RMS of T/T_h
    (T_h = kT w^2) against axial_thrust_rms: the fluctuation scales with the mean thrust, not T_h."""
    trace, _, mean = fluctuation_trace(x)
    p = load_vehicle("single-rotor").params
    assert np.mean(trace) / mean == pytest.approx(1.0, abs=0.02)  # zero-mean fluctuation
    assert np.std(trace) / mean == pytest.approx(rms_ratio(p, x), rel=0.15, abs=1e-6)  # 60 s: ~200 band periods
    assert np.std(trace) / (mean / mean_ratio(p, x)) == pytest.approx(axial_thrust_rms(x), rel=0.15, abs=1e-6)
    if cv is not None:
        assert rms_ratio(p, x) == pytest.approx(cv) == axial_thrust_cv(x)


def test_fluctuation_spectrum_lies_in_the_measured_band():
    trace, vh, _ = fluctuation_trace(1.25, seconds=120.0)
    f, pxx = welch(trace - trace.mean(), fs=1000.0, nperseg=8192)
    r = L.P_RADIUS
    st = f * load_vehicle("single-rotor").params[r] / vh  # f R / v_h
    band = st[pxx >= 0.5 * pxx.max()]
    # measured band f R / v_h ~0.02-0.1 (rotor.toml): the half-power band of the process
    assert band.min() == pytest.approx(0.02, abs=0.008) and band.max() == pytest.approx(0.10, abs=0.03)
    assert st[np.argmax(pxx)] == pytest.approx(0.045, rel=0.35)


def test_covered_ground_effect_between_the_free_and_the_full_disc_value():
    p = load_vehicle("seesaw").params
    r = p[L.P_RADIUS]
    full = ground_effect(p, 0.11)
    assert full == pytest.approx(1 / (1 - (r / (4 * 0.11)) ** 2), rel=1e-12)  # Cheeseman-Bennett
    assert covered_ground_effect(p, 1.0, 0.11, np.inf) == pytest.approx(full, rel=1e-12)
    assert covered_ground_effect(p, 0.0, 0.11, np.inf) == 1.0
    shares = np.linspace(0.0, 1.0, 11)
    values = [covered_ground_effect(p, c, 0.11, np.inf) for c in shares]
    assert np.all(np.diff(values) > 0.0)
    assert ground_effect(p, 0.1 * r) == pytest.approx(4 / 3, rel=1e-12)  # clamp at z = R / 2


def test_a_disc_wholly_over_one_surface_takes_that_surface_s_ratio_exactly():
    # covered_ground_effect skips the term of weight 0 (the compiled tick's hold_inputs, twice a
    # tick): the result must be the other surface's ratio bit for bit, and continuous with the blend
    p = load_vehicle("seesaw").params
    plate, floor = 0.11, 0.3
    assert covered_ground_effect(p, 0.0, plate, floor) == ground_effect(p, floor)
    assert covered_ground_effect(p, 1.0, plate, floor) == ground_effect(p, plate)
    assert ground_effect(p, plate) > ground_effect(p, floor) > 1.0  # the two ratios differ: a swap shows
    assert covered_ground_effect(p, 1e-9, plate, floor) == pytest.approx(ground_effect(p, floor), rel=1e-8)
    assert covered_ground_effect(p, 1.0 - 1e-9, plate, floor) == pytest.approx(ground_effect(p, plate), rel=1e-8)


@pytest.mark.parametrize("edgewise", [3.0, 9.0])
def test_edgewise_air_gives_glauert_translational_lift(edgewise):
    plant = rotor_at(W, STEADY)
    free = thrust(plant)
    vh = hover_induced(plant.p, W)
    vi = np.roots([1.0, 0.0, edgewise**2, 0.0, -(vh**4)])  # v_i^4 + V^2 v_i^2 - v_h^4 = 0
    vi = max(r.real for r in vi if abs(r.imag) < 1e-9)
    plant.a[0, L.A_AIR] = edgewise  # air along body x, in the disc plane
    assert thrust(plant) == pytest.approx(free + 2 * plant.p[L.P_KC] * W * (vh - vi), rel=1e-6)
    assert plant.a[0, L.A_DESC] == 0.0


def test_hub_moment_is_the_tables_with_the_hover_offset_removed():
    """NASA/TM-2018-219758, the isolated 10 in. SOLO rotor (Tables C68a/C69a, hover offset C84a)."""
    p = load_vehicle("seesaw").params
    m = MEASURED["hub_moment"]
    tip = m["rpm"] * 2 * np.pi / 60 * m["radius_in"] / 12  # ft/s
    v_lo, v_hi = m["speed_fts"]
    net_lo, net_hi = (np.array(m["my_inlb"]) - m["hover_my_inlb"]) / (np.array(m["fz_lb"]) * m["radius_in"])  # 0.133, 0.192 (raw 0.170, 0.223)
    assert p[L.P_HUB_MU_LO] == pytest.approx(v_lo / tip, rel=2e-3)
    assert p[L.P_HUB_MU_HI] == pytest.approx(v_hi / tip, rel=2e-3)
    assert hub_moment_ratio(p, v_lo / tip) == pytest.approx(net_lo, rel=5e-3)
    assert hub_moment_ratio(p, v_hi / tip) == pytest.approx(net_hi, rel=5e-3)
    # the basis is the one that vanishes in hover, where the model is 0; held above the range
    assert hub_moment_ratio(p, 0.0) == 0.0 and hub_moment_ratio(p, 0.3) == pytest.approx(net_hi, rel=5e-3)
    assert net_lo < hub_moment_ratio(p, 0.12) < net_hi


def test_headwind_gives_backward_h_force_and_the_measured_nose_up_hub_moment():
    plant = Plant(load_vehicle("quad", overrides=STEADY), np.random.default_rng(9))
    plant.x[L.X_POS + 2] = -10.0
    plant.x[L.X_OMEGA : L.X_OMEGA + 4] = W
    dx = np.zeros(L.NX)
    still = np.zeros(L.NX)
    hold_inputs(plant.x, plant.p, plant.g, plant.a)
    derivative(plant.x, np.zeros(4), plant.p, plant.g, plant.a, still, plant.work)
    plant.a[:, L.A_AIR] = -6.0  # 6 m/s from the front (air moving south)
    hold_inputs(plant.x, plant.p, plant.g, plant.a)
    derivative(plant.x, np.zeros(4), plant.p, plant.g, plant.a, dx, plant.work)
    p = plant.p
    # the hubs sit rz above the CoG (NED), 10 m up: the floor's ground effect is small but not nil
    rz = plant.g[0, L.G_X + 2]
    ge = ground_effect(p, 10.0 - rz) * plant.g[0, L.G_EFF]
    t = (p[L.P_KT] * W * W + 2 * p[L.P_KC] * W * translational_inflow_drop(p, W, 6.0)) * ge
    mu = 6.0 / (W * p[L.P_RADIUS])
    tilt = p[L.P_FLAP_A] * mu
    drag = p[L.P_DRAG] * 6.0
    assert (dx[L.X_VEL] - still[L.X_VEL]) * p[L.P_MASS] == pytest.approx(-4 * t * tilt - drag, rel=1e-6)  # small angle
    # pitch moment: four hub moments c(mu) T R nose-up, plus the tilted thrusts' lever about the CoG
    # (the hubs sit rz above it: the backward H-force there pitches nose-up too)
    my = 4 * (hub_moment_ratio(p, mu) * t * p[L.P_RADIUS] + rz * (-t * tilt))
    assert (dx[L.X_RATE + 1] - still[L.X_RATE + 1]) * p[L.P_IYY] == pytest.approx(my, rel=1e-4)
    assert my > 0.0  # nose-up
