"""Inputs a hostile or careless user sends, shared by the decoder fuzz tests and the tests on the real process:
numbers with more digits than a double holds, a lone surrogate, YAML alias bombs, MAVLink garbage."""

from __future__ import annotations

import json

from pymavlink.dialects.v20 import ardupilotmega as M

from gcs_tools.client import mavlink_json

HUGE = int("1" + "0" * 399)        # 400 digits: JSON and YAML take it, a double cannot hold it
LONGER_THAN_PYTHON = "1" * 5000    # more digits than int() converts by default
LONE_SURROGATE = "\ud800"          # a JSON string may spell it (\ud800); it has no UTF-8 encoding
RAW_GARBAGE = b"\xfe\x00"          # a MAVLink 1 start and a zero length, repeated: a bad CRC every 2 bytes
PARAM_REQUEST = M.MAVLink_param_request_read_message(1, 1, b"SMC_LAMBDA", -1)  # its param_id: char[16]
REQUEST_VERSION = M.MAVLink_command_long_message(1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0,  # its param1: a float
                                                 M.MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0, 0, 0, 0, 0, 0)


def billion_laughs(levels: int = 8, fan: int = 10) -> str:
    """A YAML flow list of `levels` anchored lists, each holding `fan` aliases of the one before: a few
    hundred bytes that expand to fan ** levels items."""
    lists = ["&l0 [" + ", ".join(["lol"] * fan) + "]"]
    lists += [f"&l{i} [" + ", ".join([f"*l{i - 1}"] * fan) + "]" for i in range(1, levels)]
    return "[" + ", ".join(lists) + "]"


def json_sample(msg: M.MAVLink_message, **fields: object) -> bytes:
    """msg as the mavlink2rest JSON a ground station sends on mavlink/in (sysid 255), with fields replaced
    by any JSON values (a 400-digit integer, a lone surrogate: json.dumps writes both)."""
    doc = json.loads(mavlink_json.encode(msg, 255, 190, 0))
    doc["message"].update(fields)
    return json.dumps(doc).encode()
