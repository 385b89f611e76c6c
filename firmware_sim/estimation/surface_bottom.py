"""ArduSub's surface and bottom detector (surface_bottom_detector.cpp, depth-sensor branch), which SURFTRAK
reads: at the surface shallower than SURFACE_DEPTH (5 cm more once there, so it does not chatter); on the
bottom once the thrust has sat at its downward limit with the vehicle stationary for BOTTOM_TRIGGER_S."""

from __future__ import annotations

from dataclasses import dataclass

SURFACE_HYSTERESIS_M = 0.05   # the 5 cm buffer ArduSub adds to SURFACE_DEPTH once at the surface
STATIONARY_MPS = 0.05         # |vertical speed| below this is not moving up or down
BOTTOM_TRIGGER_S = 1.0        # BOTTOM_DETECTOR_TRIGGER_SEC


@dataclass(frozen=True)
class Contact:
    """What the detector found, and since when (s) the thrust has pushed down against a stationary vehicle."""

    at_surface: bool = False
    at_bottom: bool = False
    pushing_since_s: float | None = None


def detect(previous: Contact, time_s: float, depth_m: float, velocity_mps: float, thrust_n: float,
           thrust_max_n: float, surface_depth_m: float) -> Contact:
    """The detector at time_s (s) from the depth (m) and velocity (m/s, + down), the last thrust commanded and
    its downward limit (N, + down), and SURFACE_DEPTH as a depth (m)."""
    surface_m = surface_depth_m + (SURFACE_HYSTERESIS_M if previous.at_surface else 0.0)
    pushing = thrust_n >= thrust_max_n and abs(velocity_mps) < STATIONARY_MPS
    since = (time_s if previous.pushing_since_s is None else previous.pushing_since_s) if pushing else None
    return Contact(depth_m < surface_m, since is not None and time_s - since >= BOTTOM_TRIGGER_S, since)
