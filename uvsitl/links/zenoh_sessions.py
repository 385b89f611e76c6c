"""Zenoh sessions shared by the vehicles of one process (a fleet's): one per way of reaching the network.

Every vehicle's keys are under its own prefix (uvsitl/<sysid>, and MAVLink over Zenoh under its namespace), so
vehicles that only connect (a client of the fleet's router, a peer without listen endpoints) can declare them all
on one session: one set of Zenoh threads and one connection for the process instead of one per vehicle. A vehicle
whose settings listen on endpoints of its own gets a session and publisher threads of its own, as `uvsitl run`
would; the publishers of the vehicles on shared sessions share one publisher thread (uvsitl.links.handoff).
"""

from __future__ import annotations

import logging

import zenoh

from uvsitl.links.handoff import Handoff
from uvsitl.links.zenoh_settings import ZenohSettings
from uvsitl.links.zenoh_telemetry import RouterWatch, ZenohTelemetry, open_session

log = logging.getLogger("uvsitl.zenoh")
SessionKey = tuple  # what a session is opened from: mode, connect endpoints, scouting, config file, timeout


def session_key(settings: ZenohSettings) -> SessionKey:
    """The settings that make a session, apart from each vehicle's own keys."""
    return (settings.mode, settings.connect, settings.multicast, settings.config_file, settings.connect_timeout_s)


class SessionPool:
    """The sessions of one process, each opened at a vehicle's first need (with its router's watch) and closed
    when its last vehicle's plane closes; a session adopted from its owner (the fleet's own router) is shared as
    well, and left to the owner to close."""

    def __init__(self) -> None:
        self._sessions: dict[SessionKey, zenoh.Session] = {}
        self._owned: dict[SessionKey, RouterWatch] = {}
        self._users: dict[SessionKey, int] = {}
        self._handoff: Handoff | None = None  # the publisher thread of every vehicle's planes, from the first

    def adopt(self, settings: ZenohSettings, session: zenoh.Session) -> None:
        """Serve the vehicles of settings' kind from session (its owner closes it)."""
        self._sessions[session_key(settings)] = session

    def telemetry(self, settings: ZenohSettings) -> ZenohTelemetry:
        """The Zenoh plane of one vehicle: on a shared session and the shared publisher thread unless its settings
        listen (ConfigError as ZenohTelemetry's). A listening vehicle's ground stations come to it alone: on a
        thread shared with the rest of the process, the frames it owes them (every one of them, JSON-encoded, with
        MAVLink over Zenoh) queued behind everyone's and, under load, were dropped when the queue filled, a
        COMMAND_ACK among them."""
        if settings.listen:
            return ZenohTelemetry(settings)
        if self._handoff is None:
            self._handoff = Handoff("zenoh publisher", log)
        key = session_key(settings)
        session = self._sessions.get(key)
        if session is None:
            session = self._sessions[key] = open_session(settings)
            self._owned[key] = RouterWatch(session, settings)
        self._users[key] = self._users.get(key, 0) + 1
        try:
            return ZenohTelemetry(settings, session, released=lambda: self._release(key), handoff=self._handoff)
        except BaseException:
            self._release(key)
            raise

    def _release(self, key: SessionKey) -> None:
        """One vehicle less on the session of key: the last one out closes a session the pool opened."""
        self._users[key] -= 1
        if self._users[key] == 0 and key in self._owned:
            self._owned.pop(key).listener.undeclare()
            self._sessions.pop(key).close()

    def close(self) -> None:
        """Stop the publisher thread and close the sessions this pool opened that are still open (after every
        vehicle closed its plane)."""
        if self._handoff is not None:
            self._handoff.close()
            self._handoff = None
        for key, watch in self._owned.items():
            watch.listener.undeclare()
            self._sessions[key].close()
        self._owned.clear()
        self._sessions.clear()
        self._users.clear()
