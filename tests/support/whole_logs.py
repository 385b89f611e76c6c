"""Whether a vehicle's logs were closed whole: a tlog of whole frames to its last byte, an MCAP with its summary
and footer (what a clean stop writes; a killed process leaves neither)."""

from pathlib import Path

from mcap.reader import make_reader
from pymavlink import mavutil


def tlog_messages(path: Path) -> list:
    """Every message pymavlink reads back from a tlog (mavutil, as MAVExplorer opens it)."""
    log = mavutil.mavlink_connection(str(path), dialect="ardupilotmega")
    return list(iter(log.recv_msg, None))


def tlog_is_complete(path: Path) -> bool:
    """True when the tlog is whole frames only: 8-byte stamp + one MAVLink frame each, up to the last byte."""
    data, i, n = path.read_bytes(), 0, 0
    while i < len(data):
        magic, length = data[i + 8], data[i + 9]
        i += 8 + (10 + length + 2 + (13 if data[i + 10] & 1 else 0) if magic == 0xFD else 6 + length + 2)
        n += 1
    return i == len(data) and n == len(tlog_messages(path)) and n > 0


def mcap_messages(path: Path) -> dict[str, int]:
    """How many messages an MCAP holds by topic, as its summary counts them, after reading every one of them (the
    mcap library's reader); AssertionError when the file has no summary (not closed) or its count is not what
    was read."""
    with path.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None, f"{path}: no summary, not closed"
        read: dict[str, int] = {}
        for _, channel, _ in reader.iter_messages():
            read[channel.topic] = read.get(channel.topic, 0) + 1
    assert sum(read.values()) == summary.statistics.message_count, (path, read, summary.statistics)
    return read
