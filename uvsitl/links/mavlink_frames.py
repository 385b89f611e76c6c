"""MAVLink frames in and out of a link, UDP's or Zenoh's: one robust parser per link that drops (and counts by
reason) whatever is not a well-formed frame, and the encoder's frames numbered in sequence."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from uvsitl.links.rx_drops import WELL_FORMED, classify
from uvsitl.links.signing import SignatureFirstParser

# bad frames in a row after which the rest of a datagram is dropped unread (counted once as garbage): a real
# sender's datagram is whole frames, and parsing a 64 kB datagram of junk frame by frame costs ~0.2 s of CPU
BAD_RUN_LIMIT = 16


@dataclass
class Received:
    """A decoded frame: the message, the link it came on, and its raw bytes (for the tlog)."""

    msg: mavlink2.MAVLink_message
    link: int
    raw: bytes


def new_parser(signing: mavlink2.MAVLinkSigning | None) -> mavlink2.MAVLink:
    """A robust parser of one link, checking signatures with the vehicle's one signing state (if any)."""
    parser = SignatureFirstParser(None)
    parser.robust_parsing = True
    if signing is not None:
        parser.signing = signing
    return parser


def _reset_parser(parser: mavlink2.MAVLink) -> None:
    """Drop a datagram's unparsed tail: UDP frames never span datagrams, so a tail is a truncated frame."""
    parser.buf = bytearray()
    parser.buf_index = 0
    parser.expected_length = mavlink2.HEADER_LEN_V1 + 2


def decode_datagram(parser: mavlink2.MAVLink, link_id: int, data: bytes, out: list[Received],
                    dropped: Counter[str]) -> bool:
    """Decode one datagram (or one Zenoh sample) of a link into out, counting what is dropped by reason; True
    when it held a well-formed frame (one with a right CRC, even if refused for its signature). A tail that is
    not a whole frame is dropped: frames never span datagrams. Never raises on bad input."""
    well_formed = False
    try:
        msgs = _frames(parser, data, dropped)
    except Exception:  # noqa: BLE001 - pymavlink raises assorted errors on hostile frames
        msgs = [mavlink2.MAVLink_bad_data(data, "undecodable")]
    for msg in msgs:
        if isinstance(msg, mavlink2.MAVLink_bad_data):
            reason = classify(msg)
            dropped[reason] += 1
            well_formed = well_formed or reason in WELL_FORMED
        elif isinstance(msg, mavlink2.MAVLink_unknown):  # pymavlink cannot check its CRC: not evidence
            dropped["unknown_id"] += 1
        else:
            out.append(Received(msg, link_id, bytes(msg.get_msgbuf())))
            well_formed = True
    if parser.buf_len():
        dropped["truncated"] += 1
        _reset_parser(parser)
    return well_formed


def _frames(parser: mavlink2.MAVLink, data: bytes, dropped: Counter[str]) -> list[mavlink2.MAVLink_message]:
    """The frames of one datagram as pymavlink's parse_buffer gives them, stopping after BAD_RUN_LIMIT bad ones
    in a row: the rest is dropped unread (the parser emptied) and counted once as garbage."""
    out: list[mavlink2.MAVLink_message] = []
    bad_run = 0
    msg = parser.parse_char(data)
    while msg is not None:
        out.append(msg)
        bad_run = bad_run + 1 if isinstance(msg, mavlink2.MAVLink_bad_data) else 0
        if bad_run == BAD_RUN_LIMIT:
            dropped["garbage"] += 1
            _reset_parser(parser)
            break
        msg = parser.parse_char(b"")
    return out


def pack_next(encoder: mavlink2.MAVLink, msg: mavlink2.MAVLink_message) -> bytes:
    """msg as a frame of encoder's system and component ids and its next sequence number (signed when the
    encoder has a signing state)."""
    frame = msg.pack(encoder)
    encoder.seq = (encoder.seq + 1) % 256
    return frame
