"""A mission item as the ground station sends and receives it (MISSION_ITEM_INT), and the frames it uses.

The vehicle side (firmware_sim.gcs.mission) keeps its own stored item; tests/gcs/test_standalone.py checks the two
carry the same fields, so a mission the ground station writes is one the simulated ArduSub reads.
"""

from __future__ import annotations

from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mavlink2


@dataclass(frozen=True)
class MissionItem:
    """One command in MISSION_ITEM_INT terms (x, y in degE7; z in m, positive up, so depth is -z)."""

    command: int
    frame: int = 0
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x: int = 0
    y: int = 0
    z: float = 0.0


# Items go in frame GLOBAL_RELATIVE_ALT (3) even in MISSION_ITEM_INT, as QGroundControl and MAVProxy send
# them: ArduPilot's AP_Mission refuses the *_INT frame numbers in mission items (UNSUPPORTED_FRAME).
MISSION_FRAME = mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT
HOME_ITEM = MissionItem(mavlink2.MAV_CMD_NAV_WAYPOINT, frame=mavlink2.MAV_FRAME_GLOBAL)
