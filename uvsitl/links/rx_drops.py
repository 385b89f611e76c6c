"""Why received MAVLink frames were dropped: counted by reason, told to ground stations and the operator.

Reasons: framing (no MAVLink start byte, bad header or flags), length (a payload pymavlink cannot unpack;
rare, since the parser finds a frame's end by its length field: a wrong length shows as crc when too short,
as truncated when too long), crc, truncated (a datagram ending mid-frame), unknown_id (a message this
dialect does not define: its CRC cannot be checked, and ArduPilot's parser fails such a frame as a bad
CRC), unsigned and bad_signature (refused by MAVLink 2 signing; a replayed frame has a bad signature: its
timestamp is old), wrong_target (addressed to another system), json (a sample on Zenoh's mavlink/in that is
not a MAVLink message in the mavlink2rest form, or whose values do not fit the message's fields), oversize (a
Zenoh sample larger than any UDP datagram, dropped unread) and garbage (the rest of a datagram after 16 bad
frames in a row, dropped unread: a real sender's datagram is whole frames). A ground station reads the total as
the NAMED_VALUE_FLOAT "RX_DROP" in the streams and the breakdown in a DEBUG STATUSTEXT summary: news of the link,
not of the vehicle, which ArduSub (dropping such frames silently) has no text for.

Unsupported is not bad: a well-formed frame of a defined message the vehicle does not handle (a GIMBAL_*
message, a REQUEST_MESSAGE for one) is ignored silently, as ArduPilot ignores it, and counts nowhere. Nor is a
request the firmware refuses (an unknown parameter, a NaN goal, a mode it has not): that frame was read and
answered (its ack, or its refusal's text), so it is no dropped frame.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

REASONS = ("framing", "length", "crc", "truncated", "unknown_id", "unsigned", "bad_signature",
           "wrong_target", "json", "oversize", "garbage")
_SHORT = {"framing": "pfx", "length": "len", "crc": "crc", "truncated": "trunc", "unknown_id": "id",
          "unsigned": "unsig", "bad_signature": "badsig", "wrong_target": "tgt", "json": "json",
          "oversize": "big", "garbage": "junk"}
WELL_FORMED = frozenset({"unsigned", "bad_signature"})  # right framing and CRC: a real MAVLink sender
STATUSTEXT_LEN = 50
NAMED_VALUE = b"RX_DROP"


def classify(bad: mavlink2.MAVLink_bad_data) -> str:
    """The reason for one frame pymavlink's robust parser gave back as bad data."""
    text = bad.reason
    if "CRC" in text:
        return "crc"
    if "signature" in text:
        data = bad.data
        signed = len(data) > 2 and data[0] == mavlink2.PROTOCOL_MARKER_V2 and data[2] & mavlink2.MAVLINK_IFLAG_SIGNED
        return "bad_signature" if signed else "unsigned"
    if "length" in text or "Bad message of type" in text or "unpack MAVLink payload" in text:
        return "length"
    return "framing"


def statustexts(counts: Counter) -> list[str]:
    """The operator's summary as STATUSTEXT lines of at most 50 characters: the total, then the reasons."""
    total = sum(counts.values())
    head = f"RX: {total} bad frames dropped"
    parts = [f"{_SHORT[r]} {counts[r]}" for r in REASONS if counts[r]]
    lines, line = [head], "RX drops:"
    for part in parts:
        if len(line) + 1 + len(part) > STATUSTEXT_LEN:
            lines.append(line)
            line = "RX drops:"
        line += " " + part
    return lines + [line] if parts else lines


def summary(counts: Mapping[str, int]) -> str:
    """The exit summary's breakdown, e.g. 'crc=12 truncated=3' (or 'none'), from counts by reason (a Counter
    or the summary document's dict of the non-zero ones)."""
    return " ".join(f"{r}={counts[r]}" for r in REASONS if counts.get(r)) or "none"


def named_value(counts: Counter, time_boot_ms: int) -> mavlink2.MAVLink_named_value_float_message:
    """The NAMED_VALUE_FLOAT "RX_DROP": every frame dropped so far, all reasons."""
    return mavlink2.MAVLink_named_value_float_message(time_boot_ms, NAMED_VALUE, float(sum(counts.values())))
