"""`flightstack sitl`'s command line: the options, checked as they are parsed. Light on purpose
(every subcommand's parser is built for `flightstack --help`): the simulation is imported only
when the command runs (sitl.process)."""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass

from flightstack.cli_args import mavlink_url, positive
from flightstack.commander.geo import GeoOrigin

VEHICLES = ("quad", "seesaw", "single-rotor")
DEFAULT_URLS = ("udpout:127.0.0.1:14550", "udpout:127.0.0.1:14540")
DEFAULT_HOME = "47.397742,8.545594,488.0"  # the PX4/MAVSDK SITL default spot (Zurich), AMSL m
NATNET_DEFAULT = "127.0.0.1:1510"  # Motive's command port on loopback (data port 1511)


@dataclass(frozen=True, slots=True)
class Home:
    """`--home LAT,LON,ALT[,YAW]` as ArduPilot SITL takes it: the NED origin (degrees, AMSL m) and,
    if given, the initial heading (degrees clockwise from north)."""

    origin: GeoOrigin
    yaw_deg: float | None = None


def parse_home(text: str) -> Home:
    parts = text.split(",")
    try:
        values = [float(v) for v in parts]
    except ValueError:
        values = []
    if len(values) not in (3, 4) or not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"{text!r}: expected LAT,LON,ALT[,YAW] (numbers)")
    lat, lon, alt = values[:3]
    if not -90.0 <= lat <= 90.0:
        raise argparse.ArgumentTypeError(f"{text!r}: latitude {lat:g} is outside -90..90 degrees")
    if not -180.0 <= lon <= 180.0:
        raise argparse.ArgumentTypeError(f"{text!r}: longitude {lon:g} is outside -180..180 degrees")
    try:
        origin = GeoOrigin(lat, lon, alt)
    except ValueError as e:
        raise argparse.ArgumentTypeError(f"{text!r}: {e}") from None
    return Home(origin, values[3] % 360.0 if len(values) == 4 else None)


def _speed(text: str) -> float:
    if text.strip().lower() == "inf":
        return float("inf")
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: not a number") from None
    if not v > 0:
        raise argparse.ArgumentTypeError(f"{text!r}: must be > 0")
    return float("inf") if v >= 1e6 else v


def _assignment(text: str) -> tuple[str, str]:
    name, sep, value = text.partition("=")
    if not sep or not name.strip() or not value.strip():
        raise argparse.ArgumentTypeError(f"{text!r}: expected NAME=VALUE")
    return name.strip(), value.strip()


def _natnet_address(text: str) -> tuple[str, int]:
    host, sep, port = text.rpartition(":")
    try:
        if not sep or not host or not 0 <= int(port) < 65535:
            raise ValueError
        return host, int(port)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected ADDR:PORT (e.g. {NATNET_DEFAULT})") from None


def _world_set(text: str) -> tuple[str, object]:
    from sitl.config.loader import parse_assignment  # light: tomllib only

    try:
        return parse_assignment(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def add_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "sitl", help="run the simulated vehicle behind a MAVLink 2 endpoint",
        description="The simulated world and the flight stack, flown from any MAVLink ground station "
                    "(MAVProxy, QGroundControl, MAVSDK, pymavlink) as an ArduPilot copter.",
    )
    p.add_argument("--vehicle", choices=VEHICLES, default="quad",
                   help="quad: the free-flying quadrotor; seesaw: the dual-rotor beam on a pivot; "
                        "single-rotor: one rotor on its load cell (default quad)")
    p.add_argument("--seed", type=int, default=0,
                   help="world seed: the same seed gives the same noise, gusts and sensor errors (default 0)")
    p.add_argument("--home", type=parse_home, default=parse_home(DEFAULT_HOME), metavar="LAT,LON,ALT[,YAW]",
                   help="home and NED origin: degrees, AMSL metres and, optionally, the initial heading in "
                        f"degrees (quad), as ArduPilot SITL's --home; a southern latitude may lead (default {DEFAULT_HOME})")
    p.add_argument("--param", type=_assignment, action="append", default=[], metavar="NAME=VALUE",
                   help="set a parameter before start (repeatable; applied after --params)")
    p.add_argument("--params", metavar="FILE", help="parameter file (NAME = value), applied before --param")
    p.add_argument("--set", type=_world_set, action="append", default=[], metavar="KEY=VALUE", dest="world_set",
                   help="override a world constant by its parameter-file key, e.g. fan.jet.test_speed=6 (repeatable)")
    p.add_argument("--lock-level", action="store_true", help="rigs: hold the beam level (the paper's open-loop thrust test)")
    p.add_argument("--log-dir", default="logs", metavar="DIR", help="where the .tlog and .ulg go (default ./logs)")
    p.add_argument("--no-ulog", action="store_true",
                   help="write only the .tlog to --log-dir, not the .ulg of every loop signal (about 45 %% of a "
                        "frame's CPU: a trial's vehicles leave it out unless `flightstack trial --ulog`)")
    p.add_argument("--duration", type=positive, default=None, metavar="S", help="stop after S simulated seconds (> 0)")
    p.add_argument("--speed", type=_speed, default=1.0, metavar="FACTOR",
                   help="simulated seconds per wall second (1 real time; >= 1e6 or 'inf': as fast as possible)")
    p.add_argument("--signing-key", default=None, metavar="PASSPHRASE",
                   help="MAVLink 2 signing; the key is SHA-256 of the passphrase (as MAVProxy's `signing key`)")
    p.add_argument("--mavlink", type=mavlink_url, action="append", default=None, metavar="URL",
                   help="pymavlink connection string, repeatable (default udpout:127.0.0.1:14550 and :14540)")
    p.add_argument("--natnet", nargs="?", type=_natnet_address, const=_natnet_address(NATNET_DEFAULT), default=None,
                   metavar="ADDR:PORT", help=f"stream the simulated Optitrack as a NatNet 4.1 server, unicast "
                                             f"(default {NATNET_DEFAULT}; port 0: a free one); docs/mocap.md")
    p.add_argument("--mocap", choices=("internal", "natnet"), default="internal",
                   help="natnet: the flight stack gets position only over MAVLink from a mocap bridge "
                        "(implies --natnet; default internal)")
    p.set_defaults(func=_run)


def _run(args) -> int:
    import os

    # pymavlink's mavutil imports its `all` dialect unless told one (~70 ms of a vehicle's start);
    # the vehicle's links speak ardupilotmega (flightstack.mavlink.links), so mavutil is told that
    os.environ.setdefault("MAVLINK_DIALECT", "ardupilotmega")
    from sitl.process import main

    if args.mocap == "natnet" and args.natnet is None:
        args.natnet = _natnet_address(NATNET_DEFAULT)
    return main(args)
