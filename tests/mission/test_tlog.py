"""Reading .tlog files into arrays: vehicle time, one system, position source fallback."""

import pytest

from mission import tlog
from mission.tlog import TlogError

MAV = tlog.MAV


def test_reads_position_attitude_named_and_text(tmp_path, tlog_writer):
    path = tmp_path / "a.tlog"
    w = tlog_writer(path)
    w.heartbeat()
    for k in range(5):
        t_ms = 1000 + 10 * k
        w.send(MAV.MAVLink_local_position_ned_message(t_ms, 0.1 * k, 0.0, -1.0, 0, 0, 0))
        w.send(MAV.MAVLink_attitude_message(t_ms, 0.0, 0.01 * k, 0.0, 0, 0, 0))
        w.send(MAV.MAVLink_named_value_float_message(t_ms, b"THR0", 0.5 + k))
        if k == 2:
            w.send(MAV.MAVLink_statustext_message(6, b"hello"))
    # a repeat of the last stamp is not a new sample
    w.send(MAV.MAVLink_local_position_ned_message(1040, 9.0, 9.0, 9.0, 0, 0, 0))
    w.close()
    t = tlog.read(path)
    pos = t.position()
    assert pos.t_us.tolist() == [1_000_000, 1_010_000, 1_020_000, 1_030_000, 1_040_000]
    assert pos.values[:, 0] == pytest.approx([0.0, 0.1, 0.2, 0.3, 0.4])
    assert t.attitude.values[4, 1] == pytest.approx(0.04)
    assert t.named["THR0"].values == pytest.approx([0.5, 1.5, 2.5, 3.5, 4.5])
    assert t.texts == ((1_020_000, "hello"),)


def test_falls_back_to_mocap_and_ignores_other_systems(tmp_path, tlog_writer):
    path = tmp_path / "b.tlog"
    gcs = tlog_writer(path, sysid=255)
    gcs.heartbeat(autopilot=MAV.MAV_AUTOPILOT_INVALID)
    gcs.close()
    with open(path, "ab") as f:  # the vehicle's packets follow the GCS's in the same file
        w = tlog_writer(tmp_path / "v.tlog", sysid=7)
        w.heartbeat()
        for k in range(3):
            w.send(MAV.MAVLink_att_pos_mocap_message(2_000_000 + 5000 * k, [1, 0, 0, 0], 1.0, 2.0, -0.5 - k))
        w.close()
        f.write((tmp_path / "v.tlog").read_bytes())
    t = tlog.read(path)
    assert t.system == 7 and t.local_position is None
    assert t.position().t_us.tolist() == [2_000_000, 2_005_000, 2_010_000]
    assert t.position().values[:, 2] == pytest.approx([-0.5, -1.5, -2.5])


def test_no_vehicle_is_a_clear_error(tmp_path, tlog_writer):
    path = tmp_path / "c.tlog"
    w = tlog_writer(path, sysid=255)
    w.heartbeat(autopilot=MAV.MAV_AUTOPILOT_INVALID)
    w.close()
    with pytest.raises(TlogError, match="no autopilot heartbeat"):
        tlog.read(path)


def test_no_position_is_a_clear_error(tmp_path, tlog_writer):
    path = tmp_path / "d.tlog"
    w = tlog_writer(path)
    w.heartbeat()
    w.close()
    with pytest.raises(TlogError, match="no LOCAL_POSITION_NED or ATT_POS_MOCAP"):
        tlog.read(path).position()


def test_missing_file(tmp_path):
    with pytest.raises(TlogError, match="no such log file"):
        tlog.read(tmp_path / "none.tlog")
