"""Where the dive's Foxglove topics go: a live Foxglove WebSocket server, an MCAP file, or both (foxglove-sdk).

One foxglove Context holds topics of gcs_tools.logs.foxglove_topics (a vehicle's, or a physics process's
truth); every message logged goes to each sink attached to it. The server gets the JSON topics only; the MCAP
file also the raw MAVLink frames. Used by `uvgcs monitor`/`uvgcs log` and, behind their publisher thread, by
`uvsitl run` and `uvsitl physics`.

The MCAP file is written so that a killed process leaves a readable one: each chunk is built in memory and
written whole (the writer's default streams a chunk into the file and patches its length when it closes,
so a kill leaves a chunk whose length reads 2**64 - 1 and hides every record after the header), chunks
close at MCAP_CHUNK_BYTES and flush() closes one sooner.

The SDK's own log lines (its Rust log records, which reach Python's logging under "foxglove.*") go to stderr
as `NAME: LEVEL: foxglove: text`, at most SDK_LOG_BURST every SDK_LOG_INTERVAL_S: each client that goes away
with messages queued would otherwise print one error a message.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from pathlib import Path

import foxglove
from foxglove.mcap import MCAPWriteOptions

from gcs_tools.errors import GcsError
from gcs_tools.logs.foxglove_topics import MAVLINK, MAVLINK_ENCODING, MAVLINK_METADATA, SCHEMAS, TOPICS
from gcs_tools.log_lines import RateLimit, StderrHandler

SDK_LOGGER = "foxglove"
SDK_LOG_BURST, SDK_LOG_INTERVAL_S = 5, 10.0  # the SDK's log lines let through per interval (wall s)

MCAP_CHUNK_BYTES = 64 * 1024  # uncompressed bytes at which a chunk is closed, if flush() did not close it sooner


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
        self._sdk_log: StderrHandler | None = None
        try:
            if mcap is not None:
                self._writer = _open_mcap(mcap, self._context)
                self._frames = self._context._create_channel(  # schema-less: the SDK's Channel needs a schema
                    MAVLINK, message_encoding=MAVLINK_ENCODING, schema=None, metadata=MAVLINK_METADATA)
            if server is not None:
                self._sdk_log = sdk_log_handler(name)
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

    def flush(self) -> None:
        """Close the MCAP's current chunk and hand it to the OS, so a killed process still leaves it in the file
        (nothing without an MCAP file)."""
        if self._writer is not None:
            self._writer.flush()

    def close(self) -> None:
        """Stop the server and finish the MCAP file (its summary and footer written); idempotent. The server's
        log lines suppressed since the last one let through are told in one line."""
        server, writer, self._server, self._writer = self._server, self._writer, None, None
        if server is not None:
            server.stop()
            tell_suppressed(self._sdk_log)
        if writer is not None:
            writer.close()


def sdk_log_handler(name: str) -> StderrHandler:
    """The handler of the SDK's log lines, rate-limited (one RateLimit filter), added to its logger once per process
    (a second server's name is the first's)."""
    logger = logging.getLogger(SDK_LOGGER)
    handler = next((h for h in logger.handlers if isinstance(h, StderrHandler)), None)
    if handler is None:
        handler = StderrHandler()
        handler.setFormatter(logging.Formatter(f"{name}: %(levelname)s: foxglove: %(message)s"))
        handler.addFilter(RateLimit(SDK_LOG_BURST, SDK_LOG_INTERVAL_S))
        logger.addHandler(handler)
    return handler


def tell_suppressed(handler: StderrHandler) -> None:
    """One line through handler of the SDK's lines its RateLimit dropped and has not told yet (none: nothing)."""
    limit = next(f for f in handler.filters if isinstance(f, RateLimit))
    if suppressed := limit.take_suppressed():
        handler.emit(logging.getLogger(SDK_LOGGER).makeRecord(SDK_LOGGER, logging.WARNING, __file__, 0,
                                                               limit.describe(suppressed), (), None))


def _open_mcap(path: str | Path, context: foxglove.Context):
    try:
        return foxglove.open_mcap(path, allow_overwrite=True, context=context,
                                  writer_options=MCAPWriteOptions(disable_seeking=True, chunk_size=MCAP_CHUNK_BYTES))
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
