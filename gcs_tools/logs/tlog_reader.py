"""Read a MAVLink telemetry log (.tlog: `uvsitl run --tlog`, MAVProxy, QGroundControl; or the /mavlink channel
of an MCAP file) into depth-axis series."""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from gcs_tools.client.link import open_log
from gcs_tools.client.protocol.ardusub import is_armed, is_vehicle_heartbeat, mode_name
from gcs_tools.client.protocol.statustext import StatusText
from gcs_tools.client.telemetry import TelemetrySeries
from gcs_tools.errors import GcsError
from gcs_tools.logs.mcap_log import McapFrames, Recovery, is_mcap


class TlogError(GcsError):
    """A tlog that is missing, unreadable or holds no MAVLink from a vehicle."""


@dataclass
class TlogContents:
    """What a tlog says about the depth axis: series, STATUSTEXTs, mode changes and message counts."""

    series: TelemetrySeries = field(default_factory=TelemetrySeries)
    statustexts: list[StatusText] = field(default_factory=list)
    modes: list[tuple[float | None, str, bool]] = field(default_factory=list)  # (time s, mode, armed) changes
    counts: Counter = field(default_factory=Counter)
    sysid: int | None = None
    recovery: Recovery | None = None  # an MCAP file without a summary: how much of it was read


def log_messages(path: str | Path) -> Iterable:
    """Every message of a tlog or of an MCAP file's /mavlink channel (McapFrames), each with its ._timestamp (s,
    wall clock)."""
    if not Path(path).is_file():
        raise TlogError(f"{path}: no such tlog file")
    return McapFrames(path) if is_mcap(path) else _tlog_messages(path)


def _tlog_messages(path: str | Path) -> Iterator:
    try:
        log = open_log(str(path))
    except (OSError, ValueError) as exc:
        raise TlogError(f"{path}: cannot open tlog: {exc}") from None
    try:
        while (msg := log.recv_match()) is not None:
            yield msg
    finally:
        log.close()


def read_tlog(path: str | Path) -> TlogContents:
    """Parse every frame of a tlog (or MCAP); the vehicle is the first system that sends a vehicle HEARTBEAT."""
    out = TlogContents()
    messages = log_messages(path)
    for msg in messages:
        kind = msg.get_type()
        if kind == "BAD_DATA":
            continue
        if out.sysid is None and kind == "HEARTBEAT" and is_vehicle_heartbeat(msg):
            out.sysid = msg.get_srcSystem()
        if out.sysid is None:
            continue
        if msg.get_srcSystem() != out.sysid:
            out.series.feed_goal(msg)
            continue
        out.counts[kind] += 1
        out.series.feed(msg)
        if kind == "STATUSTEXT":
            out.statustexts.append(StatusText(out.series.time_s, msg.severity, msg.text))
        elif kind == "HEARTBEAT" and msg.get_srcComponent() == mavlink2.MAV_COMP_ID_AUTOPILOT1:
            state = (mode_name(msg.custom_mode), is_armed(msg))
            if not out.modes or out.modes[-1][1:] != state:
                out.modes.append((out.series.time_s, *state))
    if isinstance(messages, McapFrames):
        out.recovery = messages.recovery
    if out.sysid is None:
        raise TlogError(f"{path}: no vehicle HEARTBEAT in the log (not a MAVLink tlog?)"
                        + (f"; {out.recovery}" if out.recovery is not None else ""))
    return out
