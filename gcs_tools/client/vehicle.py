"""A ground-station client of an ArduSub(-compatible) vehicle on pymavlink: uvsitl or a real sub.

A receiver thread keeps the latest telemetry, the STATUSTEXTs and the link clock current and queues
every message for the waits (each has a timeout and notices a lost link), which run in the caller's
thread, as do the listeners; a heartbeat thread sends the GCS heartbeat the vehicle needs to arm and to
keep its GCS failsafe quiet. Depth is positive down here; MAVLink's altitude (-depth) appears only at the boundary.
"""

from __future__ import annotations

import math
import queue
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from gcs_tools.errors import GcsError
from gcs_tools.client.link import open_link
from gcs_tools.client.mission_item import HOME_ITEM, MissionItem

DEFAULT_URL = "udpout:127.0.0.1:14551"
FORCE_ARM_MAGIC = 21196
HEARTBEAT_VEHICLE_HZ = 2.0  # twice ArduPilot's 1 Hz, so a busy host never lets FS_GCS_TIMEOUT lapse
INBOX_SIZE = 100_000  # queued messages kept while nobody waits (tens of seconds of a fast SITL)
# ArduSub mode numbers (ArduSub/mode.h); pymavlink's mode_mapping_sub stops at MANUAL.
ARDUSUB_MODES: dict[str, int] = {
    "STABILIZE": 0, "ACRO": 1, "ALT_HOLD": 2, "AUTO": 3, "GUIDED": 4, "CIRCLE": 7, "SURFACE": 9,
    "POSHOLD": 16, "MANUAL": 19, "MOTOR_DETECT": 20, "SURFTRAK": 21,
}
MODE_NAMES: dict[int, str] = {number: name for name, number in ARDUSUB_MODES.items()}


class VehicleError(GcsError):
    """The vehicle did not do what was asked; ``reason`` is what it said (ack result, STATUSTEXT)."""

    def __init__(self, message: str, reason: str = ""):
        super().__init__(f"{message}: {reason}" if reason else message)
        self.reason = reason


class VehicleTimeout(VehicleError):
    """A wait ran out of time while the link was alive."""


class LinkLost(VehicleError):
    """Nothing heard from the vehicle for longer than the link timeout."""


class CommandRefused(VehicleError):
    """A COMMAND_ACK other than ACCEPTED; ``result`` is its MAV_RESULT name."""

    def __init__(self, message: str, result: str, reason: str = ""):
        super().__init__(message, "; ".join(r for r in (result, reason) if r))
        self.result = result


class MissionRefused(VehicleError):
    """A MISSION_ACK other than ACCEPTED, or a mission transfer that stalled."""


class ParamError(VehicleError):
    """An unknown parameter, or a PARAM_SET the vehicle did not take."""


@dataclass(frozen=True)
class StatusText:
    """One STATUSTEXT: vehicle time (s since boot, None if not yet known), MAV_SEVERITY and text."""

    time_s: float | None
    severity: int
    text: str

    @property
    def severity_name(self) -> str:
        return mavlink2.enums["MAV_SEVERITY"][self.severity].name.removeprefix("MAV_SEVERITY_")


@dataclass(frozen=True)
class DepthState:
    """Depth (m, positive down) and vertical velocity (m/s, positive down) at vehicle time (s since boot)."""

    time_s: float
    depth_m: float
    velocity_mps: float


def depth_state(msg) -> DepthState:
    """DepthState of a GLOBAL_POSITION_INT (relative_alt is -depth in mm, vz positive down in cm/s)."""
    return DepthState(msg.time_boot_ms / 1000.0, -msg.relative_alt / 1000.0, msg.vz / 100.0)


def is_vehicle_heartbeat(msg) -> bool:
    """A HEARTBEAT from a vehicle's autopilot (not from another ground station)."""
    return msg.type != mavlink2.MAV_TYPE_GCS and msg.autopilot != mavlink2.MAV_AUTOPILOT_INVALID


def mode_name(custom_mode: int) -> str:
    """ArduSub's name of a mode number (the number itself when unknown)."""
    return MODE_NAMES.get(custom_mode, str(custom_mode))


def _enum_name(enum: str, value: int, prefix: str) -> str:
    entry = mavlink2.enums[enum].get(value)
    return entry.name.removeprefix(prefix) if entry else str(value)


def message_id(name_or_id: str | int) -> int:
    """The MAVLink message id of a name such as "GLOBAL_POSITION_INT" (ints pass through)."""
    if isinstance(name_or_id, int):
        return name_or_id
    msg_id = getattr(mavlink2, f"MAVLINK_MSG_ID_{name_or_id.upper()}", None)
    if msg_id is None:
        raise VehicleError(f"unknown MAVLink message {name_or_id!r}")
    return msg_id


class Vehicle:
    """A connection to one vehicle; use as a context manager so the heartbeat thread and socket close.

    heartbeat_hz: GCS heartbeat rate in wall-clock Hz; None (default) sends 2 Hz of vehicle time, so a
    SITL running S times faster than real time still sees 2 Hz (the rate follows the measured ratio of
    vehicle to wall time, never below 2 Hz). link_timeout_s: wall seconds of silence that mean the link
    is lost.
    """

    def __init__(self, url: str = DEFAULT_URL, *, heartbeat_timeout_s: float = 10.0, link_timeout_s: float = 5.0,
                 heartbeat_hz: float | None = None, source_system: int = 255,
                 source_component: int = mavlink2.MAV_COMP_ID_MISSIONPLANNER, target_system: int | None = None):
        self.url = url
        self.link_timeout_s = link_timeout_s
        self.target_system = target_system
        self.target_component = mavlink2.MAV_COMP_ID_AUTOPILOT1
        self.telemetry: dict[str, object] = {}
        self.statustexts: list[StatusText] = []
        self.listeners: list[Callable[[object], None]] = []
        self.time_s: float | None = None
        try:
            self.conn = open_link(url, source_system, source_component)
        except (OSError, ValueError) as exc:
            raise VehicleError(f"cannot open {url}", str(exc)) from None
        self._send_lock = threading.Lock()
        self._closed = threading.Event()
        self._inbox: queue.Queue = queue.Queue(maxsize=INBOX_SIZE)
        self._last_rx = time.monotonic()
        self._fixed_heartbeat_hz = heartbeat_hz
        self.time_scale = 1.0  # measured vehicle seconds per wall second
        self._scale_measured = False
        self._clock_ref: tuple[float, float] | None = None  # (wall s, vehicle s) the next estimate starts from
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
        while not self._scale_measured and time.monotonic() < deadline:
            time.sleep(0.01)

    # -- lifetime ---------------------------------------------------------------------------------
    def close(self) -> None:
        """Stop the threads and close the socket (idempotent)."""
        if self._closed.is_set():
            return
        self._closed.set()
        for thread in self._threads:
            thread.join(timeout=2.0)
        self.conn.close()

    def __enter__(self) -> "Vehicle":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _heartbeat_loop(self) -> None:
        while not self._closed.is_set():
            sent = time.monotonic()
            try:
                self._send("heartbeat_send", mavlink2.MAV_TYPE_GCS, mavlink2.MAV_AUTOPILOT_INVALID, 0, 0,
                           mavlink2.MAV_STATE_ACTIVE)
            except OSError:
                pass  # the next beat retries; a dead link shows up as LinkLost in the waits
            # short naps so a newly measured time scale takes effect at once
            while not self._closed.is_set():
                remaining = sent + 1.0 / self._heartbeat_hz() - time.monotonic()
                if remaining <= 0:
                    break
                self._closed.wait(min(remaining, 0.05))

    def _heartbeat_hz(self) -> float:
        """Wall-clock heartbeat rate: fixed, or 2 Hz of vehicle time (20 Hz until the clock rate is known)."""
        if self._fixed_heartbeat_hz:
            return self._fixed_heartbeat_hz
        return HEARTBEAT_VEHICLE_HZ * self.time_scale if self._scale_measured else 20.0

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

    def _send(self, method: str, *args, **kwargs) -> None:
        with self._send_lock:
            getattr(self.conn.mav, method)(*args, **kwargs)

    # -- receiving --------------------------------------------------------------------------------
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
            self._measure_time_scale(self._last_rx, self.time_s)
        if kind == "STATUSTEXT":
            self._record_statustext(msg)
        msg.vehicle_time_s = self.time_s  # when it came, on the vehicle's clock (a HEARTBEAT has no time of its own)

    def _measure_time_scale(self, wall_s: float, vehicle_s: float) -> None:
        """Update time_scale from the vehicle clock (clamped 1..1000): first over 0.1 s of wall time, so a fast
        SITL gets fast heartbeats at once, then over 0.5 s windows."""
        if self._clock_ref is None or vehicle_s < self._clock_ref[1]:
            self._clock_ref = (wall_s, vehicle_s)
            return
        wall0, vehicle0 = self._clock_ref
        if wall_s - wall0 >= (0.5 if self._scale_measured else 0.1):
            self.time_scale = min(max((vehicle_s - vehicle0) / (wall_s - wall0), 1.0), 1000.0)
            self._clock_ref = (wall_s, vehicle_s)
            self._scale_measured = True

    def _record_statustext(self, msg) -> None:
        text = msg.text if isinstance(msg.text, str) else msg.text.decode(errors="replace")
        previous = self.statustexts[-1] if self.statustexts else None
        if getattr(msg, "id", 0) and getattr(msg, "chunk_seq", 0) and previous is not None:
            self.statustexts[-1] = StatusText(previous.time_s, previous.severity, previous.text + text)
        else:
            self.statustexts.append(StatusText(self.time_s, msg.severity, text))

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
                                   self._reason_near(msg, start))
            if msg.get_type() in wanted and (predicate is None or predicate(msg)):
                return msg

    def _reason_near(self, msg, start: int, window_s: float = 3.0) -> str:
        """What the vehicle said since statustexts[start] or in the window_s of vehicle time before msg."""
        received_s = getattr(msg, "vehicle_time_s", None)

        def near(index: int, text: StatusText) -> bool:
            recent = received_s is not None and text.time_s is not None and text.time_s >= received_s - window_s
            return index >= start or recent

        return "; ".join(t.text for i, t in enumerate(self.statustexts) if near(i, t))

    def _disarmed(self, heartbeat) -> bool:
        return (heartbeat.get_srcComponent() == self.target_component
                and not heartbeat.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED)

    def wait_heartbeat(self, timeout_s: float = 10.0):
        """The vehicle's next HEARTBEAT; the first one also picks the target system and component."""
        return self.wait_for("HEARTBEAT", timeout_s, is_vehicle_heartbeat, what=f"a vehicle heartbeat on {self.url}")

    def texts_since(self, index: int) -> list[StatusText]:
        """STATUSTEXTs received after the first ``index`` ones."""
        return self.statustexts[index:]

    def _reason_since(self, index: int, wait_s: float = 0.5) -> str:
        """What the vehicle said since statustexts[index], waiting briefly for a STATUSTEXT that lags the ack."""
        deadline = time.monotonic() + wait_s
        while len(self.statustexts) <= index and time.monotonic() < deadline:
            self.poll(deadline - time.monotonic())
        return "; ".join(t.text for t in self.texts_since(index))

    # -- state ------------------------------------------------------------------------------------
    @property
    def heartbeat(self):
        return self.telemetry.get("HEARTBEAT")

    @property
    def armed(self) -> bool:
        hb = self.heartbeat
        return bool(hb and hb.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED)

    @property
    def mode(self) -> str:
        hb = self.heartbeat
        return mode_name(hb.custom_mode) if hb else "UNKNOWN"

    def depth(self) -> DepthState | None:
        """The latest depth and vertical velocity (from GLOBAL_POSITION_INT), None before the first one."""
        msg = self.telemetry.get("GLOBAL_POSITION_INT")
        return depth_state(msg) if msg is not None else None

    def energy_consumed_j(self) -> float | None:
        """Energy drawn from the battery since boot (J, BATTERY_STATUS.energy_consumed in hJ); None if unknown."""
        msg = self.telemetry.get("BATTERY_STATUS")
        if msg is None or msg.energy_consumed < 0:
            return None
        return msg.energy_consumed * 100.0

    # -- commands ---------------------------------------------------------------------------------
    def _command(self, send: Callable[[int], None], command: int, timeout_s: float, retries: int) -> None:
        name = _enum_name("MAV_CMD", command, "MAV_CMD_")
        start = len(self.statustexts)
        for attempt in range(retries):
            send(attempt)
            try:
                ack = self.wait_for("COMMAND_ACK", timeout_s, lambda m: m.command == command,
                                    what=f"the COMMAND_ACK of {name}")
                while ack.result == mavlink2.MAV_RESULT_IN_PROGRESS:
                    ack = self.wait_for("COMMAND_ACK", timeout_s, lambda m: m.command == command,
                                        what=f"the COMMAND_ACK of {name}")
            except VehicleTimeout:
                if attempt + 1 < retries:
                    continue
                raise
            if ack.result == mavlink2.MAV_RESULT_ACCEPTED:
                return
            result = _enum_name("MAV_RESULT", ack.result, "MAV_RESULT_")
            raise CommandRefused(f"{name} refused", result, self._reason_since(start))

    def command_long(self, command: int, *params: float, timeout_s: float = 3.0, retries: int = 2) -> None:
        """Send a COMMAND_LONG (retried with rising confirmation) and wait for an ACCEPTED COMMAND_ACK."""
        p = [float(x) for x in params] + [0.0] * (7 - len(params))
        self._command(lambda confirmation: self._send("command_long_send", self.target_system,
                                                      self.target_component, command, confirmation, *p),
                      command, timeout_s, retries)

    def command_int(self, command: int, frame: int, params: Sequence[float] = (), x: int = 0, y: int = 0,
                    z: float = 0.0, timeout_s: float = 3.0, retries: int = 2) -> None:
        """Send a COMMAND_INT and wait for an ACCEPTED COMMAND_ACK."""
        p = [float(v) for v in params] + [0.0] * (4 - len(params))
        self._command(lambda _: self._send("command_int_send", self.target_system, self.target_component, frame,
                                           command, 0, 0, *p, x, y, z),
                      command, timeout_s, retries)

    def _wait_heartbeat_until(self, check: Callable[[object], bool], timeout_s: float, what: str) -> None:
        if self.heartbeat is not None and check(self.heartbeat):
            return
        self.wait_for("HEARTBEAT", timeout_s, lambda m: m.get_srcComponent() == self.target_component and check(m),
                      what=what)

    def arm(self, force: bool = False, timeout_s: float = 10.0) -> None:
        """Arm the motors (force skips the pre-arm checks, 21196) and wait until the heartbeat says armed."""
        self.command_long(mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 1, FORCE_ARM_MAGIC if force else 0)
        self._wait_heartbeat_until(lambda m: m.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED, timeout_s, "armed")

    def disarm(self, force: bool = False, timeout_s: float = 10.0) -> None:
        """Disarm the motors and wait until the heartbeat says disarmed."""
        self.command_long(mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 0, FORCE_ARM_MAGIC if force else 0)
        self._wait_heartbeat_until(lambda m: not m.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED, timeout_s,
                                   "disarmed")

    def set_mode(self, name: str, timeout_s: float = 10.0) -> None:
        """Switch to an ArduSub mode by name (DO_SET_MODE) and wait until the heartbeat shows it."""
        number = ARDUSUB_MODES.get(name.upper())
        if number is None:
            raise VehicleError(f"unknown mode {name!r}; ArduSub modes: {', '.join(ARDUSUB_MODES)}")
        self.command_long(mavlink2.MAV_CMD_DO_SET_MODE, mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, number)
        self._wait_heartbeat_until(lambda m: m.custom_mode == number, timeout_s, f"mode {name.upper()}")

    def goto_depth(self, depth_m: float) -> None:
        """Set a new depth goal in GUIDED (DO_REPOSITION, altitude -depth, current horizontal position).

        The vehicle plans the dive from its current state; a refusal raises CommandRefused with its reason.
        """
        if not math.isfinite(depth_m):
            raise VehicleError(f"depth must be a finite number, not {depth_m!r}")
        self.command_int(mavlink2.MAV_CMD_DO_REPOSITION, mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                         (-1.0, 0.0, 0.0, math.nan), z=-float(depth_m))

    def wait_arrival(self, depth_m: float, timeout_s: float, tolerance_m: float = 0.1,
                     progress: Callable[[DepthState], None] | None = None) -> DepthState:
        """Wait until the depth is within tolerance_m of depth_m; progress(state) on each depth update.

        VehicleError if the vehicle disarms meanwhile (e.g. a failsafe), with what it said."""
        def arrived(msg) -> bool:
            state = depth_state(msg)
            if progress is not None:
                progress(state)
            return abs(state.depth_m - depth_m) <= tolerance_m

        msg = self.wait_for("GLOBAL_POSITION_INT", timeout_s, arrived, what=f"arrival at {depth_m:g} m",
                            while_armed=True)
        return depth_state(msg)

    def wait_time(self, duration_s: float, timeout_s: float) -> None:
        """Wait until the vehicle's clock has advanced duration_s (s of simulated time on a SITL)."""
        start = None

        def elapsed(msg) -> bool:
            nonlocal start
            now = msg.time_boot_ms / 1000.0
            start = now if start is None else start
            return now - start >= duration_s

        self.wait_for("GLOBAL_POSITION_INT", timeout_s, elapsed, what=f"{duration_s:g} s of vehicle time")

    def set_message_interval(self, message: str | int, rate_hz: float) -> None:
        """Ask for one message at rate_hz (MAV_CMD_SET_MESSAGE_INTERVAL); 0 stops it."""
        interval_us = 1e6 / rate_hz if rate_hz > 0 else -1
        self.command_long(mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL, message_id(message), interval_us)

    # -- missions ---------------------------------------------------------------------------------
    def _mission_item_send(self, seq: int, item: MissionItem) -> None:
        self._send("mission_item_int_send", self.target_system, self.target_component, seq, item.frame,
                   item.command, 0, 1, item.param1, item.param2, item.param3, item.param4,
                   item.x, item.y, item.z, mavlink2.MAV_MISSION_TYPE_MISSION)

    def _mission_refused(self, what: str, ack, start: int) -> MissionRefused:
        result = _enum_name("MAV_MISSION_RESULT", ack.type, "MAV_MISSION_")
        reason = "; ".join(r for r in (result, self._reason_since(start)) if r)
        return MissionRefused(f"{what} refused", reason)

    def upload_mission(self, items: Sequence[MissionItem], timeout_s: float = 5.0, home: bool = True) -> None:
        """Upload a mission (MISSION_COUNT, then each item the vehicle requests, until MISSION_ACK).

        home: prepend ArduPilot's item 0 (home, which the vehicle never flies) so items start at seq 1.
        """
        sequence = [HOME_ITEM, *items] if home else list(items)
        start = len(self.statustexts)
        self._send("mission_count_send", self.target_system, self.target_component, len(sequence),
                   mavlink2.MAV_MISSION_TYPE_MISSION)
        while True:
            msg = self.wait_for(("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"), timeout_s,
                                what="the vehicle's next MISSION_REQUEST or MISSION_ACK")
            if msg.get_type() == "MISSION_ACK":
                if msg.type != mavlink2.MAV_MISSION_ACCEPTED:
                    raise self._mission_refused("mission upload", msg, start)
                return
            if not 0 <= msg.seq < len(sequence):
                raise MissionRefused("mission upload", f"vehicle asked for item {msg.seq} of {len(sequence)}")
            self._mission_item_send(msg.seq, sequence[msg.seq])

    def download_mission(self, timeout_s: float = 5.0, home: bool = True) -> list[MissionItem]:
        """Download the stored mission (MISSION_REQUEST_LIST, one MISSION_REQUEST_INT per item, MISSION_ACK).

        home: drop ArduPilot's item 0 (home), the inverse of upload_mission.
        """
        self._send("mission_request_list_send", self.target_system, self.target_component,
                   mavlink2.MAV_MISSION_TYPE_MISSION)
        count = self.wait_for("MISSION_COUNT", timeout_s).count
        items = []
        for seq in range(count):
            self._send("mission_request_int_send", self.target_system, self.target_component, seq,
                       mavlink2.MAV_MISSION_TYPE_MISSION)
            msg = self.wait_for("MISSION_ITEM_INT", timeout_s, lambda m: m.seq == seq, what=f"mission item {seq}")
            items.append(MissionItem(msg.command, msg.frame, msg.param1, msg.param2, msg.param3, msg.param4,
                                     msg.x, msg.y, msg.z))
        self._send("mission_ack_send", self.target_system, self.target_component, mavlink2.MAV_MISSION_ACCEPTED,
                   mavlink2.MAV_MISSION_TYPE_MISSION)
        return items[1:] if home and items else items

    def clear_mission(self, timeout_s: float = 5.0) -> None:
        """Delete the stored mission (MISSION_CLEAR_ALL) and wait for its MISSION_ACK."""
        start = len(self.statustexts)
        self._send("mission_clear_all_send", self.target_system, self.target_component,
                   mavlink2.MAV_MISSION_TYPE_MISSION)
        ack = self.wait_for("MISSION_ACK", timeout_s, what="the MISSION_ACK of MISSION_CLEAR_ALL")
        if ack.type != mavlink2.MAV_MISSION_ACCEPTED:
            raise self._mission_refused("mission clear", ack, start)

    def start_mission(self, timeout_s: float = 10.0) -> None:
        """Run the uploaded mission from its start (MAV_CMD_MISSION_START; the vehicle must be armed)."""
        self.command_long(mavlink2.MAV_CMD_MISSION_START, 0, 0)
        self._wait_heartbeat_until(lambda m: m.custom_mode == ARDUSUB_MODES["AUTO"], timeout_s, "mode AUTO")

    # -- parameters -------------------------------------------------------------------------------
    def get_param(self, name: str, timeout_s: float = 1.0, retries: int = 2) -> float:
        """The value of one parameter (PARAM_REQUEST_READ by name); ParamError if the vehicle lacks it."""
        for attempt in range(retries):
            self._send("param_request_read_send", self.target_system, self.target_component, name.encode(), -1)
            try:
                return self.wait_for("PARAM_VALUE", timeout_s, lambda m: m.param_id == name,
                                     what=f"parameter {name}").param_value
            except VehicleTimeout:
                if attempt + 1 == retries:
                    raise ParamError(f"no parameter {name} on the vehicle (no PARAM_VALUE within "
                                     f"{timeout_s * retries:g} s)") from None
        raise AssertionError("unreachable")

    def set_param(self, name: str, value: float, timeout_s: float = 3.0) -> float:
        """Set a parameter (PARAM_SET) and return the value the vehicle echoes; ParamError if it kept another."""
        start = len(self.statustexts)
        self._send("param_set_send", self.target_system, self.target_component, name.encode(), float(value),
                   mavlink2.MAV_PARAM_TYPE_REAL32)
        try:
            echoed = self.wait_for("PARAM_VALUE", timeout_s, lambda m: m.param_id == name,
                                   what=f"the PARAM_VALUE echo of {name}").param_value
        except VehicleTimeout:
            raise ParamError(f"no parameter {name} on the vehicle (no PARAM_VALUE echo)",
                             self._reason_since(start, 0.0)) from None
        if not math.isclose(echoed, float(value), rel_tol=1e-6, abs_tol=1e-6):
            raise ParamError(f"{name} = {value:g} refused, it stays {echoed:g}", self._reason_since(start))
        return echoed

    def list_params(self, timeout_s: float = 10.0) -> dict[str, float]:
        """Every parameter (PARAM_REQUEST_LIST, then PARAM_REQUEST_READ by index for any that got lost)."""
        self._send("param_request_list_send", self.target_system, self.target_component)
        values: dict[int, tuple[str, float]] = {}
        count = None
        deadline = time.monotonic() + timeout_s
        while count is None or len(values) < count:
            try:
                msg = self.wait_for("PARAM_VALUE", min(1.0, max(deadline - time.monotonic(), 0.01)),
                                    what="the parameter list")
            except VehicleTimeout:
                if time.monotonic() >= deadline or count is None:
                    raise VehicleTimeout(f"parameter list incomplete after {timeout_s:g} s: "
                                         f"{len(values)} of {count if count is not None else '?'}") from None
                for index in sorted(set(range(count)) - set(values)):
                    self._send("param_request_read_send", self.target_system, self.target_component, b"", index)
                continue
            count = msg.param_count
            if 0 <= msg.param_index < count:
                values[msg.param_index] = (msg.param_id, msg.param_value)
        return dict(values[i] for i in sorted(values))
