"""A trial's vehicle reached as a ground station reaches it: a `flightstack sitl` process of its
own, on a free loopback port, flown over MAVLink with the ground station of mission.gcs."""

from __future__ import annotations

import subprocess
import sys
import tempfile

import numpy as np

from mission import events
from mission.gcs import MAV, GcsError, GroundStation
from mission.protocols import Protocol
from mission.record import Record, Series

TELEMETRY_INTERVAL_US = 10_000  # the paper's 100 Hz telemetry for what the trial measures
MEASURED = ("ATTITUDE", "LOCAL_POSITION_NED", "POSITION_TARGET_LOCAL_NED", "NAMED_VALUE_FLOAT")
N_ROTORS = {"quad": 4, "seesaw": 2, "single-rotor": 1}
STARTUP_TIMEOUT_S = 120.0  # guard: first start compiles (or loads) the numba cache
STEP_TIMEOUT_S = 300.0  # guard for any one wait on simulated time


class MavlinkVehicle:
    def __init__(self, protocol: Protocol, seed: int, speed: float, tlog_path: str | None = None) -> None:
        vehicle = protocol.vehicle
        self.flight = protocol.flight
        self.n_rotors = N_ROTORS[vehicle]
        self.gs = GroundStation("udpin:127.0.0.1:0", tlog_path)
        port = self.gs.conn.port.getsockname()[1]
        self._stderr = tempfile.TemporaryFile()
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "flightstack", "sitl", "--vehicle", vehicle, "--seed", str(seed),
             "--speed", str(speed), "--mavlink", f"udpout:127.0.0.1:{port}"],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=self._stderr,
        )
        try:
            self.gs.connect(timeout=STARTUP_TIMEOUT_S)
            for name in MEASURED:
                self.gs.command(MAV.MAV_CMD_SET_MESSAGE_INTERVAL, _msg_id(name), TELEMETRY_INTERVAL_US)
        except GcsError as e:
            self.close()
            raise GcsError(f"{e}{self._sitl_error()}") from None

    def _sitl_error(self) -> str:
        if self.proc.poll() is None:
            return ""
        self._stderr.seek(0)
        tail = self._stderr.read().decode(errors="replace").strip().splitlines()[-5:]
        return f" (flightstack sitl exited with {self.proc.returncode}: {' | '.join(tail)})"

    def close(self) -> None:
        self.gs.close()
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._stderr.close()

    def __enter__(self) -> "MavlinkVehicle":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- the script's interface (mission.script.Vehicle) --------------------------------------
    def now_us(self) -> int:
        return self.gs.collector.last_t_us

    def set_param(self, name: str, value: float) -> None:
        self.gs.set_param(name, value)

    def set_mode(self, name: str) -> None:
        self.gs.set_mode(name)

    def arm(self) -> None:
        self.gs.arm()

    def takeoff(self, alt_m: float) -> None:
        self.gs.command(MAV.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, float("nan"), 0, 0, alt_m)

    def _pump(self, predicate, what: str) -> None:
        try:
            self.gs.pump(predicate, STEP_TIMEOUT_S, what)
        except GcsError as e:
            raise GcsError(f"{e}{self._sitl_error()}") from None

    def run_until(self, t_us: int) -> None:
        self._pump(lambda: self.gs.collector.last_t_us >= t_us, f"simulated time {t_us * 1e-6:.2f} s")

    def wait_start(self, k: int) -> int:
        found: list[int] = []

        def announced() -> bool:
            found[:] = events.disturbance_starts(self.gs.collector.texts)
            return len(found) > k

        self._pump(announced, f"the announcement of disturbance {k + 1}")
        return found[k]

    def wait_disarmed(self) -> None:
        self._pump(lambda: not self.gs.armed, "the landing disarm")

    def record(self, mode: str, starts_us: tuple[int, ...]) -> Record:
        t = self.gs.collector.telemetry()
        names = [f"THR{i}" for i in range(self.n_rotors)]
        missing = [n for n in names + ["attitude"] if (t.attitude if n == "attitude" else t.named.get(n)) is None]
        if missing:
            raise GcsError(f"no telemetry for {', '.join(missing)} from the SITL")
        thr = [t.named[n] for n in names]
        t_thr = thr[0].t_us
        for s in thr[1:]:  # all rotors' values go out in the same frame; keep the common stamps
            t_thr = np.intersect1d(t_thr, s.t_us)
        values = np.column_stack([s.values[np.searchsorted(s.t_us, t_thr)] for s in thr])
        return Record(
            mode=mode,
            pitch=Series(t.attitude.t_us, t.attitude.values[:, 1]),
            thrust=Series(t_thr, values),
            position=t.local_position if self.flight else None,
            setpoint=t.target if self.flight else None,
            starts_us=starts_us,
        )


def _msg_id(name: str) -> int:
    return getattr(MAV, f"MAVLINK_MSG_ID_{name}")
