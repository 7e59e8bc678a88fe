"""Mission execution: walks the stored items and says which leg to fly; the commander flies it.

Events it emits (drained by the commander): ("reached", seq) when a navigation item is done (after
its hold time, as ArduCopter reports it), ("speed", m/s) and ("param", index, value) for DO items,
("complete", last_seq) at the end.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

from pymavlink.dialects.v20 import ardupilotmega as mav

from flightstack.commander.geo import GeoOrigin
from flightstack.commander.mission import MissionItem, hold_time_s, item_target
from flightstack.commander.trajectory import distance
from flightstack.types import Vec3


@dataclass(frozen=True, slots=True)
class Leg:
    kind: str  # "fly" (go to target and hold), "land" (descend at target's x, y), "rtl"
    target: Vec3


class MissionExecutor:
    def __init__(self, items: Sequence[MissionItem], origin: GeoOrigin, home: Vec3) -> None:
        self._items = list(items)
        self._origin = origin
        self._home = home
        self.current = 0
        self.leg: Leg | None = None
        self.finished = False
        self._arrived_us: int | None = None
        self.events: list[tuple] = []

    def start(self, seq: int, position: Vec3) -> None:
        self.finished = False
        self._begin(max(1, seq), position)

    def update(self, t_us: int, position: Vec3, landed: bool, radius: float) -> Leg | None:
        """Advance on arrival, hold and landing; returns the leg to fly now (None when finished)."""
        if self.finished or self.leg is None:
            return None
        item = self._items[self.current]
        if self.leg.kind in ("land", "rtl"):
            if landed:
                self._reach_and_advance(item, position)
            return self.leg
        arrived = (
            abs(position[2] - self.leg.target[2]) < radius
            if item.command == mav.MAV_CMD_NAV_TAKEOFF
            else distance(position, self.leg.target) < radius
        )
        if arrived and self._arrived_us is None:
            self._arrived_us = t_us
        hold_us = int(hold_time_s(item) * 1e6) if item.command != mav.MAV_CMD_NAV_TAKEOFF else 0
        if self._arrived_us is not None and t_us - self._arrived_us >= hold_us:
            self._reach_and_advance(item, position)
        return self.leg

    def _reach_and_advance(self, item: MissionItem, position: Vec3) -> None:
        self.events.append(("reached", item.seq))
        self._begin(self.current + 1, position)

    def _begin(self, index: int, position: Vec3) -> None:
        """Run DO items at once, stop at the next navigation item (or finish)."""
        self._arrived_us = None
        while index < len(self._items):
            item = self._items[index]
            self.current = index
            if item.command == mav.MAV_CMD_DO_CHANGE_SPEED:
                self.events.append(("speed", item.param2))
            elif item.command == mav.MAV_CMD_DO_SET_PARAMETER:
                self.events.append(("param", int(item.param1), item.param2))
            else:
                self.leg = self._leg_for(item, position)
                return
            index += 1
        self.finished = True
        self.leg = None
        self.events.append(("complete", self.current))

    def _leg_for(self, item: MissionItem, position: Vec3) -> Leg:
        if item.command == mav.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            return Leg("rtl", self._home)
        if item.command == mav.MAV_CMD_NAV_DELAY:  # wait at the last target (MAVSDK's loiter time)
            return Leg("fly", self.leg.target if self.leg is not None else position)
        target = item_target(item, self._origin, self._home, position)
        if item.command == mav.MAV_CMD_NAV_TAKEOFF:
            return Leg("fly", (position[0], position[1], target[2]))
        if item.command == mav.MAV_CMD_NAV_LAND:
            return Leg("land", (target[0], target[1], self._home[2]))
        return Leg("fly", target)
