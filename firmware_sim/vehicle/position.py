"""Where the vehicle is and what knows it: home and the horizontal position source (ArduSub's GPS).

The plant is the depth axis alone, so the vehicle stays where it starts: at home, heading home's yaw. With a
position source (a GPS, as ArduPilot's SITL simulates one; under water a USBL such as a Water Linked UGPS that
feeds ArduSub's GPS input) the estimator knows that position from boot and home is set there, on the water
surface; without one it knows only its depth, as a BlueROV2 under water (no home, lat/lon 0, and ArduSub's
GUIDED, AUTO, CIRCLE and POSHOLD refused: Sub::position_ok). Depth is always from the water surface, home's
altitude (m above mean sea level).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from firmware_sim.vehicle.state import VehicleState

# ArduPilot's ArduSub autotest home (Tools/autotest: RATBEACH in locations.txt, off Redondo Beach, California)
DEFAULT_HOME = (33.810313, -118.393867, 0.0, 185.0)
# What the simulated receiver reports with its fix, as ArduPilot SITL's simulated u-blox does (measured on
# ArduSub 4.7's SITL): an RTK-fixed position (it is exact: GPS_RAW_INT's fix_type), 10 satellites, HDOP 1.21,
# VDOP 2.0, 0.3 m accuracy
GPS_SATELLITES = 10
GPS_EPH, GPS_EPV = 121, 200       # HDOP and VDOP times 100
GPS_ACCURACY_MM = 300
EARTH_RADIUS_M = 6378100.0        # ArduPilot's RADIUS_OF_EARTH (Location::get_distance)


@dataclass(frozen=True)
class Home:
    """Home: latitude and longitude (deg), the water surface's altitude (m above mean sea level), the
    vehicle's heading there (deg, 0 north, clockwise); ArduPilot SITL's --home LAT,LON,ALT,YAW."""

    lat_deg: float = DEFAULT_HOME[0]
    lon_deg: float = DEFAULT_HOME[1]
    alt_m: float = DEFAULT_HOME[2]
    yaw_deg: float = DEFAULT_HOME[3]

    @property
    def lat_e7(self) -> int:
        return round(self.lat_deg * 1e7)

    @property
    def lon_e7(self) -> int:
        return round(self.lon_deg * 1e7)


@dataclass(frozen=True)
class PositionConfig:
    """The vehicle's home and whether it has a horizontal position source (gps)."""

    gps: bool = True
    home: Home = Home()


def place(st: VehicleState, position: PositionConfig) -> None:
    """The vehicle at home, heading home's yaw; its lat/lon known with a position source (else 0: unknown)."""
    home = position.home
    st.has_position, st.home_alt_m = position.gps, home.alt_m
    st.yaw_rad = math.remainder(math.radians(home.yaw_deg), 2.0 * math.pi)
    st.lat_e7, st.lon_e7 = (home.lat_e7, home.lon_e7) if position.gps else (0, 0)


def distance_m(lat1_e7: int, lon1_e7: int, lat2_e7: int, lon2_e7: int) -> float:
    """The horizontal distance (m) between two points (degE7), flat-earth as ArduPilot's Location::get_distance."""
    dlat = (lat2_e7 - lat1_e7) * 1e-7
    dlon = (lon2_e7 - lon1_e7) * 1e-7 * math.cos(math.radians((lat1_e7 + lat2_e7) * 0.5e-7))
    return math.radians(math.hypot(dlat, dlon)) * EARTH_RADIUS_M
