"""pymavlink, speaking MAVLink 2 (MISSION_ITEM_INT's mission_type, 16-character parameter names).

pymavlink picks its wire version from the MAVLINK20 environment variable when mavutil is first
imported, so it is set here, before that import; every ground-station module imports mavutil
from here. (The vehicle side does the same in flightstack.mavlink.links.)
"""

import os

os.environ["MAVLINK20"] = "1"

from pymavlink import mavutil  # noqa: E402  (after MAVLINK20, which pymavlink reads)

__all__ = ["mavutil"]
