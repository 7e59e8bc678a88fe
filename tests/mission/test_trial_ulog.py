"""A MAVLink trial's vehicles write their .tlog alone unless asked for the .ulg too (`--ulog`):
writing every loop signal was ~45 % of a vehicle's frame (docs/architecture.md)."""

from __future__ import annotations

from mission import protocols, trial_vehicle
from mission.settings import Settings
from mission.trial import Job


def test_the_vehicle_is_told_no_ulog_unless_the_trial_asks():
    p = protocols.get("hover-over-fan")
    args = trial_vehicle.vehicle_args(p, 1, 50, 14550, "logs", Settings(), ulog=False)
    assert "--no-ulog" in args and args[:2] == ["sitl", "--vehicle"]
    assert "--no-ulog" not in trial_vehicle.vehicle_args(p, 1, 50, 14550, "logs", Settings(), ulog=True)
    assert Job("hover-over-fan", "thrust", 1, 1, False, None).ulog is False
