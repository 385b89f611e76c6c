"""Which ArduSub modes this vehicle flies, and each vehicle's own mode objects of them."""

from __future__ import annotations

from firmware_sim.flight.circle import ModeCircle
from firmware_sim.flight.flight_modes import (FlightMode, ModeAcro, ModeAltHold, ModeAuto, ModeGuided, ModeManual,
                                              ModeStabilize, ModeSurface)
from firmware_sim.flight.motor_detect import ModeMotorDetect
from firmware_sim.flight.poshold import ModePoshold
from firmware_sim.flight.surftrak import ModeSurftrak
from firmware_sim.vehicle.modes import Mode

MODE_CLASSES: dict[Mode, type[FlightMode]] = {
    cls.mode: cls for cls in (ModeManual, ModeStabilize, ModeAcro, ModeAltHold, ModeGuided, ModeAuto, ModeCircle,
                              ModeSurface, ModePoshold, ModeMotorDetect, ModeSurftrak)
}


def flight_modes() -> dict[Mode, FlightMode]:
    """A fresh object of every mode flown (every ArduSub mode), for one vehicle (a mode keeps state of its own)."""
    return {mode: cls() for mode, cls in MODE_CLASSES.items()}
