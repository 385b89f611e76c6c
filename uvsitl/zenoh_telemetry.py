"""Zenoh telemetry plane: the vehicle's state, plans and events as JSON under ``<prefix>/...``.

The fixed-rate loop calls the ``publish_*`` methods; they only enqueue (uvsitl.handoff: a bounded
queue) and a background thread does the Zenoh puts, so a slow network never slows the loop. Simulated time is
carried in every payload (``time_s``), never in the Zenoh timestamp. Key expressions and payload
fields are documented in docs/zenoh.md.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import threading
from dataclasses import dataclass
from typing import Any

import zenoh

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from gcs_tools.zenoh_keys import EndpointError, Keys, MavlinkKeys, parse_endpoint, zenoh_message
from gcs_tools.zenoh_link import ZenohTarget
from uvsitl.config import Config, ConfigError
from uvsitl.handoff import Handoff
from uvsitl.zenoh_mavlink import ZenohMavlink

PAYLOAD_VERSION = 1
ADMIN_TIMEOUT_S = 2.0            # longest the start waits for zenoh to name the ports it bound
PORT_STEP = 10                   # listen port offset per instance

log = logging.getLogger("uvsitl.zenoh")


def add_zenoh_arguments(parser: argparse.ArgumentParser) -> None:
    """The Zenoh options of `uvsitl run`; unset ones fall back to the config's zenoh section."""
    g = parser.add_argument_group("zenoh")
    g.add_argument("--no-zenoh", action="store_true", help="do not start the Zenoh telemetry plane")
    g.add_argument("--zenoh-mode", choices=("peer", "client"), help="zenoh session mode (default: zenoh.mode)")
    g.add_argument("--zenoh-listen", action="append", metavar="ENDPOINT",
                   help="endpoint to listen on, taken as given (repeatable; default: zenoh.listen + 10*instance)")
    g.add_argument("--zenoh-connect", action="append", metavar="ENDPOINT",
                   help="router or peer endpoint to connect to (repeatable; default: zenoh.connect)")
    g.add_argument("--zenoh-prefix", metavar="KEYEXPR",
                   help="key prefix, {sysid} and {instance} filled in (default: zenoh.prefix)")
    g.add_argument("--zenoh-multicast", action=argparse.BooleanOptionalAction, default=None,
                   help="multicast scouting (default: zenoh.multicast)")
    g.add_argument("--zenoh-mavlink", action=argparse.BooleanOptionalAction, default=None,
                   help="MAVLink over Zenoh both ways, in BlueOS mavlink-server's layout (default: zenoh.mavlink)")
    g.add_argument("--zenoh-mavlink-prefix", metavar="KEYEXPR",
                   help="namespace of the MAVLink keys, {sysid} and {instance} filled in, e.g. uvsitl/{sysid} "
                        "for a fleet on one router (default: zenoh.mavlink_prefix, none)")


@dataclass(frozen=True)
class ZenohSettings:
    """Everything needed to open the session and name the keys, resolved from config and CLI."""

    mode: str
    listen: tuple[str, ...]
    connect: tuple[str, ...]
    multicast: bool
    prefix: str
    rate_hz: float
    mavlink_mirror: bool
    mavlink: bool                # the MAVLink link over Zenoh (uvsitl.zenoh_mavlink)
    mavlink_prefix: str          # its namespace, expanded; "" for none
    connect_timeout_s: float
    config_file: str
    sysid: int


def _parse_endpoint(endpoint: str) -> tuple[str, str | None, int | None, str]:
    """gcs_tools.zenoh_keys.parse_endpoint, its error a ConfigError as the config's other mistakes are."""
    try:
        return parse_endpoint(endpoint)
    except EndpointError as exc:
        raise ConfigError(str(exc)) from None


def check_endpoint(endpoint: str) -> str:
    """The endpoint unchanged if it reads like a Zenoh locator; else ConfigError."""
    _parse_endpoint(endpoint)
    return endpoint


def offset_endpoint(endpoint: str, offset: int) -> str:
    """The endpoint with its port moved by offset (port 0, meaning any free port, stays 0)."""
    proto, host, port, rest = _parse_endpoint(endpoint)
    if not port or offset == 0:
        return endpoint
    if port + offset > 65535:
        raise ConfigError(f"zenoh endpoint {endpoint!r}: port + {offset} for this instance is beyond 65535")
    return f"{proto}/{host}:{port + offset}{rest}"


def any_port(endpoint: str) -> bool:
    """True for an endpoint with port 0: the OS picks a free port."""
    return _parse_endpoint(endpoint)[2] == 0


def expand_prefix(template: str, sysid: int, instance: int) -> str:
    """The key prefix with {sysid} and {instance} filled in, checked to be a wildcard-free key expression
    (the empty template, a MAVLink namespace of none, stays empty)."""
    if template == "":
        return ""
    try:
        prefix = template.format(sysid=sysid, instance=instance)
    except (KeyError, IndexError, ValueError) as exc:
        raise ConfigError(f"zenoh prefix {template!r}: only {{sysid}} and {{instance}} can be filled in "
                          f"({exc})") from None
    if any(c in prefix for c in "*$?#"):
        raise ConfigError(f"zenoh prefix {prefix!r}: wildcards (* $*) and ? # are not allowed")
    try:
        zenoh.KeyExpr(prefix)
    except zenoh.ZError:
        raise ConfigError(f"zenoh prefix {prefix!r}: not a key expression "
                          "(no empty chunks, no leading or trailing /)") from None
    return prefix


def resolve_settings(config: Config, args: argparse.Namespace | None, instance: int, sysid: int) -> ZenohSettings:
    """Config's zenoh section overlaid by the CLI options; config listen ports get +10*instance."""
    z = config["zenoh"]

    def opt(name: str) -> Any:
        return getattr(args, name, None)

    listen = [check_endpoint(e) for e in opt("zenoh_listen") or ()] \
        or [offset_endpoint(e, PORT_STEP * instance) for e in z["listen"]]
    connect = [check_endpoint(e) for e in (opt("zenoh_connect") or z["connect"])]
    multicast = z["multicast"] if opt("zenoh_multicast") is None else bool(opt("zenoh_multicast"))
    mode = opt("zenoh_mode") or z["mode"]
    if mode == "client":
        listen = []
        if not connect and not multicast:
            raise ConfigError("zenoh client mode needs a router: give zenoh.connect (--zenoh-connect) "
                              "or enable multicast")
    return ZenohSettings(
        mode=mode, listen=tuple(listen), connect=tuple(connect), multicast=multicast,
        prefix=expand_prefix(opt("zenoh_prefix") or z["prefix"], sysid, instance),
        rate_hz=z["rate_hz"], mavlink_mirror=z["mavlink_mirror"],
        mavlink=z["mavlink"] if opt("zenoh_mavlink") is None else bool(opt("zenoh_mavlink")),
        mavlink_prefix=expand_prefix(z["mavlink_prefix"] if opt("zenoh_mavlink_prefix") is None
                                     else opt("zenoh_mavlink_prefix"), sysid, instance),
        connect_timeout_s=z["connect_timeout_s"], config_file=z["config_file"], sysid=sysid,
    )


def zenoh_config(s: ZenohSettings) -> zenoh.Config:
    """The zenoh.Config for the settings: the optional JSON5 file, overridden by mode, endpoints, scouting."""
    try:
        conf = zenoh.Config.from_file(s.config_file) if s.config_file else zenoh.Config()
    except zenoh.ZError as exc:
        raise ConfigError(f"zenoh.config_file {s.config_file}: {zenoh_message(exc)}") from None
    conf.insert_json5("mode", json.dumps(s.mode))
    conf.insert_json5("listen/endpoints", json.dumps(list(s.listen)))
    conf.insert_json5("connect/endpoints", json.dumps(list(s.connect)))
    conf.insert_json5("scouting/multicast/enabled", json.dumps(s.multicast))
    if s.mode == "client":
        conf.insert_json5("connect/timeout_ms", json.dumps(round(s.connect_timeout_s * 1000)))
    if any(any_port(e) for e in s.listen):
        conf.insert_json5("adminspace/enabled", "true")  # read-only: it names the ports bound for port 0
    return conf


class SimRate:
    """Decides which samples to publish so they come at rate_hz of simulated time, without drift."""

    def __init__(self, rate_hz: float):
        self.period_s = 1.0 / rate_hz
        self._next_slot = -math.inf

    def due(self, time_s: float) -> bool:
        """True at the first sample of each period; a clock that jumps back restarts the schedule."""
        slot = math.floor(time_s / self.period_s + 1e-9)
        if slot >= self._next_slot or slot < self._next_slot - 2:
            self._next_slot = slot + 1
            return True
        return False


def _jsonable(x: Any) -> Any:
    """x with numpy scalars and arrays as Python values, bytes as text and non-finite floats as null."""
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, (str, int, bool)) or x is None:
        return x
    return _json_default(x)


def _json_default(x: Any) -> Any:
    """json.dumps fallback for what it cannot encode: numpy values, bytes, anything else as text."""
    if isinstance(x, (bytes, bytearray)):
        return bytes(x).decode("utf-8", errors="replace").rstrip("\x00")
    if hasattr(x, "tolist"):
        return _jsonable(x.tolist())
    return str(x)


def to_json(obj: Any) -> bytes:
    """Strict JSON (no NaN: null) of obj, compact, UTF-8.

    Fast path for the flat dicts published at the telemetry rate: only their top-level floats are checked;
    a non-finite number deeper down (a plan's design quantities) takes the full walk.
    """
    flat = {k: None if v.__class__ is float and not math.isfinite(v) else v for k, v in obj.items()} \
        if isinstance(obj, dict) else obj
    try:
        text = json.dumps(flat, separators=(",", ":"), allow_nan=False, default=_json_default)
    except ValueError:
        text = json.dumps(_jsonable(obj), separators=(",", ":"), allow_nan=False)
    return text.encode()


def stamped(body: dict, sysid: int) -> dict:
    """A payload: the version and sysid first, then body (a snapshot, an event, a plan)."""
    return {"version": PAYLOAD_VERSION, "sysid": sysid, **body}


_JSON = zenoh.Encoding.APPLICATION_JSON


class ZenohTelemetry:
    """One vehicle's Zenoh session: publishers, liveliness token and the state/params queryables."""

    def __init__(self, settings: ZenohSettings):
        """Open the session (ConfigError if Zenoh refuses the endpoints or no router answers) and declare."""
        self.settings = settings
        self.keys = Keys(settings.prefix)
        self._rate = SimRate(settings.rate_hz)
        self._truth_rate = SimRate(settings.rate_hz)
        self._lock = threading.Lock()
        self._latest: dict | None = None
        self._params: dict[str, float] = {}
        self._lost_link = False
        self._closed = False
        try:
            self._session = zenoh.open(zenoh_config(settings))
        except zenoh.ZError as exc:
            raise ConfigError(f"zenoh: cannot open a {settings.mode} session (listen {list(settings.listen)}, "
                              f"connect {list(settings.connect)}): {zenoh_message(exc)}") from None
        try:
            self._declare(self._session)
        except zenoh.ZError as exc:
            self._session.close()  # an open session left behind can hang the process at exit
            raise ConfigError(f"zenoh: cannot declare under {settings.prefix!r}: {zenoh_message(exc)}") from None
        self._endpoints = self._bound_endpoints()
        info = self._session.info
        if settings.mode == "peer" and settings.connect and not info.peers_zid() and not info.routers_zid():
            log.warning("zenoh: none of %s reachable yet; zenoh keeps trying", list(settings.connect))
        self._handoff = Handoff("zenoh publisher", self._put, log)

    def _declare(self, s: zenoh.Session) -> None:
        """Publishers (JSON; plans and events reliable even under congestion), queryables, the token."""
        block = zenoh.CongestionControl.BLOCK
        self._publishers = {
            "telemetry": s.declare_publisher(self.keys.telemetry, encoding=_JSON),
            "plan": s.declare_publisher(self.keys.plan, encoding=_JSON, congestion_control=block),
            "event": s.declare_publisher(self.keys.event, encoding=_JSON, congestion_control=block),
        }
        self._mavlink_publishers: dict[str, zenoh.Publisher] = {}
        self._declared = [
            s.declare_queryable(self.keys.state, self._answer_state),
            s.declare_queryable(self.keys.params, self._answer_params),
            s.info.declare_transport_events_listener(self._on_transport_event, history=False),
            s.liveliness().declare_token(self.keys.prefix),
        ]

    @classmethod
    def from_config(cls, config: Config, args: argparse.Namespace | None, instance: int,
                    sysid: int) -> ZenohTelemetry | None:
        """The telemetry plane of `uvsitl run`, or None with --no-zenoh; ConfigError on bad settings."""
        if getattr(args, "no_zenoh", False):
            return None
        return cls(resolve_settings(config, args, instance, sysid))

    def endpoints(self) -> list[str]:
        """Where a subscriber can reach this vehicle: the listen endpoints as bound, else the router(s)."""
        return list(self._endpoints)

    def _bound_endpoints(self) -> list[str]:
        """The listen endpoints, with the ports zenoh bound for port 0 read from its own admin space."""
        s = self.settings
        if not any(any_port(e) for e in s.listen):
            return list(s.listen or s.connect)
        for reply in self._session.get(f"@/{self._session.zid()}/peer", timeout=ADMIN_TIMEOUT_S):
            if reply.ok is not None:
                return list(json.loads(reply.ok.payload.to_bytes())["locators"])
        log.warning("zenoh: could not learn the ports bound for %s", list(s.listen))
        return list(s.listen)

    def mavlink_link(self, signing: mavlink2.MAVLinkSigning | None, dropped: Any) -> ZenohMavlink | None:
        """The MAVLink link over this session (uvsitl.zenoh_mavlink) when zenoh.mavlink is on, else None;
        its drops are counted in dropped (the UDP transport's counters)."""
        s = self.settings
        if not s.mavlink:
            return None
        try:
            return ZenohMavlink(self._session, MavlinkKeys(s.mavlink_prefix), s.sysid, signing, dropped)
        except zenoh.ZError as exc:
            raise ConfigError(f"zenoh: cannot declare the MAVLink keys under {s.mavlink_prefix!r}: "
                              f"{zenoh_message(exc)}") from None

    def mavlink_url(self) -> str | None:
        """The uvgcs --connect URL of the MAVLink link (zenoh:ENDPOINT[?prefix=P]) on the first endpoint
        (None when the session has none: multicast scouting only)."""
        return ZenohTarget(self._endpoints[0], self.settings.mavlink_prefix).url if self._endpoints else None

    def publish_telemetry(self, snapshot: dict) -> None:
        """Keep snapshot for <prefix>/state and publish it when due at rate_hz of snapshot["time_s"]."""
        with self._lock:
            self._latest = snapshot
        if self._rate.due(snapshot["time_s"]):
            self._handoff.put("telemetry", snapshot)

    def publish_truth(self, sample: dict) -> None:
        """Publish a physics process's plant state to <prefix>/truth when due at rate_hz of sample["time_s"]
        (its publisher declared at the first)."""
        if self._truth_rate.due(sample["time_s"]):
            self._handoff.put("truth", sample)

    def publish_events(self, events: list[dict]) -> None:
        """Publish each event: "plan" events to <prefix>/plan, the others to <prefix>/event."""
        for event in events:
            self._handoff.put("plan" if event.get("type") == "plan" else "event", event)

    def publish_mavlink(self, msg: Any) -> None:
        """Mirror one outgoing pymavlink message to <prefix>/mavlink/<MSG_NAME> when mavlink_mirror is on."""
        if self.settings.mavlink_mirror:
            self._handoff.put("mavlink", msg)

    def set_params(self, params: dict[str, float]) -> None:
        """Replace the parameter table the <prefix>/params queryable answers with."""
        with self._lock:
            self._params = dict(params)

    @property
    def dropped(self) -> int:
        """Samples dropped because the publisher queue was full."""
        return self._handoff.dropped

    def close(self) -> None:
        """Publish what is queued, then withdraw the token and close the session; safe to call twice."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
        self._handoff.close()
        for entity in self._declared:
            entity.undeclare()
        self._session.close()

    def __enter__(self) -> ZenohTelemetry:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _put(self, kind: str, item: Any) -> None:
        if kind == "mavlink":
            name = item.get_type()
            pub = self._mavlink_publishers.get(name)
            if pub is None:
                pub = self._session.declare_publisher(self.keys.mavlink(name), encoding=_JSON)
                self._mavlink_publishers[name] = pub
            pub.put(to_json(item.to_dict()))
        else:
            if kind not in self._publishers:  # the truth's: only a physics process publishes it
                self._publishers[kind] = self._session.declare_publisher(self.keys.truth, encoding=_JSON)
            self._publishers[kind].put(to_json(stamped(item, self.settings.sysid)))

    def _answer_state(self, query: zenoh.Query) -> None:
        """Queryable callback: the latest snapshot (no Zenoh call but the reply, no blocking)."""
        with self._lock:
            latest = self._latest
        if latest is None:
            query.reply_err(to_json({"error": "no telemetry yet"}), encoding=_JSON)
        else:
            query.reply(self.keys.state, to_json(stamped(latest, self.settings.sysid)), encoding=_JSON)

    def _answer_params(self, query: zenoh.Query) -> None:
        """Queryable callback: every parameter by name."""
        with self._lock:
            params = self._params
        query.reply(self.keys.params, to_json(stamped({"params": params}, self.settings.sysid)), encoding=_JSON)

    def _on_transport_event(self, event: zenoh.TransportEvent) -> None:
        """Warn when the link to a router (or, in client mode, to whatever we connect to) goes and comes back.

        Zenoh reconnects by itself; peers coming and going (subscribers) are normal and not reported.
        """
        if self.settings.mode != "client" and event.transport.whatami != zenoh.WhatAmI.ROUTER:
            return
        if event.kind == zenoh.SampleKind.DELETE:
            self._lost_link = True
            log.warning("zenoh: lost the router %s; zenoh keeps reconnecting to %s", event.transport.zid,
                        list(self.settings.connect))
        elif self._lost_link:
            self._lost_link = False
            log.warning("zenoh: reconnected to %s", event.transport.zid)
