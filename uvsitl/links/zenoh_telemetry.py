"""Zenoh telemetry plane: the vehicle's state, plans and events as JSON under ``<prefix>/...``.

The fixed-rate loop calls the ``publish_*`` methods; they only enqueue (uvsitl.links.handoff: a bounded
queue) and a background thread does the Zenoh puts, so a slow network never slows the loop. Simulated time is
carried in every payload (``time_s``), never in the Zenoh timestamp. Key expressions and payload
fields are documented in docs/zenoh.md; the session's settings are uvsitl.links.zenoh_settings'.
"""

from __future__ import annotations

import json
import logging
import threading
from collections.abc import Callable
from typing import Any

import zenoh

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from gcs_tools.client.zenoh_keys import Keys, MavlinkKeys, zenoh_message
from gcs_tools.client.zenoh_url import ZenohTarget
from uvsitl.config import ConfigError
from uvsitl.links.handoff import Handoff, own_lane
from uvsitl.links.publishing import SimRate, to_json
from uvsitl.links.zenoh_mavlink import ZenohMavlink
from uvsitl.links.zenoh_settings import ZenohSettings, any_port, zenoh_config

PAYLOAD_VERSION = 1
ADMIN_TIMEOUT_S = 2.0            # longest the start waits for zenoh to name the ports it bound

log = logging.getLogger("uvsitl.zenoh")


def stamped(body: dict, sysid: int) -> dict:
    """A payload: the version and sysid first, then body (a snapshot, an event, a plan)."""
    return {"version": PAYLOAD_VERSION, "sysid": sysid, **body}


_JSON = zenoh.Encoding.APPLICATION_JSON


def open_session(settings: ZenohSettings) -> zenoh.Session:
    """A Zenoh session as settings ask (ConfigError if Zenoh refuses the endpoints or no router answers)."""
    try:
        return zenoh.open(zenoh_config(settings))
    except zenoh.ZError as exc:
        raise ConfigError(f"zenoh: cannot open a {settings.mode} session (listen {list(settings.listen)}, "
                          f"connect {list(settings.connect)}): {zenoh_message(exc)}") from None


class RouterWatch:
    """Warns when the link to a router (or, in client mode, to whatever the session connects to) goes and comes
    back: one per session. Zenoh reconnects by itself; peers coming and going (subscribers) are normal and not
    reported."""

    def __init__(self, session: zenoh.Session, settings: ZenohSettings) -> None:
        self.settings = settings
        self._lost_link = False
        self.listener = session.info.declare_transport_events_listener(self._on_transport_event, history=False)

    def _on_transport_event(self, event: zenoh.TransportEvent) -> None:
        if self.settings.mode != "client" and event.transport.whatami != zenoh.WhatAmI.ROUTER:
            return
        if event.kind == zenoh.SampleKind.DELETE:
            self._lost_link = True
            log.warning("zenoh: lost the router %s; zenoh keeps reconnecting to %s", event.transport.zid,
                        list(self.settings.connect))
        elif self._lost_link:
            self._lost_link = False
            log.warning("zenoh: reconnected to %s", event.transport.zid)


class ZenohTelemetry:
    """One vehicle's Zenoh plane: publishers, liveliness token and the state/params queryables, on a session of
    its own or on one shared by the vehicles of a process (uvsitl.links.zenoh_sessions)."""

    def __init__(self, settings: ZenohSettings, session: zenoh.Session | None = None,
                 released: Callable[[], None] | None = None, handoff: Handoff | None = None):
        """Open a session (ConfigError if Zenoh refuses the endpoints or no router answers) and declare; given
        a session (shared: its owner watches and closes it, told by released() when this plane is closed), only
        declare. handoff: a publisher thread shared by a process's vehicles (default: one of its own)."""
        self.settings = settings
        self.keys = Keys(settings.prefix)
        self._rate = SimRate(settings.rate_hz)
        self._truth_rate = SimRate(settings.rate_hz)
        self._lock = threading.Lock()
        self._latest: dict | None = None
        self._params: dict[str, float] = {}
        self._closed = False
        self._released = released
        self._shared_handoff = handoff
        self._owns_session = session is None
        self._session = open_session(settings) if session is None else session
        try:
            self._declare(self._session)
        except zenoh.ZError as exc:
            if self._owns_session:
                self._session.close()  # an open session left behind can hang the process at exit
            raise ConfigError(f"zenoh: cannot declare under {settings.prefix!r}: {zenoh_message(exc)}") from None
        self._endpoints = self._bound_endpoints() if self._owns_session else list(settings.listen or settings.connect)
        info = self._session.info
        if (self._owns_session and settings.mode == "peer" and settings.connect and not info.peers_zid()
                and not info.routers_zid()):
            log.warning("zenoh: none of %s reachable yet; zenoh keeps trying", list(settings.connect))
        self._handoff = own_lane("zenoh publisher", self._put, log, shared=handoff)

    def _declare(self, s: zenoh.Session) -> None:
        """Publishers (JSON; plans and events reliable even under congestion), queryables, the token, and on a
        session of its own the router's watch."""
        block = zenoh.CongestionControl.BLOCK
        self._publishers = {
            "telemetry": s.declare_publisher(self.keys.telemetry, encoding=_JSON),
            "plan": s.declare_publisher(self.keys.plan, encoding=_JSON, congestion_control=block),
            "event": s.declare_publisher(self.keys.event, encoding=_JSON, congestion_control=block),
        }
        self._mavlink_publishers: dict[str, zenoh.Publisher] = {}
        telemetry = self._publishers["telemetry"]
        self._telemetry_wanted = telemetry.matching_status.matching  # a subscriber takes the snapshots
        self._declared = [
            s.declare_queryable(self.keys.state, self._answer_state),
            s.declare_queryable(self.keys.params, self._answer_params),
            s.liveliness().declare_token(self.keys.prefix),
            telemetry.declare_matching_listener(self._on_telemetry_matching),
        ]
        if self._owns_session:
            self._declared.append(RouterWatch(s, self.settings).listener)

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
        """The MAVLink link over this session (uvsitl.links.zenoh_mavlink) when zenoh.mavlink is on, else None;
        its drops are counted in dropped (the UDP transport's counters)."""
        s = self.settings
        if not s.mavlink:
            return None
        try:
            return ZenohMavlink(self._session, MavlinkKeys(s.mavlink_prefix), s.sysid, signing, dropped,
                                self._shared_handoff)
        except zenoh.ZError as exc:
            raise ConfigError(f"zenoh: cannot declare the MAVLink keys under {s.mavlink_prefix!r}: "
                              f"{zenoh_message(exc)}") from None

    def mavlink_url(self) -> str | None:
        """The uvgcs --connect URL of the MAVLink link (zenoh:ENDPOINT[?prefix=P]) on the first endpoint
        (None when the session has none: multicast scouting only)."""
        return ZenohTarget(self._endpoints[0], self.settings.mavlink_prefix).url if self._endpoints else None

    def publish_telemetry(self, snapshot: dict) -> None:
        """Keep snapshot for <prefix>/state and publish it when due at rate_hz of snapshot["time_s"], if a
        subscriber takes <prefix>/telemetry (Zenoh's matching listener says so): a put nobody receives costs the
        publisher thread its JSON and Zenoh's routing, at every look of an idle fleet's vehicles."""
        with self._lock:
            self._latest = snapshot
        if self._rate.due(snapshot["time_s"]) and self._telemetry_wanted:
            self._handoff.put("telemetry", snapshot)

    def _on_telemetry_matching(self, status: zenoh.MatchingStatus) -> None:
        """Zenoh's callback: a subscriber to <prefix>/telemetry came, or the last one went."""
        self._telemetry_wanted = status.matching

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
        """Publish what is queued, then withdraw the token and close the session, or on a shared one every
        declaration; safe to call twice."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
        self._handoff.close()
        for entity in self._declared:
            entity.undeclare()
        if self._owns_session:
            self._session.close()
            return
        for pub in (*self._publishers.values(), *self._mavlink_publishers.values()):
            pub.undeclare()
        if self._released is not None:
            self._released()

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
