"""MAVProxy 1.8, headless, driven through its stdin, against `flightstack sitl` at --speed 10 with a
southern-hemisphere home (the paper's lab in Brisbane): parameter download, param set, GUIDED, arm,
takeoff, `wp load` of a QGC WPL 110 file, AUTO, the mission edited in flight, `wp set`, RTL to the
end; `arm throttle force`, `rc 3` in STABILIZE, `disarm force`."""

from __future__ import annotations

import math
import queue
import re
import subprocess
import sys
import threading
import time

import pytest

from flightstack.commander.geo import GeoOrigin
from flightstack.commander.params import COMMANDER_PARAMS
from mavlink_harness import STARTUP_S, free_port, read_tlog
from sitl.process import make_params

pytest.importorskip("MAVProxy")
MODULES = "param,wp,mode,arm,cmdlong,misc,fence,rally,signing,log,rc"
HOME = GeoOrigin(-27.4975, 153.0137, 20.0)  # --home, as ArduPilot SITL takes it
HOME_ARG = f"{HOME.lat_deg},{HOME.lon_deg},{HOME.alt_m:g}"


def wpl(second_lon: float) -> str:
    return f"""QGC WPL 110
0\t1\t0\t16\t0\t0\t0\t0\t{HOME.lat_deg}\t{HOME.lon_deg}\t{HOME.alt_m}\t1
1\t0\t3\t16\t1\t0\t0\t0\t{HOME.lat_deg + 2e-6:.7f}\t{HOME.lon_deg}\t1.0\t1
2\t0\t3\t16\t1\t0\t0\t0\t{HOME.lat_deg + 2e-6:.7f}\t{second_lon:.7f}\t1.2\t1
3\t0\t3\t21\t0\t0\t0\t0\t0\t0\t0\t1
"""


EDITED_LON = HOME.lon_deg - 3e-6  # the second waypoint moved while AUTO flies the first
# a waypoint counts as reached within CMD_WP_RADIUS; the leg to it runs along the longitude, so the
# position at "reached" is up to that far east of it, in GLOBAL_POSITION_INT's 1e-7 deg units (the
# last position sent before the "reached" may be one message period earlier still: twice that)
WP_RADIUS_E7 = next(d.default for d in COMMANDER_PARAMS if d.name == "CMD_WP_RADIUS") / (
    111_319.49 * math.cos(math.radians(HOME.lat_deg))) * 1e7


class MavProxy:
    def __init__(self, port: int, cwd) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "MAVProxy.mavproxy", f"--master=udpin:127.0.0.1:{port}", "--mav20", "--no-state",
             f"--default-modules={MODULES}"],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, cwd=cwd, text=True, bufsize=1,
        )
        self.lines: queue.Queue[str] = queue.Queue()
        self.seen: list[str] = []
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            self.lines.put(line.rstrip())

    def send(self, command: str) -> None:
        self.proc.stdin.write(command + "\n")
        self.proc.stdin.flush()

    def expect(self, text: str, timeout: float = 30.0) -> str:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            try:
                line = self.lines.get(timeout=0.1)
            except queue.Empty:
                continue
            self.seen.append(line)
            if text in line:
                return line
        raise AssertionError(f"MAVProxy never printed {text!r}; last lines:\n" + "\n".join(self.seen[-30:]))

    def close(self) -> None:
        self.proc.kill()  # MAVProxy ignores SIGTERM while its shell waits on stdin
        self.proc.wait(timeout=10)


def show_param(mp: MavProxy, name: str) -> float:
    mp.send(f"param show {name}")
    line = mp.expect(f"{name} ")
    return float(re.search(rf"{name}\s+(-?[0-9.]+)", line).group(1))  # a prompt may follow on the line


@pytest.fixture
def mavproxy(sitl, gcs, tmp_path):
    port = free_port()
    # MAVProxy resends `rc` overrides at 10 Hz of wall time, 1 Hz of vehicle time at --speed 10; a
    # longer override timeout keeps a loaded test machine's stalls from ending them
    proc = sitl("--mavlink", f"udpout:127.0.0.1:{port}", "--mavlink", gcs.url, "--speed", "10",
                "--home", HOME_ARG, "--param", "CMD_RC_TIMEOUT=20")
    # MAVProxy starts once the vehicle has run a few simulated seconds (numba caches loaded or
    # compiled), so its 5 s guard times the parameter protocol, not a cold start
    gcs.wait_vehicle(STARTUP_S)
    gcs.wait("ATTITUDE", lambda m: m.time_boot_ms > 3000, timeout=STARTUP_S)
    (tmp_path / "mission.waypoints").write_text(wpl(HOME.lon_deg + 3e-6))
    (tmp_path / "edited.waypoints").write_text(wpl(EDITED_LON))
    mp = MavProxy(port, tmp_path)
    try:
        yield mp, proc
    finally:
        mp.close()


def test_mavproxy_params_guided_takeoff_auto_mission_edits_and_sticks(mavproxy, gcs):
    mp, proc = mavproxy
    mp.expect("online system 1", STARTUP_S)
    # "Received N parameters": every one of the vehicle's. A guard only: MODULES has no `ftp`, so
    # MAVProxy asks with PARAM_REQUEST_LIST at once (the FTP NAK that spares its ~11 s FTP timeout is
    # test_protocol's), and the download's wall time is the two processes' share of a loaded machine
    # (a 5 s bound here failed once at load 8-9)
    line = mp.expect("Received", 60.0)
    assert int(line.split("Received")[1].split()[0]) == len(make_params("quad"))
    assert gcs.wait("GLOBAL_POSITION_INT").lat == pytest.approx(HOME.lat_deg * 1e7, abs=20)  # south of the equator
    mp.send("param set TFB_ENABLE 0")
    for _ in range(50):  # MAVProxy's table takes the vehicle's echo; show it until it has
        if show_param(mp, "TFB_ENABLE") == 0.0:
            break
        time.sleep(0.1)
    else:
        raise AssertionError("TFB_ENABLE never read back as 0")
    mp.send("mode GUIDED")
    mp.expect("DO_SET_MODE: ACCEPTED")
    mp.send("arm throttle")
    mp.expect("ARMED")
    mp.send("takeoff 1")
    mp.expect("NAV_TAKEOFF: ACCEPTED")
    mp.send("wp load mission.waypoints")
    mp.expect("MISSION_ACK: TYPE_MISSION: ACCEPTED")
    mp.send("mode AUTO")
    mp.expect("DO_SET_MODE: ACCEPTED")
    mp.expect("Reached command #1", 60)
    # edited in flight, as from QGroundControl: accepted, and AUTO flies on with the new item 2
    mp.send("wp load edited.waypoints")
    mp.expect("MISSION_ACK: TYPE_MISSION: ACCEPTED")
    mp.expect("Reached command #2", 60)
    mp.send("wp set 1")  # back to item 1 while RTL flies
    for seq in (1, 2, 3):
        mp.expect(f"Reached command #{seq}", 60)
    mp.expect("DISARMED", 30)

    # force-arm (2989) past a pre-arm check: LAND does not allow arming; LAND then disarms it
    mp.send("mode LAND")
    mp.expect("DO_SET_MODE: ACCEPTED")
    mp.send("arm throttle")
    mp.expect("PreArm: mode LAND does not allow arming")
    mp.send("arm throttle force")
    mp.expect("ARMED")
    mp.expect("DISARMED", 30)

    # STABILIZE on the sticks: throttle above mid-stick (hover) climbs; disarm in flight needs force
    mp.send("mode STABILIZE")
    mp.expect("DO_SET_MODE: ACCEPTED")
    mp.send("arm throttle")
    mp.expect("ARMED")
    mp.send("rc 3 1600")
    gcs.drain()
    gcs.wait("RC_CHANNELS", lambda m: m.chan3_raw == 1600)
    gcs.wait("GLOBAL_POSITION_INT", lambda m: m.relative_alt > 300, timeout=30)
    mp.send("rc 3 1500")  # mid-stick: hover thrust
    mp.send("disarm")
    mp.expect("Disarm refused: in flight")
    mp.send("disarm force")
    mp.expect("DISARMED")
    assert "fence breach" not in "\n".join(mp.seen)

    assert proc.close() == 0
    assert [m.param_value for m in read_tlog(proc.log_dir, "PARAM_VALUE") if m.param_id == "TFB_ENABLE"][-1] == 0.0
    reached = [m.seq for m in read_tlog(proc.log_dir, "MISSION_ITEM_REACHED")]
    assert reached == [1, 2, 1, 2, 3]
    # where the first "reached #2" was: the edited waypoint, within twice the acceptance radius
    # (20 units here; the original waypoint is 60 units east; measured 11)
    before = []
    for m in read_tlog(proc.log_dir, ["GLOBAL_POSITION_INT", "MISSION_ITEM_REACHED"]):
        if m.get_type() == "MISSION_ITEM_REACHED" and m.seq == 2:
            break
        before.append(m)
    assert [m for m in before if m.get_type() == "GLOBAL_POSITION_INT"][-1].lon == pytest.approx(EDITED_LON * 1e7, abs=2 * WP_RADIUS_E7)
    forced = [m for m in read_tlog(proc.log_dir, "COMMAND_LONG") if m.command == 400 and m.param2]
    assert [(m.param1, m.param2) for m in forced] == [(1.0, 2989.0), (0.0, 21196.0)]
    outputs = read_tlog(proc.log_dir, "SERVO_OUTPUT_RAW")
    assert max(m.servo1_raw for m in outputs) > 1300 and min(m.servo1_raw for m in outputs) == 1000


def test_mavproxy_needs_the_signing_key(sitl, tmp_path):
    port = free_port()
    proc = sitl("--mavlink", f"udpout:127.0.0.1:{port}", "--speed", "10", "--signing-key", "correct-horse")
    mp = MavProxy(port, tmp_path)
    try:
        mp.expect("online system 1", STARTUP_S)
        mp.send("param set TFB_ENABLE 0")  # unsigned: ignored, as are MAVProxy's parameter requests
        time.sleep(1.0)
        assert not any("Received" in line for line in mp.seen)
        mp.send("signing key correct-horse")  # MAVProxy splits its arguments at spaces
        mp.send("param fetch")
        mp.expect("Received", 60)  # a guard: the download on a loaded machine
        assert show_param(mp, "TFB_ENABLE") == 1.0
        mp.send("param set TFB_ENABLE 0")  # signed now: accepted
        for _ in range(50):
            if show_param(mp, "TFB_ENABLE") == 0.0:
                break
            time.sleep(0.1)
        else:
            raise AssertionError("the signed set never took effect")
    finally:
        mp.close()
    assert proc.close() == 0
    sets = [m for m in read_tlog(proc.log_dir, "PARAM_SET") if m.param_id == "TFB_ENABLE"]
    assert len(sets) == 1 and sets[0].get_msgbuf()[2] & 1  # only the signed set was taken (and logged)
