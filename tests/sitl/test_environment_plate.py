"""Moving ground plate: leading-edge position at the paper's key instants, repetitions, and the
surface beneath a point."""

import math

import numpy as np
import pytest

from sitl.config import ConfigError
from sitl.environment import plate as P

S = 1_000_000
ROTOR = np.array([0.35, 0.0, -0.50])  # rotor 0 of a rig pivoting at the origin, 50 cm up
PIVOT = np.array([0.0, 0.0, -0.50])


@pytest.fixture(scope="module")
def params():
    return P.load_plate_params()


@pytest.fixture
def plate(params):
    p = P.Plate(params)
    p.place(ROTOR, PIVOT, travel=[0.0, 1.0, 0.0])
    return p


@pytest.mark.parametrize(
    "t_s, lead",
    [
        (0.0, -0.30),  # leading edge 30 cm outside the rotor centre
        (0.8, -0.05),  # half-way (half-cosine profile)
        (1.6, 0.20),  # 20 cm past the centre after 1.6 s
        (3.0, 0.20),
        (4.6, 0.20),  # 3 s wait ends
        (5.4, -0.05),
        (6.2, -0.30),  # back out after 1.6 s
        (9.2, -0.30),  # 3 s wait, next cycle starts
        (10.0, -0.05),
    ],
)
def test_leading_edge_at_key_instants(params, t_s, lead):
    assert P.plate_lead_offset(params, round(t_s * S)) == pytest.approx(lead, abs=1e-12)


def test_profile_is_smooth_with_peak_speed_pi_over_two_times_mean(params):
    h = 1000
    v = (P.plate_lead_offset(params, 800_000 + h) - P.plate_lead_offset(params, 800_000 - h)) / (2 * h * 1e-6)
    assert v == pytest.approx(math.pi / 2 * 0.5 / 1.6, rel=1e-6)
    v0 = (P.plate_lead_offset(params, h) - P.plate_lead_offset(params, 0)) / (h * 1e-6)
    assert abs(v0) < 0.002


def test_cycle_repeats_then_stops_out(params, plate):
    assert P.plate_cycle_duration_us(params) == 9_200_000
    plate.start(0)
    assert plate.sequence_duration_us == 92 * S  # paper: 10 repetitions
    P.plate_step(plate.state, params, 9 * 9_200_000 + 3 * S)
    assert plate.state[P.S_LEAD] == pytest.approx(0.20)
    P.plate_step(plate.state, params, 92 * S)
    assert plate.state[P.S_LEAD] == pytest.approx(-0.30) and plate.state[P.S_T0] == -1.0
    plate.start(S, repetitions=2)
    P.plate_step(plate.state, params, S + 9_200_000 + 2 * S)
    assert plate.state[P.S_LEAD] == pytest.approx(0.20)
    P.plate_step(plate.state, params, S + 2 * 9_200_000)
    assert plate.state[P.S_T0] == -1.0


def test_surface_beneath_rotor_is_the_plate_only_while_it_covers_it(params, plate):
    plate.start(0)
    P.plate_step(plate.state, params, 0)
    assert P.plate_surface_z(plate.state, params, ROTOR) == math.inf  # rig stands high: no ground
    P.plate_step(plate.state, params, 3 * S)
    assert P.plate_surface_z(plate.state, params, ROTOR) == pytest.approx(ROTOR[2] + 0.11)
    beside_pivot = np.array([0.05, 0.0, -0.5])  # 5 cm out from the pivot: inside the 7 cm gap
    assert P.plate_surface_z(plate.state, params, beside_pivot) == math.inf
    outer = np.array([0.66, 0.0, -0.5])  # the plate reaches 7 + 60 = 67 cm out
    assert P.plate_surface_z(plate.state, params, outer) == pytest.approx(-0.39)
    below = ROTOR + np.array([0.0, 0.0, 0.2])  # under the plate: the plate is not beneath it
    assert P.plate_surface_z(plate.state, params, below) == math.inf
    on_ground = P.Plate(params, ground_z=0.0)
    assert P.plate_surface_z(on_ground.state, params, ROTOR) == 0.0


def test_bad_placement_and_repetitions_change_nothing(params, plate):
    before = plate.state.copy()
    with pytest.raises(ValueError, match="perpendicular"):
        plate.place(ROTOR, PIVOT, travel=[1.0, 1.0, 0.0])
    with pytest.raises(ValueError, match="repetitions"):
        plate.start(0, repetitions=0)
    assert np.array_equal(before, plate.state)
    with pytest.raises(ConfigError, match="motion.repetitions"):
        P.load_plate_params(overrides={"motion.repetitions": 2.5})
