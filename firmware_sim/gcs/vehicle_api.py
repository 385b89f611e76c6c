"""What the GCS side asks of the vehicle: the few actions a ground station's messages may take (modes, arming,
depth goals, parameter changes, failsafe inputs), as ArduSub's GCS_MAVLINK_Sub reaches `sub.` for them.

firmware_sim.autopilot.Autopilot implements it; the handlers (firmware_sim.gcs.handlers) know nothing else of it.
"""

from __future__ import annotations

from typing import Protocol

from firmware_sim.vehicle.modes import Mode


class Vehicle(Protocol):
    """The vehicle as its MAVLink handler sees it. Results are MAV_RESULT values; problems are texts, None: none."""

    sysid: int

    def note_time(self, now_s: float) -> None:
        """A message arrived at now_s (s): the vehicle's clock is at least that."""

    def set_mode(self, mode: Mode, reason: str) -> str | None:
        """Enter mode, saying why not as ArduSub does; why not, or None."""

    def arm(self, force: bool) -> int:
        """Arm after the pre-arm checks (force: without them)."""

    def disarm(self, reason: str) -> None:
        """Disarm, saying why."""

    def goal_problem(self, depth_m: float) -> str | None:
        """Why a depth goal (m) could not be flown now, armed or not, or None."""

    def request_goal(self, depth_m: float, source: str) -> int:
        """Fly to a depth goal (m), or refuse it changing nothing (disarmed too)."""

    def param_changed(self, name: str, now_s: float) -> None:
        """A parameter was set at now_s (s): whatever is built from it is rebuilt."""

    def gcs_heartbeat(self, now_s: float) -> None:
        """The ground station's heartbeat was heard (FS_GCS)."""

    def pilot_input(self, now_s: float) -> None:
        """The pilot's MANUAL_CONTROL was heard (FS_PILOT_INPUT)."""
