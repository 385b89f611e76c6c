"""MAVLink's altitude frames as depths: the boundary where a ground station's altitude (m, up) becomes a depth
goal (m, positive down) from the water surface, home's altitude.
"""

from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

RELATIVE_FRAMES = frozenset({mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT, mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT})
ABSOLUTE_FRAMES = frozenset({mavlink2.MAV_FRAME_GLOBAL, mavlink2.MAV_FRAME_GLOBAL_INT})


def depth_of_altitude(alt_m: float, frame: int, home_alt_m: float) -> float | None:
    """The depth (m, positive down) of an altitude (m, up) in a MAVLink frame: relative to home (the surface)
    or above mean sea level; None for a frame with no depth here (terrain: no terrain data)."""
    if frame in RELATIVE_FRAMES:
        return -alt_m
    if frame in ABSOLUTE_FRAMES:
        return home_alt_m - alt_m
    return None
