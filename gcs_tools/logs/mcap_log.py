"""MCAP files of a dive (`uvsitl run --mcap`, `uvgcs log --mcap`): their /mavlink frames read back as
pymavlink messages, and a MAVLink log written as MCAP (frames plus the Foxglove topics built from them).

Written with foxglove-sdk (gcs_tools.logs.foxglove_sinks), read with the `mcap` package's reader.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from pathlib import Path

from mcap.exceptions import McapError
from mcap.reader import make_reader
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from gcs_tools.errors import GcsError
from gcs_tools.logs.foxglove_mavlink import MavlinkTopics, forward
from gcs_tools.logs.foxglove_sinks import FoxgloveSinks
from gcs_tools.logs.foxglove_topics import MAVLINK

MAGIC = b"\x89MCAP"


class McapLogError(GcsError):
    """An MCAP file that cannot be read."""


def is_mcap(path: str | Path) -> bool:
    """True when the file starts with the MCAP magic."""
    with open(path, "rb") as f:
        return f.read(len(MAGIC)) == MAGIC


def mavlink_messages(path: str | Path) -> Iterator:
    """The messages of the /mavlink channel, in log-time order, each with its log time as ._timestamp (s)."""
    parser = mavlink2.MAVLink(None)
    parser.robust_parsing = True  # a damaged frame is a BAD_DATA message, not an exception
    try:
        with open(path, "rb") as f:
            for _, _, message in make_reader(f).iter_messages(topics=[MAVLINK], log_time_order=True):
                for msg in parser.parse_buffer(message.data) or ():
                    msg._timestamp = message.log_time / 1e9
                    yield msg
    except (McapError, ValueError, EOFError) as exc:
        raise McapLogError(f"{path}: cannot read the MCAP file: {exc}") from None


def write_mcap(messages: Iterable, sysid: int, out: str | Path) -> int:
    """Write every message (with ._timestamp, s) as a /mavlink frame, and the Foxglove topics built from
    those of vehicle sysid and its ground stations' goals, to out; the number of frames."""
    sinks = FoxgloveSinks(mcap=out)
    builder, count = MavlinkTopics(), 0
    try:
        for msg in messages:
            if msg.get_type() == "BAD_DATA":
                continue
            log_time_ns = round(msg._timestamp * 1e9)
            sinks.log_frame(bytes(msg.get_msgbuf()), log_time_ns)
            count += 1
            own = msg.get_srcSystem() == sysid
            forward(sinks, builder.feed(msg) if own else builder.feed_goal(msg), log_time_ns)
    finally:
        sinks.close()
    return count
