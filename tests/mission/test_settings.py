"""`trial --set KEY=VALUE`: refused before anything flies when a key or value is wrong; parsed into
world overrides and flight-stack parameters; passed on to `flightstack sitl --set`."""

import subprocess
import sys

import pytest

from flightstack.cli import main
from mission import settings
from mission.trial import run_trial
from sitl.config.loader import parse_assignment


@pytest.mark.parametrize("assignment, says", [
    ("rotor.no_such_key=1", "no_such_key"),
    ("nofile.key=1", "nofile.key"),
    ("rotor.radius=-0.1", "radius"),
    ("fan.jet.test_speed=fast", "not a number"),
    ("ATT_P_P=99", "ATT_P_P"),
    ("NO_SUCH_PARAM=1", "NO_SUCH_PARAM"),
    ("TFB_ENABLE=0", "sets it itself"),
    ("SIM_HOLD_AT=3", "sets it itself"),
    ("SIM_ACK_LEAD=0", "sets it itself"),  # the trial's flow control (mission/trial_vehicle.py)
    ("radius=1", "expected <file>.<key>"),
    ("rotor.radius", "expected KEY=VALUE"),
])
def test_bad_settings_are_refused_before_anything_flies(tmp_path, capsys, assignment, says):
    out = tmp_path / "x"
    assert main(["trial", "single-rotor-inflow", "--direct", "--runs", "1", "--set", assignment, "--out", str(out)]) == 2
    assert says in capsys.readouterr().err
    assert not out.exists()


def test_the_open_loop_trial_owns_its_output_limits(tmp_path, capsys):
    assert main(["trial", "rotor-in-fan", "--set", "TFB_OUT_MAX=0.5", "--out", str(tmp_path / "x")]) == 2
    assert "TFB_OUT_MAX" in capsys.readouterr().err


def test_a_key_of_another_vehicle_is_refused_naming_the_trial():
    with pytest.raises(settings.SettingsError, match="hover-over-fan"):
        run_trial("hover-over-fan", overrides={"seesaw.pivot.viscous": 0.01})


def test_parsing_splits_world_constants_from_parameters():
    s = settings.parse(["fan.jet.test_speed=6", "ATT_P_P=0.4", "single_rotor.rotors.x=[0.3]"])
    assert s.world == {"fan.jet.test_speed": 6, "single_rotor.rotors.x": [0.3]} and s.params == {"ATT_P_P": 0.4}
    # the world's half goes to a child SITL as options it parses back to the same values
    cli = s.cli()
    assert cli[::2] == ["--set", "--set"]
    assert dict(parse_assignment(a) for a in cli[1::2]) == s.world


def test_the_sitl_refuses_a_bad_world_key_with_exit_2(tmp_path):
    r = subprocess.run([sys.executable, "-m", "flightstack", "sitl", "--vehicle", "single-rotor", "--set", "rotor.nope=1",
                        "--mavlink", "udpout:127.0.0.1:9", "--log-dir", str(tmp_path), "--duration", "0.1"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "nope" in r.stderr
