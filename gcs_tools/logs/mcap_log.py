"""MCAP files of a dive (`uvsitl run --mcap`, `uvgcs log --mcap`): their /mavlink frames read back as
pymavlink messages, and a MAVLink log written as MCAP (frames plus the Foxglove topics built from them).

Written with foxglove-sdk (gcs_tools.logs.foxglove_sinks), read with the `mcap` package's readers: through the
summary when the file has one, else (a recording killed mid-run) streamed from the start by its
NonSeekingReader, every whole record up to the first torn or damaged one.
"""

from __future__ import annotations

import io
import struct
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import zstandard
from mcap.exceptions import EndOfFile, McapError
from mcap.reader import NonSeekingReader, make_reader
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from gcs_tools.errors import GcsError
from gcs_tools.logs.foxglove_mavlink import MavlinkTopics, forward
from gcs_tools.logs.foxglove_sinks import FoxgloveSinks
from gcs_tools.logs.foxglove_topics import MAVLINK

MAGIC = b"\x89MCAP"

# what the mcap readers raise on a torn or damaged file: their own errors, a CRC mismatch or undecodable text
# (ValueError), a record cut short (struct.error), the chunk decompressors' errors (zstandard's; lz4's are
# RuntimeError), and a damaged chunk header's size asking for more memory than there is
UNREADABLE = (McapError, ValueError, struct.error, EOFError, OverflowError, zstandard.ZstdError, RuntimeError,
              MemoryError)


class McapLogError(GcsError):
    """An MCAP file that cannot be read."""


def is_mcap(path: str | Path) -> bool:
    """True when the file starts with the MCAP magic."""
    with open(path, "rb") as f:
        return f.read(len(MAGIC)) == MAGIC


@dataclass
class Recovery:
    """How much of an MCAP file without a usable summary was read: the /mavlink messages, and the bytes from the
    start to the end of the last record that held any; stopped_by is what ended the reading ("" at a footer)."""

    file_bytes: int
    read_bytes: int = 0
    messages: int = 0
    stopped_by: str = ""

    def __str__(self) -> str:
        rest = self.file_bytes - self.read_bytes
        return (f"no summary (a recording cut short?): {self.messages} /mavlink messages read from the first "
                f"{self.read_bytes} of {self.file_bytes} bytes"
                + (f", none whole in the last {rest}" if rest else "")
                + (f" ({self.stopped_by})" if self.stopped_by else ""))


class McapFrames:
    """The messages of an MCAP file's /mavlink channel, each with its log time as ._timestamp (s); iterable
    once. Through the summary in log-time order; without one, in file order (the order they were logged) up
    to the first torn or damaged record, and then .recovery says how much was read (None through a summary)."""

    def __init__(self, path: str | Path) -> None:
        self.path = path
        self.recovery: Recovery | None = None

    def __iter__(self) -> Iterator:
        parser = mavlink2.MAVLink(None)
        parser.robust_parsing = True  # a damaged frame is a BAD_DATA message, not an exception
        for message in self._messages():
            for msg in parser.parse_buffer(message.data) or ():
                msg._timestamp = message.log_time / 1e9
                yield msg

    def _messages(self) -> Iterator:
        with open(self.path, "rb") as f:
            try:
                reader = make_reader(f)
                indexed = reader.get_summary() is not None
            except (*UNREADABLE, OSError):  # OSError: a file shorter than a footer, which it seeks back over
                indexed = False
            if not indexed:
                yield from self._recovered(f)
                return
            try:
                for _, _, message in reader.iter_messages(topics=[MAVLINK], log_time_order=True):
                    yield message
            except UNREADABLE as exc:
                raise McapLogError(f"{self.path}: cannot read the MCAP file: {exc}") from None

    def _recovered(self, f) -> Iterator:
        """The /mavlink messages of every whole record from the start, streamed by the mcap library with its checks
        on: chunk CRCs, and no record longer than the file (a torn length field is not read as one)."""
        size = f.seek(0, io.SEEK_END)
        f.seek(0)
        self.recovery = recovery = Recovery(size)
        try:
            reader = NonSeekingReader(f, validate_crcs=True, record_size_limit=size)
            for _, _, message in reader.iter_messages(topics=[MAVLINK], log_time_order=False):
                recovery.messages += 1
                recovery.read_bytes = f.tell()
                yield message
        except EndOfFile:
            recovery.stopped_by = "the file ends"
        except UNREADABLE as exc:
            recovery.stopped_by = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__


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
