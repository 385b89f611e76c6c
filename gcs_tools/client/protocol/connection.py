"""The link to one vehicle on pymavlink: what the Vehicle's protocols (commands, missions, params) work over.

A receiver thread keeps the latest telemetry, the STATUSTEXTs and the vehicle clock current and queues
every message for the waits (each has a timeout and notices a lost link), which run in the caller's
thread, as do the listeners; a heartbeat thread sends the GCS heartbeat the vehicle needs to arm and to
keep its GCS failsafe quiet, at a rate that follows the vehicle's clock (clock.TimeScale).
"""

from __future__ import annotations

import queue
import threading
import time
from collections.abc import Callable, Iterable

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from gcs_tools.client.link import open_link
from gcs_tools.client.protocol.ardusub import is_armed, is_vehicle_heartbeat
from gcs_tools.client.protocol.clock import TimeScale, heartbeat_hz
from gcs_tools.client.protocol.errors import LinkLost, VehicleError, VehicleTimeout
from gcs_tools.client.protocol.statustext import StatusText, append_statustext, reasons, said, said_near

INBOX_SIZE = 100_000  # queued messages kept while nobody waits (tens of seconds of a fast SITL)
DISARM_REASON_WINDOW_S = 3.0  # vehicle s of STATUSTEXTs before a disarm that may say why (a failsafe's)


class Connection:
    """An open link to one vehicle, its first HEARTBEAT seen (it picks the target unless target_system is
    given); close() stops the threads and the socket. Options as Vehicle's."""

    def __init__(self, url: str, *, heartbeat_timeout_s: float, link_timeout_s: float, heartbeat_hz: float | None,
                 source_system: int, source_component: int, target_system: int | None):
        self.url = url
        self.link_timeout_s = link_timeout_s
        self.target_system = target_system
        self.target_component = mavlink2.MAV_COMP_ID_AUTOPILOT1
        self.telemetry: dict[str, object] = {}
        self.statustexts: list[StatusText] = []
        self.listeners: list[Callable[[object], None]] = []
        self.time_s: float | None = None
        self.clock = TimeScale()
        try:
            self.conn = open_link(url, source_system, source_component)
        except (OSError, ValueError) as exc:
            raise VehicleError(f"cannot open {url}", str(exc)) from None
        self._send_lock = threading.Lock()
        self._closed = threading.Event()
        self._inbox: queue.Queue = queue.Queue(maxsize=INBOX_SIZE)
        self._last_rx = time.monotonic()
        self._fixed_heartbeat_hz = heartbeat_hz
        self._threads = [threading.Thread(target=self._receive_loop, name="gcs-receive", daemon=True),
                         threading.Thread(target=self._heartbeat_loop, name="gcs-heartbeat", daemon=True)]
        for thread in self._threads:
            thread.start()
        try:
            self.wait_heartbeat(heartbeat_timeout_s)
            self._wait_time_scale(0.5)
        except BaseException:
            self.close()
            raise

    def _wait_time_scale(self, timeout_s: float) -> None:
        """Give the receiver a moment to measure the vehicle's clock rate, so heartbeats keep up before arming."""
        deadline = time.monotonic() + timeout_s
        while not self.clock.measured and time.monotonic() < deadline:
            time.sleep(0.01)

    def close(self) -> None:
        """Stop the threads and close the socket (idempotent)."""
        if self._closed.is_set():
            return
        self._closed.set()
        for thread in self._threads:
            thread.join(timeout=2.0)
        self.conn.close()

    # -- the threads ------------------------------------------------------------------------------
    def _heartbeat_loop(self) -> None:
        while not self._closed.is_set():
            sent = time.monotonic()
            try:
                self.send("heartbeat_send", mavlink2.MAV_TYPE_GCS, mavlink2.MAV_AUTOPILOT_INVALID, 0, 0,
                          mavlink2.MAV_STATE_ACTIVE)
            except OSError:
                pass  # the next beat retries; a dead link shows up as LinkLost in the waits
            # short naps so a newly measured time scale takes effect at once
            while not self._closed.is_set():
                remaining = sent + 1.0 / heartbeat_hz(self.clock, self._fixed_heartbeat_hz) - time.monotonic()
                if remaining <= 0:
                    break
                self._closed.wait(min(remaining, 0.05))

    def _receive_loop(self) -> None:
        while not self._closed.is_set():
            try:
                msg = self.conn.recv_match(blocking=True, timeout=0.1)
            except OSError:
                msg = None  # e.g. ICMP port unreachable while the vehicle is not up yet
            if not self._accept(msg):
                continue
            self._record(msg)
            try:
                self._inbox.put_nowait(msg)
            except queue.Full:  # nobody is waiting: drop the oldest
                self._inbox.get_nowait()
                self._inbox.put_nowait(msg)

    def _accept(self, msg) -> bool:
        """From our vehicle? Before first contact only a vehicle HEARTBEAT, which picks the target."""
        if msg is None or msg.get_type() == "BAD_DATA":
            return False
        if self.target_system is None:
            if msg.get_type() != "HEARTBEAT" or not is_vehicle_heartbeat(msg):
                return False
            self.target_system, self.target_component = msg.get_srcSystem(), msg.get_srcComponent()
        return msg.get_srcSystem() == self.target_system

    def _record(self, msg) -> None:
        """Receiver thread: latest telemetry, vehicle clock, time scale and STATUSTEXTs."""
        self._last_rx = time.monotonic()
        kind = msg.get_type()
        if kind != "HEARTBEAT" or msg.get_srcComponent() == self.target_component:
            self.telemetry[kind] = msg
        boot_ms = getattr(msg, "time_boot_ms", None)
        if boot_ms is not None:
            self.time_s = boot_ms / 1000.0
            self.clock.observe(self._last_rx, self.time_s)
        if kind == "STATUSTEXT":
            append_statustext(self.statustexts, msg, self.time_s)
        msg.vehicle_time_s = self.time_s  # when it came, on the vehicle's clock (a HEARTBEAT has no time of its own)

    # -- sending ----------------------------------------------------------------------------------
    def send(self, method: str, *args, **kwargs) -> None:
        """Call one of pymavlink's *_send methods (under the lock the heartbeat thread shares)."""
        with self._send_lock:
            getattr(self.conn.mav, method)(*args, **kwargs)

    def send_to_vehicle(self, method: str, *args) -> None:
        """send() a message addressed to the vehicle: target system and component go first."""
        self.send(method, self.target_system, self.target_component, *args)

    # -- receiving --------------------------------------------------------------------------------
    @property
    def heartbeat(self):
        """The vehicle autopilot's latest HEARTBEAT."""
        return self.telemetry.get("HEARTBEAT")

    def poll(self, timeout_s: float = 0.0):
        """The next queued message from the vehicle, after the listeners saw it (None if none within timeout_s)."""
        try:
            msg = self._inbox.get(timeout=timeout_s) if timeout_s > 0 else self._inbox.get_nowait()
        except queue.Empty:
            return None
        for listener in self.listeners:
            listener(msg)
        return msg

    def wait_for(self, types: str | Iterable[str], timeout_s: float, predicate: Callable[[object], bool] | None = None,
                 what: str | None = None, while_armed: bool = False):
        """The next message of one of types satisfying predicate; VehicleTimeout or LinkLost otherwise.

        The link counts as lost only after first contact (the first vehicle HEARTBEAT). while_armed: a
        heartbeat saying disarmed (a failsafe, a pilot) ends the wait with VehicleError and the vehicle's words.
        """
        wanted = {types} if isinstance(types, str) else set(types)
        start = len(self.statustexts)
        deadline = time.monotonic() + timeout_s
        while True:
            now = time.monotonic()
            if self.target_system is not None and now - self._last_rx > self.link_timeout_s:
                raise LinkLost(f"link lost: nothing heard from the vehicle for {self.link_timeout_s:g} s")
            if now >= deadline:
                what = what or " or ".join(sorted(wanted))
                raise VehicleTimeout(f"timed out after {timeout_s:g} s waiting for {what}")
            msg = self.poll(min(deadline - now, 0.2))
            if msg is None:
                continue
            if while_armed and msg.get_type() == "HEARTBEAT" and self._disarmed(msg):
                raise VehicleError(f"vehicle disarmed while waiting for {what or ' or '.join(sorted(wanted))}",
                                   said_near(self.statustexts, start, getattr(msg, "vehicle_time_s", None),
                                             DISARM_REASON_WINDOW_S))
            if msg.get_type() in wanted and (predicate is None or predicate(msg)):
                return msg

    def _disarmed(self, heartbeat) -> bool:
        return heartbeat.get_srcComponent() == self.target_component and not is_armed(heartbeat)

    def wait_heartbeat(self, timeout_s: float = 10.0):
        """The vehicle's next HEARTBEAT; the first one also picks the target system and component."""
        return self.wait_for("HEARTBEAT", timeout_s, is_vehicle_heartbeat, what=f"a vehicle heartbeat on {self.url}")

    def wait_heartbeat_until(self, check: Callable[[object], bool], timeout_s: float, what: str) -> None:
        """Return once the autopilot's heartbeat satisfies check (the latest one, or one within timeout_s)."""
        if self.heartbeat is not None and check(self.heartbeat):
            return
        self.wait_for("HEARTBEAT", timeout_s, lambda m: m.get_srcComponent() == self.target_component and check(m),
                      what=what)

    def reason_since(self, index: int, wait_s: float = 0.5) -> str:
        """Why the vehicle refused: what it said since statustexts[index] at WARNING or worse, waiting up to wait_s
        for such a STATUSTEXT, which ArduPilot queues behind the ack it sends at once; without one, all it said
        (a mode change's plan and arrival lines may come first and are no reason)."""
        deadline = time.monotonic() + wait_s
        while not reasons(self.statustexts[index:]) and time.monotonic() < deadline:
            self.poll(deadline - time.monotonic())
        return said(reasons(self.statustexts[index:]) or self.statustexts[index:])
