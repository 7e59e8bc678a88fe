"""The tick's rotor aerodynamics, four rotors at once in branch-free vector loops
(sitl/physics/dynamics.py rotors_aero), rotor by rotor against the branches of the scalar formulas
written out here (the module docstring of sitl/physics/rotor.py: climb, the measured descent curve,
the vortex-ring and windmill-brake induced velocity, a stopped rotor, ground effect, Glauert's
edgewise drop, the flapping tilt and the three pieces of the hub moment), and against the scalar
rotor_wrench. Each case set is one call on four rotors, so the loops take their vector path (four
lanes); the see-saw's two rotors take the scalar remainder of the same loops."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sitl.physics import layout as L
from sitl.physics.dynamics import hold_inputs, rotor_wrench, rotors_aero
from sitl.physics.plant import Plant, plant_outputs
from sitl.physics.rotor import mean_ratio, rms_ratio
from sitl.physics.vehicle import load_vehicle

RTOL, ATOL = 1e-11, 1e-13  # rounding (FMA contraction differs between the loops and Python)
M = L.MAX_ROTORS


def oracle(p, omega, climb, ux, uy, fluct, ge, eff):
    """rotor.rotor_aero's formulas with their branches, in plain Python: (thrust, torque, descent
    ratio, tilt, direction x, y, hub moment) and the regime of the induced velocity."""
    vh = omega * p[L.P_VH_GAIN]
    xd = 0.0 if climb >= 0.0 or vh <= 1e-6 else -climb / vh
    speed = math.hypot(ux, uy)
    v2, vh4 = speed * speed, vh**4
    vi2 = 2.0 * vh4 / (v2 + math.sqrt(v2 * v2 + 4.0 * vh4)) if vh4 > 0.0 else 0.0
    drop = vh - math.sqrt(vi2)
    t = p[L.P_KT] * omega**2 * mean_ratio(p, xd) - p[L.P_KC] * omega * (max(climb, 0.0) - 2.0 * drop)
    t = max(t * (1.0 + rms_ratio(p, xd) * fluct) * ge, 0.0)
    t_oge = t / ge
    vh2 = t_oge * p[L.P_INV_2RHOA]
    if vh2 <= 0.0:
        vi, regime = 0.0, "no thrust"
    elif climb >= 0.0:
        vi, regime = -0.5 * climb + math.sqrt(0.25 * climb**2 + vh2), "climb"
    else:
        x = -climb / math.sqrt(vh2)
        if x >= 2.0:
            vi, regime = -0.5 * climb - math.sqrt(0.25 * climb**2 - vh2), "windmill"
        else:
            k = p[L.P_VRS : L.P_VRS + 4]
            vi, regime = math.sqrt(vh2) * (1 + k[0] * x + k[1] * x**2 + k[2] * x**3 + k[3] * x**4), "vrs"
    q = 0.0
    if omega > 1e-6:
        q = t_oge * (climb + vi - drop) / omega + (p[L.P_KQ] - p[L.P_KT] * p[L.P_VH_GAIN]) * omega**2
    t *= eff
    dx, dy = (ux / speed, uy / speed) if speed > 1e-9 else (ux, uy)
    tip = max(omega * p[L.P_RADIUS], 1.0)
    tilt = min(p[L.P_FLAP_A] * speed / tip, p[L.P_FLAP_MAX])
    mu, lo, hi = speed / tip, p[L.P_HUB_MU_LO], p[L.P_HUB_MU_HI]
    if mu <= lo:
        c = p[L.P_HUB_CM_LO] * mu / lo
    elif mu >= hi:
        c = p[L.P_HUB_CM_HI]
    else:
        c = p[L.P_HUB_CM_LO] + (p[L.P_HUB_CM_HI] - p[L.P_HUB_CM_LO]) * (mu - lo) / (hi - lo)
    return (t, q, xd, tilt, dx, dy, c * t * p[L.P_RADIUS]), regime


LANES = (L.R_T, L.R_Q, L.R_XD, L.R_TILT, L.R_DIR, L.R_DIR + 1, L.R_HUB)
VH = 1350.0 * load_vehicle("quad").params[L.P_VH_GAIN]  # hover induced velocity at the hover speed
# per rotor: (omega rad/s, disc air in body axes (3) m/s, fluctuation, ground effect, propeller share)
CASES = {
    "climb, calm, hover": [(1350, (0, 0, 0), 0, 1, 1), (1350, (0, 0, 3), 0, 1, 1),
                           (900, (0, 0, 0.5), 0.3, 1, 1), (1800, (0, 0, 8), -0.2, 1, 0.8)],
    "descent flat, VRS dip, windmill": [(1350, (0, 0, -0.5 * VH), 0, 1, 1), (1350, (0, 0, -1.25 * VH), 0.4, 1, 1),
                                        (1350, (0, 0, -1.9 * VH), 0, 1, 1), (1350, (0, 0, -3.0 * VH), -0.3, 1, 1)],
    "ground effect, chipped": [(1350, (0, 0, 0), 0, 1.35, 1), (1350, (0, 0, -VH), 0, 1.1, 1),
                               (1350, (0, 0, 2), 0, 1.02, 0.7), (1200, (0, 0, -2.5 * VH), 0, 1.2, 1)],
    "edgewise: hub moment's three pieces": [(1350, (3, 0, 0), 0, 1, 1), (1350, (-8, 6, -1), 0, 1, 1),
                                            (1350, (0, 25, 0), 0, 1, 1), (300, (40, -30, 1), 0.5, 1, 1)],
    "stopped, no thrust, still air": [(0, (0, 0, -3), 0, 1, 1), (0, (2, 1, 0), 0, 1, 1),
                                      (150, (0, 0, -30), -0.99, 1, 1), (1350, (0, 0, 0), 0, 1, 1)],
}


def _case(vehicle, rotors):
    pl = Plant(load_vehicle(vehicle), np.random.default_rng(0))
    x, a, g = pl.x, pl.a, pl.g.copy()
    x[L.X_VEL : L.X_VEL + 3] = 0.0
    x[L.X_RATE : L.X_RATE + 3] = 0.0
    for i, (omega, air, fluct, ge, eff) in enumerate(rotors):
        x[L.X_OMEGA + i] = omega
        a[i, L.A_AIRB : L.A_AIRB + 3] = air
        a[i, L.A_FLUCT], a[i, L.A_GE], g[i, L.G_EFF] = fluct, ge, eff
    return pl, x, a, g


def _lanes(pl, x, a, g):
    w = np.zeros((L.NW, L.NWC))
    rotors_aero(x, pl.p, g, a, 0.0, 0.0, 0.0, w)
    return np.array([[w[L.W_ROT, k * M + i] for k in LANES] for i in range(g.shape[0])])


def _expected(pl, x, a, g):
    rows, regimes = [], []
    for i in range(g.shape[0]):
        air = a[i, L.A_AIRB : L.A_AIRB + 3]  # body velocity 0: climb = air z, in-plane = -air x, y
        row, regime = oracle(pl.p, x[L.X_OMEGA + i], air[2], -air[0], -air[1], a[i, L.A_FLUCT], a[i, L.A_GE], g[i, L.G_EFF])
        rows.append(row)
        regimes.append(regime)
    return np.array(rows), regimes


@pytest.mark.parametrize("name", CASES)
def test_the_four_rotor_loops_match_the_branches_rotor_by_rotor(name):
    pl, x, a, g = _case("quad", CASES[name])
    expected, _ = _expected(pl, x, a, g)
    np.testing.assert_allclose(_lanes(pl, x, a, g), expected, rtol=RTOL, atol=ATOL)
    for i in range(4):  # the scalar composition (tests, bench) agrees with the loops
        t, fx, fy, fz, mx, my, mz, climb, xd, q = rotor_wrench(x, pl.p, g, a, i, 0.0, 0.0, 0.0)
        np.testing.assert_allclose([t, q, xd], expected[i, :3], rtol=RTOL, atol=ATOL)


def test_the_cases_cover_every_branch():
    """Else a regime could drop out of the comparison above unnoticed."""
    seen, hub_pieces = set(), set()
    for rotors in CASES.values():
        pl, x, a, g = _case("quad", rotors)
        _, regimes = _expected(pl, x, a, g)
        seen.update(regimes)
        for i in range(4):
            speed = math.hypot(a[i, L.A_AIRB], a[i, L.A_AIRB + 1])
            mu = speed / max(x[L.X_OMEGA + i] * pl.p[L.P_RADIUS], 1.0)
            hub_pieces.add("low" if mu <= pl.p[L.P_HUB_MU_LO] else "high" if mu >= pl.p[L.P_HUB_MU_HI] else "mid")
    assert seen == {"climb", "vrs", "windmill", "no thrust"}
    assert hub_pieces == {"low", "mid", "high"}
    # the tilt's limit is reached somewhere, and the thrust's floor at 0
    pl, x, a, g = _case("quad", CASES["edgewise: hub moment's three pieces"])
    assert _lanes(pl, x, a, g)[3, 3] == pl.p[L.P_FLAP_MAX]
    pl, x, a, g = _case("quad", CASES["stopped, no thrust, still air"])
    assert np.all(_lanes(pl, x, a, g)[:2, 0] == 0.0)


def test_the_two_rotor_seesaw_takes_the_same_loops_remainder():
    pl, x, a, g = _case("seesaw", [CASES["descent flat, VRS dip, windmill"][1], CASES["edgewise: hub moment's three pieces"][1]])
    expected, _ = _expected(pl, x, a, g)
    np.testing.assert_allclose(_lanes(pl, x, a, g), expected, rtol=RTOL, atol=ATOL)


def test_the_tick_outputs_are_the_lanes_of_the_end_state():
    """plant_outputs (the load cells' thrust, the torque, the descent ratio) through the world's
    own hold of the air and the ground effect."""
    pl, x, a, g = _case("quad", CASES["descent flat, VRS dip, windmill"])
    a[:, L.A_AIR : L.A_AIR + 3] = a[:, L.A_AIRB : L.A_AIRB + 3]  # level: body axes are NED's
    a[:, L.A_SURF] = x[L.X_POS + 2] + 0.3  # a floor 0.3 m below: ground effect
    plant_outputs(x, pl.throttle, pl.p, g, a, pl.b, pl.work, 0.0)
    hold_inputs(x, pl.p, g, a)
    assert np.all(a[:, L.A_GE] > 1.0)
    expected, _ = _expected(pl, x, a, g)
    np.testing.assert_allclose(a[:, [L.A_THRUST, L.A_TORQUE, L.A_DESC]], expected[:, :3], rtol=RTOL, atol=ATOL)
