"""The MAVLink mission protocol over a Connection, as ArduSub speaks it: upload (MISSION_COUNT, then each item
the vehicle requests), download, clear, and start (MISSION_START, then the heartbeat in AUTO).

ArduPilot's item 0 is home, which the vehicle never flies: with home=True (the default) upload prepends it
and download drops it, so a mission's items start at seq 1.
"""

from __future__ import annotations

from collections.abc import Sequence

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from gcs_tools.client.mission_item import HOME_ITEM, MissionItem
from gcs_tools.client.protocol.ardusub import ARDUSUB_MODES, enum_name
from gcs_tools.client.protocol.commands import command_long
from gcs_tools.client.protocol.connection import Connection
from gcs_tools.client.protocol.errors import MissionRefused

MISSION = mavlink2.MAV_MISSION_TYPE_MISSION


def _refused(connection: Connection, what: str, ack, start: int) -> MissionRefused:
    """The MissionRefused of a MISSION_ACK: its result and what the vehicle said since statustexts[start]."""
    result = enum_name("MAV_MISSION_RESULT", ack.type, "MAV_MISSION_")
    reason = "; ".join(r for r in (result, connection.reason_since(start)) if r)
    return MissionRefused(f"{what} refused", reason)


def upload_mission(connection: Connection, items: Sequence[MissionItem], timeout_s: float = 5.0,
                   home: bool = True) -> None:
    """Upload a mission (MISSION_COUNT, then each item the vehicle requests, until MISSION_ACK). An
    INVALID_SEQUENCE ack on the way is not a refusal: the vehicle re-requests an item it waited for, so an item
    can reach it twice, and it answers the late copy so; it goes on asking for the next (as Mission Planner,
    ArduPilot's own protocol, treats it)."""
    sequence = [HOME_ITEM, *items] if home else list(items)
    start = len(connection.statustexts)
    connection.send_to_vehicle("mission_count_send", len(sequence), MISSION)
    while True:
        msg = connection.wait_for(("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"), timeout_s,
                                  what="the vehicle's next MISSION_REQUEST or MISSION_ACK")
        if msg.get_type() == "MISSION_ACK":
            if msg.type == mavlink2.MAV_MISSION_INVALID_SEQUENCE:
                continue  # an item sent twice (its request repeated while ours was on the way): it moved on
            if msg.type != mavlink2.MAV_MISSION_ACCEPTED:
                raise _refused(connection, "mission upload", msg, start)
            return
        if not 0 <= msg.seq < len(sequence):
            raise MissionRefused("mission upload", f"vehicle asked for item {msg.seq} of {len(sequence)}")
        item = sequence[msg.seq]
        connection.send_to_vehicle("mission_item_int_send", msg.seq, item.frame, item.command, 0, 1, item.param1,
                                   item.param2, item.param3, item.param4, item.x, item.y, item.z, MISSION)


def download_mission(connection: Connection, timeout_s: float = 5.0, home: bool = True) -> list[MissionItem]:
    """Download the stored mission (MISSION_REQUEST_LIST, one MISSION_REQUEST_INT per item, MISSION_ACK)."""
    connection.send_to_vehicle("mission_request_list_send", MISSION)
    count = connection.wait_for("MISSION_COUNT", timeout_s).count
    items = []
    for seq in range(count):
        connection.send_to_vehicle("mission_request_int_send", seq, MISSION)
        msg = connection.wait_for("MISSION_ITEM_INT", timeout_s, lambda m: m.seq == seq, what=f"mission item {seq}")
        items.append(MissionItem(msg.command, msg.frame, msg.param1, msg.param2, msg.param3, msg.param4,
                                 msg.x, msg.y, msg.z))
    connection.send_to_vehicle("mission_ack_send", mavlink2.MAV_MISSION_ACCEPTED, MISSION)
    return items[1:] if home and items else items


def clear_mission(connection: Connection, timeout_s: float = 5.0) -> None:
    """Delete the stored mission (MISSION_CLEAR_ALL) and wait for its MISSION_ACK."""
    start = len(connection.statustexts)
    connection.send_to_vehicle("mission_clear_all_send", MISSION)
    ack = connection.wait_for("MISSION_ACK", timeout_s, what="the MISSION_ACK of MISSION_CLEAR_ALL")
    if ack.type != mavlink2.MAV_MISSION_ACCEPTED:
        raise _refused(connection, "mission clear", ack, start)


def start_mission(connection: Connection, timeout_s: float = 10.0) -> None:
    """Run the uploaded mission from its start (MAV_CMD_MISSION_START; the vehicle must be armed)."""
    command_long(connection, mavlink2.MAV_CMD_MISSION_START, 0, 0)
    connection.wait_heartbeat_until(lambda m: m.custom_mode == ARDUSUB_MODES["AUTO"], timeout_s, "mode AUTO")
