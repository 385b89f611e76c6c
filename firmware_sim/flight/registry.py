"""Which ArduSub modes this vehicle flies, and each vehicle's own mode objects of them."""

from __future__ import annotations

from firmware_sim.flight.flight_modes import (FlightMode, ModeAcro, ModeAltHold, ModeAuto, ModeGuided, ModeManual,
                                              ModeStabilize, ModeSurface)
from firmware_sim.flight.surftrak import ModeSurftrak
from firmware_sim.vehicle.modes import Mode

MODE_CLASSES: dict[Mode, type[FlightMode]] = {
    cls.mode: cls for cls in (ModeManual, ModeStabilize, ModeAcro, ModeAltHold, ModeGuided, ModeAuto, ModeSurface,
                              ModeSurftrak)
}
# The other ArduSub modes (CIRCLE, POSHOLD, MOTOR_DETECT) need sensors this vehicle lacks.
SUPPORTED: frozenset[Mode] = frozenset(MODE_CLASSES)


def flight_modes() -> dict[Mode, FlightMode]:
    """A fresh object of every mode flown, for one vehicle (a mode keeps state of its own)."""
    return {mode: cls() for mode, cls in MODE_CLASSES.items()}
