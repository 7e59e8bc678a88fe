"""`flightstack sitl` as a process: options, clean stop on SIGTERM / --duration, logs that standard
tools read (pymavlink tlog, pyulog ULog) even after a kill -9, clear errors for bad arguments."""

from __future__ import annotations

import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from pyulog import ULog

from mavlink_harness import read_tlog


def _ulog(log_dir) -> ULog:
    (path,) = Path(log_dir).glob("*.ulg")
    return ULog(str(path))


def test_duration_as_fast_as_possible_writes_both_logs(tmp_path, gcs):
    out = subprocess.run(
        [sys.executable, "-m", "flightstack", "sitl", "--duration", "3", "--speed", "1e9", "--mavlink", gcs.url,
         "--log-dir", str(tmp_path), "--param", "SIM_WIND_SPD=2", "--home=-33.9,151.2,10"],
        capture_output=True, text=True, timeout=300,  # guard: a cold start compiles numba code
    )
    assert out.returncode == 0, out.stderr
    log = _ulog(tmp_path)
    state = log.get_dataset("vehicle_local_position").data
    stamps = state["timestamp"]
    assert len(stamps) == 300 and set(np.diff(stamps)) == {10_000}  # one row per 10 ms frame, 3 simulated s
    signals = log.get_dataset("loop_signals").data
    assert {"thrust_meas[3]", "thrust_target[0]", "throttle[2]", "tfb_on[1]", "pos_error[2]"} <= set(signals)
    assert log.initial_parameters["SIM_WIND_SPD"] == pytest.approx(2.0)
    gpos = read_tlog(tmp_path, "GLOBAL_POSITION_INT")
    assert gpos and abs(gpos[-1].lat - (-339000000)) < 100
    assert 0 <= stamps[-1] // 1000 - gpos[-1].time_boot_ms < 100  # 10 Hz stream, simulated time stamps
    assert {m.get_type() for m in read_tlog(tmp_path, ["ATT_POS_MOCAP", "HEARTBEAT"])} == {"ATT_POS_MOCAP", "HEARTBEAT"}


@pytest.mark.parametrize("stop, exit_code", [(signal.SIGTERM, 0), (signal.SIGKILL, -signal.SIGKILL)])
def test_sigterm_stops_cleanly_and_kill_leaves_readable_logs(sitl, gcs, tmp_path, stop, exit_code):
    proc = sitl("--mavlink", gcs.url, "--speed", "5")
    gcs.wait_vehicle()
    gcs.wait("ATTITUDE", lambda m: m.time_boot_ms >= 2000)
    proc.proc.send_signal(stop)
    assert proc.proc.wait(timeout=20) == exit_code
    stamps = _ulog(tmp_path).get_dataset("vehicle_local_position").data["timestamp"]
    assert stamps[-1] >= 2_000_000 and set(np.diff(stamps)) == {10_000}  # every frame up to the last flushed
    assert read_tlog(tmp_path, "HEARTBEAT")


@pytest.mark.parametrize("args, message", [
    (["--param", "TFB_ENABLE=7"], "TFB_ENABLE"),
    (["--param", "NO_SUCH=1"], "NO_SUCH"),
    (["--home", "95,8,400"], "home"),
    (["--speed", "0"], "--speed"),
    (["--mavlink", "udpout:nohost"], "nohost"),
    (["--log-dir", "/proc/no/such/dir"], "/proc/no/such/dir"),
])
def test_bad_arguments_fail_with_a_clear_message(tmp_path, args, message):
    out = subprocess.run([sys.executable, "-m", "flightstack", "sitl", "--duration", "0.1", "--log-dir",
                          str(tmp_path), "--mavlink", "udpout:127.0.0.1:9", *args],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 2
    assert message in out.stderr


def test_parameter_file_then_param_options(tmp_path):
    from flightstack.cli import build_parser
    from sitl.process import build

    path = tmp_path / "p.toml"
    path.write_text("TFB_ENABLE = 0\nSIM_FAN_THR = 30.0\nFS_GCS_ENABLE = 5\n")
    args = build_parser().parse_args(["sitl", "--params", str(path), "--param", "SIM_FAN_THR=45",
                                      "--mavlink", "udpout:127.0.0.1:9", "--log-dir", str(tmp_path)])
    sim = build(args)
    try:
        assert (sim.params["TFB_ENABLE"], sim.params["SIM_FAN_THR"], sim.params["FS_GCS_ENABLE"]) == (0, 45.0, 5)
        assert sim.world.fan.throttle_percent == pytest.approx(45.0)  # the SIM_ knob reached the world
    finally:
        sim.close()


def test_no_ulog_writes_the_tlog_alone(tmp_path, gcs):
    out = subprocess.run(
        [sys.executable, "-m", "flightstack", "sitl", "--duration", "1", "--speed", "1e9", "--mavlink", gcs.url,
         "--log-dir", str(tmp_path), "--no-ulog"],
        capture_output=True, text=True, timeout=300,  # guard: a cold start compiles numba code
    )
    assert out.returncode == 0, out.stderr
    assert [p.suffix for p in tmp_path.iterdir()] == [".tlog"]
    assert {m.get_type() for m in read_tlog(tmp_path, ["ATT_POS_MOCAP", "HEARTBEAT"])} == {"ATT_POS_MOCAP", "HEARTBEAT"}
