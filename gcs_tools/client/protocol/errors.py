"""The errors a Vehicle raises when the vehicle does not do what was asked, each carrying what it said."""

from __future__ import annotations

from gcs_tools.errors import GcsError


class VehicleError(GcsError):
    """The vehicle did not do what was asked; ``reason`` is what it said (ack result, STATUSTEXT)."""

    def __init__(self, message: str, reason: str = ""):
        super().__init__(f"{message}: {reason}" if reason else message)
        self.reason = reason


class VehicleTimeout(VehicleError):
    """A wait ran out of time while the link was alive."""


class LinkLost(VehicleError):
    """Nothing heard from the vehicle for longer than the link timeout."""


class CommandRefused(VehicleError):
    """A COMMAND_ACK other than ACCEPTED; ``result`` is its MAV_RESULT name."""

    def __init__(self, message: str, result: str, reason: str = ""):
        super().__init__(message, "; ".join(r for r in (result, reason) if r))
        self.result = result


class MissionRefused(VehicleError):
    """A MISSION_ACK other than ACCEPTED, or a mission transfer that stalled."""


class ParamError(VehicleError):
    """An unknown parameter, or a PARAM_SET the vehicle did not take."""
