"""Local NED <-> global (lat, lon, AMSL) about a fixed origin, flat-earth (indoor / small areas).

Error of the equirectangular approximation is below 1 mm per 100 m at these scales.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from flightstack.types import Vec3

EARTH_RADIUS_M = 6_378_137.0  # WGS-84 equatorial radius


@dataclass(frozen=True, slots=True)
class GeoOrigin:
    lat_deg: float
    lon_deg: float
    alt_m: float  # AMSL of NED z = 0

    def __post_init__(self) -> None:
        if not (-90.0 < self.lat_deg < 90.0 and -180.0 <= self.lon_deg <= 180.0 and -1000.0 < self.alt_m < 10000.0):
            raise ValueError(f"home {self.lat_deg},{self.lon_deg},{self.alt_m}: lat in (-90, 90), lon in [-180, 180], alt in m")

    def to_global(self, ned: Vec3) -> tuple[float, float, float]:
        """(lat deg, lon deg, AMSL m) of a NED point."""
        lat = self.lat_deg + math.degrees(ned[0] / EARTH_RADIUS_M)
        lon = self.lon_deg + math.degrees(ned[1] / (EARTH_RADIUS_M * math.cos(math.radians(self.lat_deg))))
        return lat, lon, self.alt_m - ned[2]

    def to_ned_xy(self, lat_deg: float, lon_deg: float) -> tuple[float, float]:
        north = math.radians(lat_deg - self.lat_deg) * EARTH_RADIUS_M
        east = math.radians(lon_deg - self.lon_deg) * EARTH_RADIUS_M * math.cos(math.radians(self.lat_deg))
        return north, east
