"""CIRCLE (mode_circle.cpp): a horizontal circle around the point ahead (circle_nav), which this plant has no axis
for, and on the depth axis set_pos_target_U_from_climb_rate of the pilot's climb rate: neutral throttle holds the
depth, the stick climbs or descends at the pilot's rate. It needs a position (requires_GPS)."""

from __future__ import annotations

from firmware_sim.flight.flight_modes import ModeAltHold
from firmware_sim.vehicle.modes import Mode


class ModeCircle(ModeAltHold):
    """mode_circle.cpp: the pilot's climb rate, as ALT_HOLD flies it. ArduSub's CIRCLE lacks ALT_HOLD's clamps at the surface and the
    bottom and its throttle limit near the surface; here both keep the reference between the surface and
    FS_DEPTH_MAX (the planner's bounds). No ground station depth goals (as POSHOLD)."""

    mode = Mode.CIRCLE
