"""Test helpers for the Foxglove view: a WebSocket client speaking the Foxglove protocol (the `websockets`
package, nothing of foxglove-sdk), a dive watched through it, and the depth comparison the tests share."""

from __future__ import annotations

import json
import struct
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np
from pymavlink import mavutil
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from gcs_tools.logs.foxglove_topics import STATE
from tests.support.ground_station import Gcs
from tests.support.waiting import wait_until

# foxglove-sdk servers accept the SDK's name of the protocol; the Foxglove app offers both, as here
SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]
_MESSAGE_DATA = struct.Struct("<BIQ")  # opcode 1, subscription id, log time (ns); the payload follows


@contextmanager
def foxglove_client(url: str, timeout_s: float = 10.0) -> Iterator[FoxgloveClient]:
    """A FoxgloveClient connected to url, closed afterwards."""
    with connect(url, subprotocols=SUBPROTOCOLS, open_timeout=timeout_s) as ws:
        client = FoxgloveClient(ws, timeout_s)
        try:
            yield client
        finally:
            ws.close()
            client.join()


class FoxgloveClient:
    """Reads serverInfo and the advertised channels, subscribes by topic and collects messages (decoded
    JSON) from a thread."""

    def __init__(self, ws, timeout_s: float) -> None:
        self.ws = ws
        self.server_info = self._next_json(timeout_s)
        self.channels: dict[str, dict] = {}
        deadline = time.monotonic() + timeout_s
        while len(self.channels) < 3 and time.monotonic() < deadline:
            message = self._next_json(deadline - time.monotonic())
            if message["op"] == "advertise":
                self.channels.update({c["topic"]: c for c in message["channels"]})
        self.received: dict[str, list[dict]] = {}
        self._topics: dict[int, str] = {}
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None

    def _next_json(self, timeout_s: float) -> dict:
        while True:
            message = self.ws.recv(timeout=timeout_s)
            if isinstance(message, str):
                return json.loads(message)

    def subscribe(self, *topics: str) -> None:
        """Subscribe to topics (one subscription id each) and start collecting their messages."""
        subscriptions = [{"id": i, "channelId": self.channels[t]["id"]} for i, t in enumerate(topics, 1)]
        self._topics = {s["id"]: t for s, t in zip(subscriptions, topics)}
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subscriptions}))
        self._thread = threading.Thread(target=self._collect, daemon=True)
        self._thread.start()

    def _collect(self) -> None:
        try:
            self._read_all()
        except ConnectionClosed:  # the server went first (the SITL stopped)
            pass

    def _read_all(self) -> None:
        for message in self.ws:
            if isinstance(message, bytes) and message[0] == 1:
                _, subscription, _ = _MESSAGE_DATA.unpack_from(message)
                with self._lock:
                    self.received.setdefault(self._topics[subscription], []).append(
                        json.loads(message[_MESSAGE_DATA.size:]))

    def messages(self, topic: str) -> list[dict]:
        with self._lock:
            return list(self.received.get(topic, []))

    def join(self) -> None:
        if self._thread is not None:
            self._thread.join(5.0)


def depth_errors_m(states: list[dict], positions: list) -> np.ndarray:
    """|GLOBAL_POSITION_INT depth - /vehicle/state depth| at each of positions (GLOBAL_POSITION_INT messages) inside
    the states' time span (the state, at 20 Hz, interpolated linearly to the position's time)."""
    t = np.array([s["time_s"] for s in states])
    z = np.array([s["depth_m"] for s in states])
    position_times_s = np.array([p.time_boot_ms / 1000 for p in positions])
    position_depths_m = np.array([-p.relative_alt / 1000 for p in positions])
    inside = (position_times_s >= t[0]) & (position_times_s <= t[-1])
    return np.abs(np.interp(position_times_s[inside], t, z) - position_depths_m[inside])


def watch_dive(client: FoxgloveClient, gcs: Gcs, depth_m: float, seconds: float = 3.0) -> list:
    """Start a dive to depth_m (m) from gcs and collect the vehicle's GLOBAL_POSITION_INTs for seconds (wall), then
    wait until client has the /vehicle/state of the last of them; the positions."""
    gcs.dive(depth_m)
    positions = gcs.collect(seconds, ["GLOBAL_POSITION_INT"])
    assert wait_until(lambda: client.messages(STATE) and
                      client.messages(STATE)[-1]["time_s"] >= positions[-1].time_boot_ms / 1000)
    return positions


def tlog_frames(path) -> list[tuple[float, bytes]]:
    """(timestamp s, raw frame) of every frame of a tlog, as pymavlink reads it."""
    log = mavutil.mavlink_connection(str(path))
    frames = []
    while (msg := log.recv_match()) is not None:
        if msg.get_type() != "BAD_DATA":
            frames.append((msg._timestamp, bytes(msg.get_msgbuf())))
    return frames
