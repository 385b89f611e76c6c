"""The Zenoh layout a uvsitl vehicle publishes and a ground station reads: keys under a vehicle's prefix,
the endpoint syntax both accept, and Zenoh's errors as one line.

A protocol definition, like a MAVLink dialect: the vehicle side (uvsitl.links.zenoh_telemetry) and the ground
station (gcs_tools.cli.zenoh_echo) both import it, so the two cannot drift apart; docs/zenoh.md describes it.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from gcs_tools.errors import GcsError

ALL_VEHICLES = "uvsitl/**"  # every key under the default prefixes uvsitl/{sysid}

_ENDPOINT = re.compile(r"^(?P<proto>[a-z][a-z0-9+-]*)/(?P<addr>[^?#]+?)(?P<rest>[?#].*)?$")
_HOST_PORT = re.compile(r"^(?P<host>\[[0-9a-fA-F:.]+\]|[^:\[\]]+):(?P<port>\d{1,5})$")
_PORT_PROTOCOLS = ("tcp", "udp", "tls", "quic", "ws")


class EndpointError(GcsError, ValueError):
    """A Zenoh endpoint that does not read like a locator ``proto/address[?config]``."""


@dataclass(frozen=True)
class Keys:
    """The key expressions under one vehicle's prefix."""

    prefix: str

    @property
    def telemetry(self) -> str:
        return f"{self.prefix}/telemetry"

    @property
    def plan(self) -> str:
        return f"{self.prefix}/plan"

    @property
    def event(self) -> str:
        return f"{self.prefix}/event"

    @property
    def state(self) -> str:
        return f"{self.prefix}/state"

    @property
    def truth(self) -> str:
        """The plant's true state, from a physics process (`uvsitl physics`) that has no autopilot of its own."""
        return f"{self.prefix}/truth"

    @property
    def params(self) -> str:
        return f"{self.prefix}/params"

    def mavlink(self, msg_name: str) -> str:
        return f"{self.prefix}/mavlink/{msg_name}"


@dataclass(frozen=True)
class MavlinkKeys:
    """MAVLink over Zenoh as BlueOS's mavlink-server lays it out, under an optional namespace (a fleet gives
    each vehicle its own; mavlink-server, one vehicle per router, has none)."""

    namespace: str = ""

    def _key(self, rest: str) -> str:
        return f"{self.namespace}/{rest}" if self.namespace else rest

    @property
    def json_out(self) -> str:
        """Every frame the vehicle sends, as mavlink2rest JSON (gcs_tools.client.mavlink_json)."""
        return self._key("mavlink/out")

    @property
    def json_in(self) -> str:
        """mavlink2rest JSON messages for the vehicle."""
        return self._key("mavlink/in")

    @property
    def raw_out(self) -> str:
        """Every frame the vehicle sends, the bytes as on a serial or UDP link."""
        return self._key("mavlink_raw/out")

    @property
    def raw_in(self) -> str:
        """MAVLink frames (bytes) for the vehicle."""
        return self._key("mavlink_raw/in")

    def message(self, system_id: int, component_id: int, msg_name: str) -> str:
        """The JSON of one sender's messages of one type."""
        return self._key(f"mavlink/{system_id}/{component_id}/{msg_name}")

    @property
    def messages(self) -> str:
        """Every sender's messages of every type (the key expression of all message())."""
        return self._key("mavlink/*/*/*")

    @property
    def fields(self) -> str:
        """Every field of every message, each on message()/<field> (the key expression of them all)."""
        return self._key("mavlink/*/*/*/*")


def parse_endpoint(endpoint: str) -> tuple[str, str | None, int | None, str]:
    """(protocol, host, port, rest) of a Zenoh endpoint ``proto/address[?config]``; host and port are None
    for protocols without them (unixsock-stream, serial, ...); EndpointError if it is malformed."""
    m = _ENDPOINT.match(endpoint)
    if m is None:
        raise EndpointError(f"zenoh endpoint {endpoint!r}: expected PROTOCOL/ADDRESS, e.g. tcp/127.0.0.1:7447")
    if m["proto"] not in _PORT_PROTOCOLS:
        return m["proto"], None, None, m["rest"] or ""
    hp = _HOST_PORT.match(m["addr"])
    if hp is None or int(hp["port"]) > 65535:
        raise EndpointError(f"zenoh endpoint {endpoint!r}: expected {m['proto']}/HOST:PORT with PORT in 0..65535")
    return m["proto"], hp["host"], int(hp["port"]), m["rest"] or ""


def check_endpoint(endpoint: str) -> str:
    """The endpoint unchanged if it reads like a Zenoh locator; else EndpointError."""
    parse_endpoint(endpoint)
    return endpoint


def zenoh_message(exc: Exception) -> str:
    """A ZError's text without the Rust source location it ends with."""
    return re.sub(r"\s+at /\S+:\d+\.?\s*$", "", str(exc)).strip().rstrip(".!") or type(exc).__name__
