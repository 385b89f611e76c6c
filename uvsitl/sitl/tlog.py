"""Telemetry log in MAVProxy's .tlog format: each frame, sent or received, after an 8-byte timestamp.

The timestamp is big-endian microseconds since the Unix epoch (wall clock), as MAVProxy writes it,
so pymavlink's mavutil.mavlink_connection(path) and MAVExplorer read the file back unchanged.
"""

from __future__ import annotations

import struct
import time
from pathlib import Path

from firmware_sim.errors import UvsitlError

_STAMP = struct.Struct(">Q")


class TlogWriter:
    """Appends frames to a .tlog; flush_interval_s bounds what a hard kill can lose."""

    def __init__(self, path: str | Path, flush_interval_s: float = 1.0) -> None:
        try:
            self._file = open(path, "wb")  # noqa: SIM115 - kept open for the whole run, closed by close()
        except OSError as exc:
            raise UvsitlError(f"{path}: cannot write the tlog ({exc.strerror})") from None
        self._flush_interval_s = flush_interval_s
        self._next_flush = time.monotonic() + flush_interval_s

    def write(self, frame: bytes) -> None:
        """Log one raw MAVLink frame stamped with the current wall time."""
        self._file.write(_STAMP.pack(int(time.time() * 1e6)) + frame)

    def maybe_flush(self) -> None:
        """Flush when the flush interval has passed (called from the loop, cheap otherwise)."""
        now = time.monotonic()
        if now >= self._next_flush:
            self._file.flush()
            self._next_flush = now + self._flush_interval_s

    def close(self) -> None:
        """Flush and close (idempotent)."""
        if not self._file.closed:
            self._file.flush()
            self._file.close()
