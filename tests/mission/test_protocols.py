"""Trial protocols against the paper's numbers (DESIGN.md "Experiments"), read through the world's files."""

import numpy as np
import pytest

from mission import protocols


def test_fan_trials_run_the_step_schedule_with_3_s_of_settled_air():
    p = protocols.get("seesaw-inflow")
    # 10 steps up of 1.5 s, 1.5 s held at 100 %, 9 steps down, then 3 s settled: 33 s start to start
    assert p.run_s == pytest.approx(33.0) and p.window == (0.0, 33.0) and p.before == (-3.0, 0.0)
    level = p.disturbance_level(np.array([0.0, 1.4, 1.5, 15.2, 16.4, 29.9, 30.0, 32.9]))
    assert level == pytest.approx([0.1, 0.1, 0.2, 1.0, 1.0, 0.1, 0.0, 0.0])


def test_plate_cycle_is_in_wait_out_wait():
    p = protocols.get("seesaw-ground-effect")
    assert p.run_s == pytest.approx(2 * (1.6 + 3.0)) and p.before == (-3.0, 0.0)
    level = p.disturbance_level(np.array([0.0, 1.6, 4.0, 6.2, 9.0]))
    assert level == pytest.approx([0.0, 1.0, 1.0, 0.0, 0.0], abs=1e-9)


def test_rigs_have_the_30_deg_stops_and_flight_has_none():
    assert protocols.get("single-rotor-inflow").limit_deg == pytest.approx(30.0)
    assert protocols.get("seesaw-crosswind").limit_deg == pytest.approx(30.0)
    assert protocols.get("hover-over-fan").limit_deg is None


def test_every_trial_of_the_paper_and_a_clear_error_otherwise():
    assert set(protocols.PROTOCOLS) == {
        "rotor-in-fan", "single-rotor-inflow", "seesaw-inflow", "seesaw-crosswind", "seesaw-ground-effect", "hover-over-fan",
    }
    with pytest.raises(ValueError, match="no such trial"):
        protocols.get("hover")


def test_the_levels_are_kept_per_schedule_and_grid_and_each_call_gets_its_own():
    """disturbance_level is kept per parameters and instants (a sweep's flights at one point analyse
    one grid): a caller changing its array reaches no later call, and a changed schedule (the same
    grid) gives its own levels."""
    tau = np.array([0.5, 1.6, 9.5, 20.9])
    p = protocols.get("single-rotor-inflow")
    first = p.disturbance_level(tau)
    assert first == pytest.approx([0.1, 0.2, 0.7, 0.7])
    first[:] = 5.0
    assert p.disturbance_level(tau) == pytest.approx([0.1, 0.2, 0.7, 0.7])
    faster = p.with_world({"fan.schedule.step_time": 1.0})
    assert faster.disturbance_level(tau) == pytest.approx([0.1, 0.2, 1.0, 0.0])
