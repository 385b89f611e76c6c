"""A pymavlink connection over Zenoh: the ground station's end of MAVLink over Zenoh (gcs_tools.client.zenoh_keys'
MavlinkKeys, BlueOS mavlink-server's raw layout), so Vehicle, every uvgcs command and `uvgcs bridge` fly a
vehicle that only a Zenoh router reaches.

The URL is ``zenoh:ENDPOINT[?prefix=NAMESPACE]`` (gcs_tools.client.zenoh_url), e.g. ``zenoh:tcp/192.168.2.2:7447``
(a BlueOS vehicle) or ``zenoh:tcp/127.0.0.1:7447?prefix=uvsitl/2`` (vehicle 2 of a `uvsitl fleet`). The
connection is a Zenoh client session: frames it writes are published on ``mavlink_raw/in``, frames on
``mavlink_raw/out`` are read. Zenoh's callback thread only queues the bytes and wakes the reader through a socket
pair, whose end is the connection's file descriptor, so pymavlink's select-based waits work as on UDP.
"""

from __future__ import annotations

import json
import queue
import socket
import time

import zenoh
from pymavlink import mavutil

from gcs_tools.client.zenoh_keys import MavlinkKeys, zenoh_message
from gcs_tools.client.zenoh_url import ZenohLinkError, parse_url

CONNECT_TIMEOUT_S = 5.0     # longest the open waits for the router (or vehicle) to answer
MATCH_TIMEOUT_S = 2.0       # longest it then waits for a vehicle's subscriber, so the first frame is not lost
INBOX_SIZE = 100_000        # frames kept while nobody reads (as the Connection's inbox)


def client_config(endpoints: list[str]) -> zenoh.Config:
    """A Zenoh client of the given routers (or peers): loopback-quiet, no multicast scouting."""
    conf = zenoh.Config()
    conf.insert_json5("mode", json.dumps("client"))
    conf.insert_json5("connect/endpoints", json.dumps(endpoints))
    conf.insert_json5("connect/timeout_ms", json.dumps(round(CONNECT_TIMEOUT_S * 1000)))
    conf.insert_json5("scouting/multicast/enabled", "false")
    return conf


def open_session(endpoints: list[str]) -> zenoh.Session:
    """A client session on endpoints; ZenohLinkError (one line) when no router answers."""
    try:
        return zenoh.open(client_config(endpoints))
    except zenoh.ZError as exc:
        raise ZenohLinkError(f"zenoh: cannot reach {', '.join(endpoints)}: {zenoh_message(exc)}") from None


class ZenohMavfile(mavutil.mavfile):
    """pymavlink's mavfile over MAVLink-over-Zenoh raw frames (mavlink_raw/in and mavlink_raw/out)."""

    def __init__(self, url: str, source_system: int = 255, source_component: int = 0) -> None:
        target = parse_url(url)
        keys = MavlinkKeys(target.namespace)
        self._inbox: queue.SimpleQueue = queue.SimpleQueue()
        self._wake_rx, self._wake_tx = socket.socketpair()
        self._wake_rx.setblocking(False)
        self._wake_tx.setblocking(False)
        self._closed = False
        try:
            self._session = open_session([target.endpoint])
        except BaseException:
            self._wake_rx.close()
            self._wake_tx.close()
            raise
        self._publisher = self._session.declare_publisher(keys.raw_in,  # a command is never dropped on the way
                                                          congestion_control=zenoh.CongestionControl.BLOCK)
        self._subscriber = self._session.declare_subscriber(keys.raw_out, self._on_sample)
        deadline = time.monotonic() + MATCH_TIMEOUT_S
        while not self._publisher.matching_status.matching and time.monotonic() < deadline:
            time.sleep(0.01)
        mavutil.mavfile.__init__(self, self._wake_rx.fileno(), url, source_system=source_system,
                                 source_component=source_component, input=False)

    def _on_sample(self, sample: zenoh.Sample) -> None:
        """Zenoh callback: keep the frame's bytes and wake the reader; never raises, never blocks."""
        try:
            if self._inbox.qsize() < INBOX_SIZE:
                self._inbox.put(sample.payload.to_bytes())
                self._wake_tx.send(b"\0")
        except (BlockingIOError, OSError):  # pipe full (the reader has plenty) or closing
            pass

    def recv(self, n: int | None = None) -> bytes:
        """Every byte received since the last call (empty when none)."""
        try:
            self._wake_rx.recv(65536)
        except (BlockingIOError, OSError):
            pass
        chunks = []
        while True:
            try:
                chunks.append(self._inbox.get_nowait())
            except queue.Empty:
                return b"".join(chunks)

    def write(self, buf: bytes) -> None:
        """Publish one frame (as pymavlink writes them) on mavlink_raw/in."""
        if not self._closed:
            self._publisher.put(bytes(buf))

    def close(self) -> None:
        """Undeclare, close the session and the wake-up sockets (idempotent)."""
        if self._closed:
            return
        self._closed = True
        self._subscriber.undeclare()
        self._publisher.undeclare()
        self._session.close()
        self._wake_rx.close()
        self._wake_tx.close()


def open_zenoh_link(url: str, source_system: int, source_component: int) -> ZenohMavfile:
    """A MAVLink connection (ardupilotmega dialect) over Zenoh to url."""
    mavutil.set_dialect("ardupilotmega")
    return ZenohMavfile(url, source_system, source_component)
