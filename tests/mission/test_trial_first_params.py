"""A MAVLink trial's vehicle has its mode's parameters from its first frame, as the in-process
vehicle has them: the script's own set of them over the link lands wherever the vehicle's clock is
by then, and a classic vehicle that left the thrust loop at its arming instant (its clock at the
first hold first) flew another flight than one that left it disarmed (docs/architecture.md: 2 of 7
unpaced jobs did). The job hands the mode's parameters to the vehicle's command line, where the
SITL applies them before its first frame."""

from __future__ import annotations

import contextlib

from mission import protocols, script, trial, trial_vehicle
from mission.settings import Settings
from sitl.process import make_params


def _params_of(args: list[str]) -> dict[str, float]:
    return dict((a.split("=")[0], float(a.split("=")[1])) for flag, a in zip(args, args[1:]) if flag == "--param")


def test_the_vehicles_command_line_carries_the_first_parameters():
    p = protocols.get("hover-over-fan")
    args = trial_vehicle.vehicle_args(p, 1, 50, 14550, "logs", Settings(), False, script.mode_params("classic"))
    got = _params_of(args)
    assert {k: got[k] for k in ("TFB_ENABLE", "TFB_SOURCE", "ATT_LAW")} == {"TFB_ENABLE": 0, "TFB_SOURCE": 0, "ATT_LAW": 0}
    assert got[script.HOLD] == script.ARM_AT_US * 1e-6 and got["SIM_ACK_LEAD"] == trial_vehicle.ACK_LEAD_S
    # as the SITL applies them: in its table before the World's first frame
    table = make_params("quad", assignments={k: v for k, v in got.items()})
    assert table["TFB_ENABLE"] == 0 and make_params("quad")["TFB_ENABLE"] == 1


def test_a_mavlink_job_hands_its_modes_parameters_to_the_vehicle(monkeypatch):
    seen = {}

    @contextlib.contextmanager
    def launched(protocol, seed, speed, log_dir, world, mocap, ulog, first):
        seen[protocol.name] = dict(first)
        raise RuntimeError("not flown")
        yield

    monkeypatch.setattr(trial_vehicle, "over_mavlink", launched)
    for mode in ("classic", "fc", "indi"):
        try:
            trial.fly_job(trial.Job("hover-over-fan", mode, 1, 1, False, None), lambda k: None)
        except RuntimeError:
            pass
        assert seen["hover-over-fan"] == script.mode_params(mode)
