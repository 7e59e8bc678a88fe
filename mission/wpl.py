"""QGC WPL 110 mission files: the plain-text format of QGroundControl, Mission Planner and MAVProxy.

Line 1 is `QGC WPL 110`; each further line is one item with 12 whitespace-separated fields:
index, current, frame, command, param1..param4, x (lat), y (lon), z (alt), autocontinue.
Item 0 is the home position by ArduPilot's convention. Lines starting with `#` are comments
(MAVProxy writes them) and blank lines are skipped.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

from pymavlink.dialects.v20 import ardupilotmega as mavlink


def _enum_values(name: str) -> set[int]:
    return {v for v, entry in mavlink.enums[name].items() if not entry.name.endswith("_ENUM_END")}


HEADER = "QGC WPL 110"
_FRAMES = _enum_values("MAV_FRAME")
_COMMANDS = _enum_values("MAV_CMD")


class WplError(ValueError):
    """A malformed mission file; the message names the file and the line."""


@dataclass(frozen=True, slots=True)
class MissionItem:
    seq: int
    frame: int  # MAV_FRAME
    command: int  # MAV_CMD
    params: tuple[float, float, float, float]  # param1..param4 (NaN: the autopilot's default)
    x: float  # latitude in degrees, or north in m for local frames
    y: float  # longitude in degrees, or east in m
    z: float  # altitude in m (up), or down in m for MAV_FRAME_LOCAL_NED
    current: bool = False
    autocontinue: bool = True

    @property
    def command_name(self) -> str:
        return mavlink.enums["MAV_CMD"][self.command].name


def _int_field(text: str, what: str, where: str, allowed: set[int] | None = None) -> int:
    try:
        v = int(text)
    except ValueError:
        raise WplError(f"{where}: {what} {text!r} is not an integer") from None
    if allowed is not None and v not in allowed:
        raise WplError(f"{where}: {what} {v} is not a known value")
    return v


def _float_field(text: str, what: str, where: str, allow_nan: bool) -> float:
    try:
        v = float(text)
    except ValueError:
        raise WplError(f"{where}: {what} {text!r} is not a number") from None
    if math.isinf(v) or (math.isnan(v) and not allow_nan):
        raise WplError(f"{where}: {what} {text!r} is not a finite number")
    return v


def parse(text: str, name: str = "<mission>") -> list[MissionItem]:
    """Items of a QGC WPL 110 text, or WplError naming `name` and the offending line."""
    lines = text.splitlines()
    if not lines or lines[0].strip() != HEADER:
        raise WplError(f"{name}:1: expected header {HEADER!r}, got {lines[0][:40]!r}" if lines else f"{name}: empty file")
    items: list[MissionItem] = []
    for number, line in enumerate(lines[1:], start=2):
        if line.startswith("#") or not line.strip():
            continue
        where = f"{name}:{number}"
        f = line.split()
        if len(f) != 12:
            raise WplError(f"{where}: expected 12 fields, got {len(f)}")
        seq = _int_field(f[0], "index", where)
        if seq != len(items):
            raise WplError(f"{where}: index {seq}, expected {len(items)} (items must be numbered 0, 1, 2, ...)")
        items.append(
            MissionItem(
                seq=seq,
                current=bool(_int_field(f[1], "current flag", where, {0, 1})),
                frame=_int_field(f[2], "frame", where, _FRAMES),
                command=_int_field(f[3], "command", where, _COMMANDS),
                params=tuple(_float_field(f[4 + k], f"param{k + 1}", where, allow_nan=True) for k in range(4)),
                x=_float_field(f[8], "x", where, allow_nan=False),
                y=_float_field(f[9], "y", where, allow_nan=False),
                z=_float_field(f[10], "z", where, allow_nan=False),
                autocontinue=bool(_int_field(f[11], "autocontinue flag", where, {0, 1})),
            )
        )
    if not items:
        raise WplError(f"{name}: no mission items")
    return items


def load(path: str | os.PathLike) -> list[MissionItem]:
    p = Path(path)
    try:
        text = p.read_text()
    except (FileNotFoundError, IsADirectoryError, UnicodeDecodeError) as e:
        raise WplError(f"{p}: cannot read mission file: {e}") from None
    return parse(text, str(p))


def dumps(items: list[MissionItem]) -> str:
    """The file text MAVProxy writes: tab-separated, 8 decimals for coordinates."""
    out = [HEADER]
    for k, it in enumerate(items):
        if it.seq != k:
            raise WplError(f"item {k} has index {it.seq}: items must be numbered 0, 1, 2, ...")
        p = "\t".join(f"{v:.6f}" for v in it.params)
        out.append(
            f"{it.seq}\t{int(it.current)}\t{it.frame}\t{it.command}\t{p}\t"
            f"{it.x:.8f}\t{it.y:.8f}\t{it.z:.6f}\t{int(it.autocontinue)}"
        )
    return "\n".join(out) + "\n"


def save(items: list[MissionItem], path: str | os.PathLike) -> None:
    Path(path).write_text(dumps(items))


def shipped(name: str) -> Path:
    """Path of a mission file shipped in mission/missions/ (e.g. "hover_over_fan")."""
    p = Path(__file__).with_name("missions") / f"{name}.waypoints"
    if not p.is_file():
        raise WplError(f"{name}: no shipped mission mission/missions/{name}.waypoints")
    return p
