"""What `uvsitl run` asks of one vehicle, after defaults: the contract between the CLI and the SITL process."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from uvsitl.links.mavlink_udp import Address


@dataclass(frozen=True)
class SitlOptions:
    """What `uvsitl run` was asked for, after defaults: speedup None runs as fast as possible."""

    sysid: int
    speedup: float | None
    listen: Address
    outs: tuple[Address, ...]
    params_file: Path | None = None
    tlog: Path | None = None
    duration_s: float | None = None
    signing_key: bytes | None = None  # MAVLink 2 signing key (uvsitl.links.signing); None: unsigned, as ArduPilot's default
    foxglove: tuple[str, int] | None = None  # Foxglove WebSocket server (host, port); None: none
    mcap: Path | None = None
