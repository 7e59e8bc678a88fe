"""ArduCopter flight-mode numbers (the identity MAVProxy, QGroundControl and MAVSDK handle fully)."""

from __future__ import annotations

from enum import IntEnum


class Mode(IntEnum):
    STABILIZE = 0
    ALT_HOLD = 2
    AUTO = 3
    GUIDED = 4
    LOITER = 5
    RTL = 6
    LAND = 9
    POSHOLD = 16
    BRAKE = 17


# As ArduCopter: AUTO, RTL and LAND cannot be armed in (MAVSDK switches to BRAKE first).
ARMABLE = frozenset({Mode.STABILIZE, Mode.ALT_HOLD, Mode.GUIDED, Mode.LOITER, Mode.POSHOLD, Mode.BRAKE})

# Modes that hold or fly a position from motion capture; the rigs have no position to hold.
POSITION_MODES = frozenset(set(Mode) - {Mode.STABILIZE})

RIG_VEHICLES = frozenset({"seesaw", "single-rotor"})


def mode_from_number(number: float) -> Mode | None:
    """The mode for a custom-mode number from the wire, or None if it is not one of ours."""
    try:
        as_int = int(number)
    except (TypeError, ValueError, OverflowError):
        return None
    if as_int != number:
        return None
    try:
        return Mode(as_int)
    except ValueError:
        return None


def modes_for(vehicle: str) -> frozenset[Mode]:
    """The modes a vehicle can fly: the rigs only STABILIZE (level the beam)."""
    return frozenset({Mode.STABILIZE}) if vehicle in RIG_VEHICLES else frozenset(Mode)
