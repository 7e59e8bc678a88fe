"""MAVProxy 1.8, headless, driven through its stdin, against `flightstack sitl` at --speed 10:
parameter download, param set, GUIDED, arm, takeoff, `wp load` of a QGC WPL 110 file, AUTO to the end."""

from __future__ import annotations

import queue
import re
import subprocess
import sys
import threading
import time

import pytest

from mavlink_harness import HOME, STARTUP_S, free_port, read_tlog

pytest.importorskip("MAVProxy")
MODULES = "param,wp,mode,arm,cmdlong,misc,fence,rally,signing,log"

WPL = f"""QGC WPL 110
0\t1\t0\t16\t0\t0\t0\t0\t{HOME.lat_deg}\t{HOME.lon_deg}\t{HOME.alt_m}\t1
1\t0\t3\t16\t1\t0\t0\t0\t{HOME.lat_deg + 2e-6:.7f}\t{HOME.lon_deg}\t1.0\t1
2\t0\t3\t16\t0\t0\t0\t0\t{HOME.lat_deg + 2e-6:.7f}\t{HOME.lon_deg + 3e-6:.7f}\t1.2\t1
3\t0\t3\t21\t0\t0\t0\t0\t0\t0\t0\t1
"""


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
    proc = sitl("--mavlink", f"udpout:127.0.0.1:{port}", "--mavlink", gcs.url, "--speed", "10")
    # MAVProxy starts once the vehicle has run a few simulated seconds (numba caches loaded or
    # compiled), so its 5 s guard times the parameter protocol, not a cold start
    gcs.wait_vehicle(STARTUP_S)
    gcs.wait("ATTITUDE", lambda m: m.time_boot_ms > 3000, timeout=STARTUP_S)
    (tmp_path / "mission.waypoints").write_text(WPL)
    mp = MavProxy(port, tmp_path)
    try:
        yield mp, proc
    finally:
        mp.close()


def test_mavproxy_params_guided_takeoff_and_auto_mission(mavproxy):
    mp, proc = mavproxy
    mp.expect("online system 1", STARTUP_S)
    # "Received N parameters" within the 5 s the issue allows (a guard: the FTP NAK makes MAVProxy
    # fall back to PARAM_REQUEST_LIST at once instead of after ~11 s)
    line = mp.expect("Received", 5.0)
    n = int(line.split("Received")[1].split()[0])
    assert n > 50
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
    for seq in (1, 2, 3):
        mp.expect(f"Reached command #{seq}", 60)
    mp.expect("DISARMED", 30)
    assert "fence breach" not in "\n".join(mp.seen)

    assert proc.close() == 0
    assert [m.param_value for m in read_tlog(proc.log_dir, "PARAM_VALUE") if m.param_id == "TFB_ENABLE"][-1] == 0.0
    reached = [m.seq for m in read_tlog(proc.log_dir, "MISSION_ITEM_REACHED")]
    assert reached == [1, 2, 3]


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
        mp.expect("Received", 20)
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
