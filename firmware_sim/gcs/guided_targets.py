"""A ground station's GUIDED targets as ArduSub reads them (GCS_MAVLINK_Sub::handle_message, Sub::do_guided), as the
depth goal they give here, or why they give none.

ArduSub flies a target's position in three dimensions: SET_POSITION_TARGET_*'s position is used only when none of
its x, y, z ignore bits is set (with velocity and acceleration ignored; position and velocity both given fly the
position), and a target's latitude and longitude are where it goes. This vehicle flies the depth axis alone, so a
target is a depth goal when it is where the vehicle is: within WPNAV_RADIUS of it horizontally. One farther away
(lat/lon 0,0 is thousands of km off) would send ArduSub travelling, which this plant cannot: it is refused, saying
so, as are velocity targets. What ArduSub ignores silently (no position in the type_mask, a frame without a depth,
bad lat/lon) is refused with a reason here: the rule for bad input (docs/sitl.md).
"""

from __future__ import annotations

import math
from typing import NamedTuple

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from firmware_sim.gcs.frames import depth_of_altitude
from firmware_sim.vehicle.position import distance_m
from firmware_sim.vehicle.state import VehicleState

POS_IGNORE = (mavlink2.POSITION_TARGET_TYPEMASK_X_IGNORE | mavlink2.POSITION_TARGET_TYPEMASK_Y_IGNORE
              | mavlink2.POSITION_TARGET_TYPEMASK_Z_IGNORE)
VEL_IGNORE = (mavlink2.POSITION_TARGET_TYPEMASK_VX_IGNORE | mavlink2.POSITION_TARGET_TYPEMASK_VY_IGNORE
              | mavlink2.POSITION_TARGET_TYPEMASK_VZ_IGNORE)
ACC_IGNORE = (mavlink2.POSITION_TARGET_TYPEMASK_AX_IGNORE | mavlink2.POSITION_TARGET_TYPEMASK_AY_IGNORE
              | mavlink2.POSITION_TARGET_TYPEMASK_AZ_IGNORE)
# the type_mask of a position target ArduSub flies: x, y, z used, velocity, acceleration, yaw and yaw rate ignored
POSITION_MASK = VEL_IGNORE | ACC_IGNORE | mavlink2.POSITION_TARGET_TYPEMASK_YAW_IGNORE \
    | mavlink2.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE
LAT_MAX_E7, LON_MAX_E7 = 900_000_000, 1_800_000_000   # Location::check_latlng
LOCAL_FRAMES = frozenset({mavlink2.MAV_FRAME_LOCAL_NED, mavlink2.MAV_FRAME_LOCAL_OFFSET_NED, mavlink2.MAV_FRAME_BODY_NED,
                          mavlink2.MAV_FRAME_BODY_OFFSET_NED, mavlink2.MAV_FRAME_BODY_FRD})


class Goal(NamedTuple):
    """A target that is a depth goal (m, positive down)."""

    depth_m: float


class Refused(NamedTuple):
    """A target that gives none, and why."""

    reason: str


def type_mask_problem(type_mask: int) -> str | None:
    """Why a SET_POSITION_TARGET_*'s type_mask gives no position to fly, or None (ArduSub's pos/vel/acc_ignore)."""
    pos, vel, acc = not type_mask & POS_IGNORE, not type_mask & VEL_IGNORE, not type_mask & ACC_IGNORE
    if acc or not (pos or vel):
        return "Guided: type_mask gives no position target"
    if not pos:
        return "Guided: velocity targets not flown, only positions"
    return None


def global_goal(lat_e7: int, lon_e7: int, alt_m: float, frame: int, st: VehicleState, radius_m: float) -> Goal | Refused:
    """The depth goal of a target at lat/lon (degE7) and altitude alt_m (m) in a MAVLink frame, for a vehicle at st
    that flies targets within radius_m (m) of it."""
    if not (abs(lat_e7) <= LAT_MAX_E7 and abs(lon_e7) <= LON_MAX_E7):
        return Refused("Guided: invalid lat/lon")
    depth = depth_of_altitude(alt_m, frame, st.home_alt_m)
    if depth is None:
        return Refused(f"Guided: frame {frame} not supported")
    return _near(distance_m(st.lat_e7, st.lon_e7, lat_e7, lon_e7), depth, radius_m)


def local_goal(x_m: float, y_m: float, z_m: float, frame: int, st: VehicleState, radius_m: float) -> Goal | Refused:
    """The depth goal of a SET_POSITION_TARGET_LOCAL_NED position (m, NED) in a local frame: from the EKF origin
    (home, on the surface above the vehicle) in LOCAL_NED, from the vehicle in the offset and body frames."""
    if frame not in LOCAL_FRAMES:
        return Refused(f"Guided: frame {frame} not supported")
    depth = z_m if frame == mavlink2.MAV_FRAME_LOCAL_NED else st.depth_m + z_m
    return _near(math.hypot(x_m, y_m), depth, radius_m)


def _near(away_m: float, depth_m: float, radius_m: float) -> Goal | Refused:
    if not math.isfinite(away_m) or away_m > radius_m:
        return Refused(f"Guided: target {away_m:.0f} m away, only depth flown")
    return Goal(depth_m)
