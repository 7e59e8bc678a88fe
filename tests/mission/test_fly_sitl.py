"""`flightstack fly` against the real `flightstack sitl`, then `flightstack error` on the tlog it recorded."""

import pytest

from flightstack.cli import main
from mission import tlog, wpl


def test_fly_hover_mission_then_error_on_its_tlog(tmp_path, sitl, capsys):
    port = sitl("quad", "--speed", "20")
    log = tmp_path / "fly.tlog"
    mission = wpl.shipped("hover_over_fan")
    assert main(["fly", str(mission), "--connect", f"udpin:127.0.0.1:{port}", "--tlog", str(log), "--timeout", "300"]) == 0
    out = capsys.readouterr().out
    assert "reached item 3" in out and "landed and disarmed" in out
    t = tlog.read(log)
    z = t.position().values[:, 2]
    hold = wpl.load(mission)[2]
    assert -z.min() == pytest.approx(hold.z, abs=0.1)  # flew to the mission's altitude
    assert abs(z[-1]) < 0.15  # and came back down
    # the recorded log, measured against the hold point (home is the origin)
    assert main(["error", str(log), "--setpoint", f"0,0,{-hold.z}"]) == 0
    assert "log" in capsys.readouterr().out
