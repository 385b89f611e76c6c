"""POSHOLD (mode_poshold.cpp, ModePoshold : ModeAlthold): the depth axis exactly as ALT_HOLD's control_depth (the
pilot's throttle asks a climb rate, neutral holds the depth), the horizontal position held by a controller this
plant has no axis for; it needs a position (requires_GPS)."""

from __future__ import annotations

from firmware_sim.flight.flight_modes import ModeAltHold
from firmware_sim.vehicle.modes import Mode


class ModePoshold(ModeAltHold):
    """mode_poshold.cpp: ALT_HOLD's depth axis; a ground station's depth goals are not taken (ArduSub takes them in
    GUIDED, AUTO and ALT_HOLD only)."""

    mode = Mode.POSHOLD
