"""The vehicle a trial script flies (mission.script.Vehicle) over MAVLink, as a ground station sees
it: a `flightstack sitl` process on loopback UDP (`over_mavlink`), spoken to by the ground station
of mission.gcs; the record is built from the telemetry the vehicle sent. The in-process way
(`--direct`) is mission.direct_vehicle.
"""

from __future__ import annotations

import socket
import subprocess
import tempfile
from pathlib import Path
from typing import Callable, Mapping

import numpy as np

from mission import child, events, script
from mission.gcs import MAV, GcsError, GroundStation
from mission.protocols import Protocol
from mission.record import Record, Series
from mission.settings import Settings

# Telemetry the trial measures from, in simulated microseconds between messages. Pitch and
# position at the paper's 100 Hz; the rotor thrusts (NAMED_VALUE_FLOAT THR<i>, with TGT<i> and
# MOT<i> in the same stream) at 25 Hz, which is ample for a load-cell thrust that went through the
# 2 Hz Butterworth filter, and keeps the message rate one ground-station core can parse (~30 us a
# message) above 10x real time while sharing the cores with two SITLs.
INTERVALS_US = {"ATTITUDE": 10_000, "NAMED_VALUE_FLOAT": 40_000}
FLIGHT_INTERVALS_US = {"LOCAL_POSITION_NED": 10_000}
# Off: what the trial does not read, as a ground station sets ArduPilot's stream rates for what it
# shows. Most of these come at 10 Hz from the REQUEST_DATA_STREAM ALL of connecting and are not hot
# messages, so pymavlink packs and parses them in Python: they were a third of the station's work.
# The heartbeat (mode, armed) and POSITION_TARGET_LOCAL_NED (the set-point, 10 Hz) stay on; every
# other client keeps the vehicle's default streams.
UNUSED = ("ATTITUDE_QUATERNION", "GLOBAL_POSITION_INT", "VFR_HUD", "SYS_STATUS", "BATTERY_STATUS", "EXTENDED_SYS_STATE",
          "MISSION_CURRENT", "GPS_RAW_INT", "EKF_STATUS_REPORT", "FENCE_STATUS", "SERVO_OUTPUT_RAW", "RC_CHANNELS",
          "HOME_POSITION")
# Of the per-rotor NAMED_VALUE_FLOAT sets only the measured thrusts THR<i> (flightstack's
# TEL_ROTOR_SET bit 0): TGT<i> and MOT<i> were two of the five telemetry messages a frame
TRIAL_PARAMS = {"TEL_ROTOR_SET": 1}
RECV_BUFFER_BYTES = 4 << 20  # the kernel caps it at net.core.rmem_max
# Flow control (the SITL's SIM_ACK_LEAD): the vehicle runs at most ACK_LEAD_S of simulated time
# ahead of the time stamp the station last echoed, which it echoes every ACK_EVERY_US of telemetry
# read. Chosen: 5 s is 0.1 s of the station's stalls at SITL_SPEED before the vehicle waits, and
# ~95 kB of the kernel's receive queue (measured, /proc/net/udp: docs/architecture.md) of the
# 8 MB it may hold; an echo every 0.5 s is ~100 small messages a wall second at 50x.
ACK_LEAD_S = 5.0
ACK_EVERY_US = 500_000
# the vehicle designs its failed-rotor LQR tables at start (28 small Riccati solves): OpenBLAS's
# thread pool made them ~1.3 s of CPU and up to 2.4 s wall on a shared 2-core machine, one thread
# 0.6 s (the same bits: 6 x 6 matrices are below OpenBLAS's threading sizes); a user's own setting wins
CHILD_ENV = {"OPENBLAS_NUM_THREADS": "1"}
STARTUP_TIMEOUT_S = 120.0  # guard: the first start compiles (or loads) the numba cache
STEP_TIMEOUT_S = 300.0  # guard for any one wait on simulated time


def stream_intervals(protocol: Protocol) -> dict[str, int]:
    """The SET_MESSAGE_INTERVAL (us, -1 off) a trial sends on connecting, after REQUEST_DATA_STREAM ALL."""
    return {**INTERVALS_US, **(FLIGHT_INTERVALS_US if protocol.flight else {}), **dict.fromkeys(UNUSED, -1)}


class TrialVehicle:
    def __init__(self, gs: GroundStation, protocol: Protocol, diagnose: Callable[[], str] = lambda: "",
                 release: Callable[[], None] = lambda: None) -> None:
        self.gs = gs
        self.flight = protocol.flight
        self._diagnose = diagnose  # why the vehicle went away, for error messages
        self._release = release
        try:
            gs.connect(timeout=STARTUP_TIMEOUT_S)
            for name, interval in stream_intervals(protocol).items():
                gs.command(MAV.MAV_CMD_SET_MESSAGE_INTERVAL, getattr(MAV, f"MAVLINK_MSG_ID_{name}"), interval)
            for name, value in TRIAL_PARAMS.items():
                gs.set_param(name, value)
            if protocol.fan_placement is not None:
                from sitl.environment import FAN_PLACEMENTS

                gs.set_param("SIM_FAN_POS", FAN_PLACEMENTS.index(protocol.fan_placement))
        except GcsError as e:
            self.close()
            raise GcsError(f"{e}{diagnose()}") from None

    def close(self) -> None:
        self.gs.close()
        self._release()

    def __enter__(self) -> "TrialVehicle":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- mission.script.Vehicle ------------------------------------------------------------------
    def _guard(self, action: Callable, *args):
        try:
            return action(*args)
        except GcsError as e:
            raise GcsError(f"{e}{self._diagnose()}") from None

    def set_param(self, name: str, value: float) -> None:
        self._guard(self.gs.set_param, name, value)

    def set_mode(self, name: str) -> None:
        self._guard(self.gs.set_mode, name)

    def arm(self) -> None:
        self._guard(self.gs.arm)

    def takeoff(self, alt_m: float) -> None:
        self._guard(self.gs.command, MAV.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, float("nan"), 0, 0, alt_m)

    def _pump(self, predicate, what: str) -> None:
        self._guard(self.gs.pump, predicate, STEP_TIMEOUT_S, what)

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
        names = sorted((n for n in t.named if n[:3] == "THR" and n[3:].isdigit()), key=lambda n: int(n[3:]))
        if not names or t.attitude is None:
            raise GcsError("no ATTITUDE or per-rotor THR<i> telemetry from the vehicle")
        thr = [t.named[n] for n in names]
        stamps = thr[0].t_us
        for s in thr[1:]:  # every rotor's value goes out in the same frame; keep the common stamps
            stamps = np.intersect1d(stamps, s.t_us)
        values = np.column_stack([s.values[np.searchsorted(s.t_us, stamps)] for s in thr])
        return Record(
            mode=mode,
            pitch=Series(t.attitude.t_us, t.attitude.values[:, 1]),
            thrust=Series(stamps, values),
            position=t.local_position if self.flight else None,
            setpoint=t.target if self.flight else None,
            starts_us=starts_us,
            texts=tuple(self.gs.collector.texts),
        )


def over_mavlink(protocol: Protocol, seed: int, speed: float, log_dir: str, world: Settings = Settings(),
                 mocap: str = "internal", ulog: bool = False, first: Mapping[str, float] | None = None) -> TrialVehicle:
    """A `flightstack sitl` process of the trial's vehicle, sending to a free loopback port; the
    vehicle's own logs go to `log_dir`: its .tlog of every message and, with `ulog`, its .ulg of
    every loop signal (left out by default: writing it was ~45 % of the vehicle's frame). The
    world's overrides go on its command line (`--set`), a locked rig as `--lock-level`.
    mocap "natnet": its position comes only through its NatNet server and a `flightstack mocap-bridge`.
    Also on its command line: the script's first hold (the vehicle holds at ARM_AT_US however late
    the station's own SIM_HOLD_AT comes), the flow control, and `first`, parameters in effect from
    its first frame as they are in an in-process vehicle (the mode's: the script's own set of them
    over the link lands wherever the vehicle's clock is by then, before the first hold or at it,
    and a classic vehicle that left the thrust loop at its arming instant flew another flight than
    one that left it disarmed); the station fails any wait once a message is missing from the
    vehicle's sequence."""
    gs = GroundStation.open("udpin:127.0.0.1:0", lossless=True, ack_us=ACK_EVERY_US)
    # 100 Hz telemetry from a SITL many times faster than real time comes in bursts that overflow
    # the default socket buffer (~200 kB, a few hundred datagrams): dropped acks cost a resend
    gs.conn.port.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RECV_BUFFER_BYTES)
    port = gs.conn.port.getsockname()[1]
    stderr = tempfile.TemporaryFile()
    chain = _mocap_chain() if mocap == "natnet" else None
    cmd, env = child.flightstack(*vehicle_args(protocol, seed, speed, port, log_dir, world, ulog, first),
                                 *(chain[0] if chain else ()))
    proc = subprocess.Popen(cmd, env={**CHILD_ENV, **env}, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=stderr)
    # a vehicle that crashed or was stopped ends the station's wait at once, not after STEP_TIMEOUT_S
    gs.alive = lambda: proc.poll() is None
    bridge = None
    if chain:  # its once-a-second report (rate, latency, drops) beside the vehicle's logs
        Path(log_dir).mkdir(parents=True, exist_ok=True)
        with open(Path(log_dir) / "mocap-bridge.log", "w") as out:
            cmd, env = child.flightstack("mocap-bridge", *chain[1])
            bridge = subprocess.Popen(cmd, env=env, stdin=subprocess.DEVNULL, stdout=out, stderr=stderr)

    def diagnose() -> str:
        if proc.poll() is None:
            return ""
        stderr.seek(0)
        tail = stderr.read().decode(errors="replace").strip().splitlines()[-5:]
        return f" (flightstack sitl exited with {proc.returncode}: {' | '.join(tail)})"

    def release() -> None:
        child.stop(proc)
        if bridge:
            child.stop(bridge)
        stderr.close()

    return TrialVehicle(gs, protocol, diagnose, release)


def vehicle_args(protocol: Protocol, seed: int, speed: float, port: int, log_dir: str, world: Settings,
                 ulog: bool, first: Mapping[str, float] | None = None) -> list[str]:
    """`flightstack sitl`'s arguments for a trial's vehicle sending to the station's loopback `port`;
    `first`: parameters in effect from its first frame."""
    sets = {script.HOLD: script.ARM_AT_US * 1e-6, "SIM_ACK_LEAD": ACK_LEAD_S, **(first or {})}
    return ["sitl", "--vehicle", protocol.vehicle, "--seed", str(seed), "--speed", str(speed),
            "--mavlink", f"udpout:127.0.0.1:{port}", "--log-dir", log_dir, *([] if ulog else ["--no-ulog"]),
            *(a for name, value in sets.items() for a in ("--param", f"{name}={value:g}")),
            *world.cli(), *(["--lock-level"] if protocol.lock_level else [])]


def _mocap_chain() -> tuple[list[str], list[str]]:
    """The SITL's and the bridge's arguments for a NatNet server on free loopback ports."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s, socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as b:
        s.bind(("127.0.0.1", 0))
        b.bind(("127.0.0.1", 0))
        natnet, link = s.getsockname()[1], b.getsockname()[1]
    return (["--mocap", "natnet", "--natnet", f"127.0.0.1:{natnet}", "--mavlink", f"udpout:127.0.0.1:{link}"],
            ["--natnet", f"127.0.0.1:{natnet}", "--rigid-body", "1", "--mavlink", f"udpin:127.0.0.1:{link}"])

