"""Where the dive's Foxglove topics go: a live Foxglove WebSocket server, an MCAP file, or both (foxglove-sdk).

One foxglove Context holds topics of gcs_tools.foxglove_topics (a vehicle's, or a physics process's truth);
every message logged goes to each sink attached to it. The server gets the JSON topics only; the MCAP file
also the raw MAVLink frames. Used by `uvgcs monitor`/`uvgcs log` and, behind their publisher thread, by
`uvsitl run` and `uvsitl physics`.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from pathlib import Path

import foxglove

from gcs_tools.errors import GcsError
from gcs_tools.foxglove_topics import MAVLINK, MAVLINK_ENCODING, MAVLINK_METADATA, SCHEMAS, TOPICS

log = logging.getLogger("gcs_tools.foxglove")


class SinkError(GcsError):
    """A server port that cannot be bound or an MCAP file that cannot be written."""


class FoxgloveSinks:
    """The topics (a vehicle's by default) on a server at `server` (host, port) and/or recorded to `mcap`;
    close() finishes the file."""

    def __init__(self, server: tuple[str, int] | None = None, mcap: str | Path | None = None,
                 name: str = "uvsitl", topics: Sequence[str] = TOPICS) -> None:
        self._context = foxglove.Context()
        self._channels = {topic: foxglove.Channel(topic, schema=SCHEMAS[topic], context=self._context)
                          for topic in topics}
        self._frames = None
        self._writer = None
        self._server = None
        try:
            if mcap is not None:
                self._writer = _open_mcap(mcap, self._context)
                self._frames = self._context._create_channel(  # schema-less: the SDK's Channel needs a schema
                    MAVLINK, message_encoding=MAVLINK_ENCODING, schema=None, metadata=MAVLINK_METADATA)
            if server is not None:
                self._server = _start_server(server, name, self._context)
        except BaseException:
            self.close()
            raise

    @property
    def port(self) -> int | None:
        """The server's port as bound (port 0 asks for any free one), None without a server."""
        return self._server.port if self._server is not None else None

    def log(self, topic: str, payload: bytes, log_time_ns: int) -> None:
        """One JSON message (encoded) on one of the topics, stamped log_time_ns (wall clock, ns since the epoch)."""
        self._channels[topic].log(payload, log_time=log_time_ns)

    def log_frame(self, frame: bytes, log_time_ns: int) -> None:
        """One raw MAVLink frame on the MCAP's /mavlink channel (nothing without an MCAP file)."""
        if self._frames is not None:
            self._frames.log(frame, log_time_ns)

    def close(self) -> None:
        """Stop the server and finish the MCAP file (its summary and footer written); idempotent."""
        server, writer, self._server, self._writer = self._server, self._writer, None, None
        if server is not None:
            server.stop()
        if writer is not None:
            writer.close()


def _open_mcap(path: str | Path, context: foxglove.Context):
    try:
        return foxglove.open_mcap(path, allow_overwrite=True, context=context)
    except OSError as exc:
        raise SinkError(f"{path}: cannot write the MCAP file ({exc.strerror or exc})") from None


def _start_server(address: tuple[str, int], name: str, context: foxglove.Context):
    host, port = address
    try:
        return foxglove.start_server(name=name, host=host, port=port, context=context,
                                     channel_filter=lambda channel: channel.topic != MAVLINK)
    except RuntimeError as exc:
        reason = str(exc).removeprefix("FoxgloveError: ")
        raise SinkError(f"Foxglove server on {host}:{port}: {reason}") from None
