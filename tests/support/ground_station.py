"""Test helpers: a real `uvsitl run` (gcs_tools.simulator.launcher) and a bare pymavlink ground station.

The ground station is deliberately raw mavutil, so the tests see exactly what QGroundControl or
MAVProxy would: a heartbeat thread (MAV_TYPE_GCS, sysid 255) and explicit waits with timeouts.
"""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import ardupilotmega as mavlink2  # noqa: E402

from gcs_tools.client.link import open_link  # noqa: E402
from gcs_tools.simulator.fleet import FleetProcess, FleetVehicle  # noqa: E402
from gcs_tools.simulator.launcher import SitlProcess, mavlink_client_url  # noqa: E402

GUIDED, ALT_HOLD, AUTO, SURFACE, MANUAL, STABILIZE = 4, 2, 3, 9, 19, 0
# SET_POSITION_TARGET_*'s type_mask of a position target: x, y, z used, velocity, acceleration, yaw, yaw rate ignored
POSITION_MASK = 0b0000_1101_1111_1000


@contextmanager
def running(*args: str, speedup: float = 20.0, tlog=None,
            fleet: FleetProcess | None = None) -> Iterator[SitlProcess | FleetVehicle]:
    """A started `uvsitl run` on a free loopback port, no stream target, no Zenoh, or the same vehicle taken from
    fleet (the plugin's uvsitl_fleet); stopped afterwards (SIGINT, or the fleet's stop, whatever happened), and a
    clean exit (code 0) asserted when the block itself passed."""
    process = (fleet.add(list(args), speedup=speedup, tlog=tlog) if fleet is not None
               else SitlProcess(args=list(args), speedup=speedup, tlog=tlog).start())
    try:
        yield process
    except BaseException:
        process.stop()
        raise
    code = process.stop()
    assert code == 0, f"uvsitl run exited with code {code}: {list(process.output)[-5:]}"


def listening_station() -> tuple[mavutil.mavfile, str]:
    """A ground station listening on a free loopback port before the vehicle starts (QGroundControl's way, on
    the vehicle's --mavlink-out), and that --mavlink-out endpoint: it gets every frame from the vehicle's first
    tick on, the STATUSTEXTs of its boot among them. Gcs(station) talks back from it."""
    station = mavutil.mavlink_connection("udpin:127.0.0.1:0", source_system=255, source_component=190,
                                         dialect="ardupilotmega")
    return station, f"udp:127.0.0.1:{station.port.getsockname()[1]}"


def waypoints(depths_m: list[float], hold_s: float = 0.0) -> list[tuple[int, float, float, float]]:
    """Gcs.upload_mission's items for one NAV_WAYPOINT per depth (m), each held hold_s (s)."""
    return [(mavlink2.MAV_CMD_NAV_WAYPOINT, hold_s, 0.0, -d) for d in depths_m]


class Gcs:
    """A ground station on udpout to the vehicle (or on a given mavutil connection); heartbeats every
    heartbeat_s (wall) from a thread."""

    def __init__(self, sitl_or_url, sysid: int = 255, heartbeat_s: float = 0.05, heartbeats: bool = True):
        if isinstance(sitl_or_url, mavutil.mavfile):
            self.conn = sitl_or_url
        else:
            url = sitl_or_url if isinstance(sitl_or_url, str) else sitl_or_url.mavlink_url
            self.conn = open_link(url, sysid, 190)
        self.lock = threading.Lock()
        self.texts: list[str] = []
        self.heartbeat_s = heartbeat_s
        self.heartbeats = threading.Event()
        if heartbeats:
            self.heartbeats.set()
        self._closing = threading.Event()
        self._thread = threading.Thread(target=self._beat, daemon=True)
        self._thread.start()
        self.send(self._heartbeat())
        self.hb = self.wait("HEARTBEAT")
        self.target = self.hb.get_srcSystem()

    @staticmethod
    def _heartbeat():
        return mavlink2.MAVLink_heartbeat_message(mavlink2.MAV_TYPE_GCS, mavlink2.MAV_AUTOPILOT_INVALID, 0, 0,
                                                  mavlink2.MAV_STATE_ACTIVE, 3)

    def _beat(self) -> None:
        while not self._closing.wait(self.heartbeat_s):
            if self.heartbeats.is_set():
                self.send(self._heartbeat())

    def send(self, msg) -> None:
        with self.lock:
            self.conn.mav.send(msg)

    def _recv(self, timeout: float):
        """The next message, waited for up to timeout s (0: only one already received, read without blocking:
        pymavlink's timeout of 0 returns before reading any); every STATUSTEXT is also kept in self.texts,
        whatever the caller waits for."""
        msg = self.conn.recv_match(blocking=True, timeout=timeout) if timeout > 0 else self.conn.recv_match()
        if msg is not None and msg.get_type() == "STATUSTEXT":
            self.texts.append(msg.text)
        return msg

    def wait(self, type_: str | list[str], cond: Callable = lambda m: True, timeout: float = 10.0):
        """The next message of type_ for which cond holds. A streamed value is read this way, never as the
        first message after an event: on a slow machine that one may still be on its way to the condition.
        AssertionError on timeout, with the last message of type_ seen."""
        types = [type_] if isinstance(type_, str) else type_
        deadline, last = time.monotonic() + timeout, None
        while (left := deadline - time.monotonic()) > 0:
            msg = self._recv(min(0.2, left))
            if msg is not None and msg.get_type() in types:
                if cond(msg):
                    return msg
                last = msg
        raise AssertionError(f"no {types} meeting the condition within {timeout} s; last seen: {last}")

    def latest(self, type_: str, timeout: float = 10.0):
        """The newest message of type_ already received (the socket drained of what waits: the other types read
        meanwhile are dropped, but for the STATUSTEXTs kept in self.texts), else the next one: a value to act on at
        once, which a loaded host's backlog would otherwise hand over stale."""
        newest = None
        while (msg := self._recv(0.0)) is not None:
            if msg.get_type() == type_:
                newest = msg
        return newest if newest is not None else self.wait(type_, timeout=timeout)

    def wait_text(self, cond: Callable[[str], bool], timeout: float = 10.0) -> str:
        """The first STATUSTEXT since connecting for which cond holds, waiting up to timeout for it if none has
        come yet; AssertionError on timeout, with the last text seen."""
        return next((text for text in self.texts if cond(text)), None) or \
            self.wait("STATUSTEXT", lambda m: cond(m.text), timeout).text

    def collect(self, seconds: float, types=None) -> list:
        """Every message (of types) received during the next `seconds` wall seconds."""
        out = []
        deadline = time.monotonic() + seconds
        while (left := deadline - time.monotonic()) > 0:
            msg = self._recv(min(0.1, left))
            if msg is not None and (types is None or msg.get_type() in types):
                out.append(msg)
        return out

    def command(self, cmd: int, *params: float, timeout: float = 5.0, attempts: int = 1):
        """Send COMMAND_LONG and return its COMMAND_ACK; attempts > 1 resends (confirmation counting up)
        as ground stations do when a datagram may be lost, e.g. under a flood."""
        p = list(params) + [0.0] * (7 - len(params))
        for confirmation in range(attempts):
            self.send(mavlink2.MAVLink_command_long_message(self.target, 1, cmd, confirmation, *p))
            try:
                return self.wait("COMMAND_ACK", lambda m: m.command == cmd, timeout)
            except AssertionError:
                if confirmation == attempts - 1:
                    raise

    def arm(self) -> None:
        ack = self.command(mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        assert ack.result == mavlink2.MAV_RESULT_ACCEPTED, ack
        self.wait("HEARTBEAT", lambda m: m.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED)

    def set_mode(self, mode: int) -> None:
        ack = self.command(mavlink2.MAV_CMD_DO_SET_MODE, mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, mode)
        assert ack.result == mavlink2.MAV_RESULT_ACCEPTED, ack
        self.wait("HEARTBEAT", lambda m: m.custom_mode == mode)

    def goto_depth(self, depth_m: float) -> None:
        """A GUIDED depth goal as ArduSub flies it: SET_POSITION_TARGET_GLOBAL_INT at the vehicle's own lat/lon (its
        GLOBAL_POSITION_INT's), alt = -depth above home, the position used (x, y, z), the rest ignored."""
        here = self.wait("GLOBAL_POSITION_INT")
        self.send(mavlink2.MAVLink_set_position_target_global_int_message(
            0, self.target, 1, mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, POSITION_MASK, here.lat, here.lon,
            -depth_m, 0, 0, 0, 0, 0, 0, 0, 0))

    def set_param(self, name: str, value: float) -> float:
        """PARAM_SET and the value the vehicle echoes."""
        self.send(mavlink2.MAVLink_param_set_message(self.target, 1, name.encode(), value, mavlink2.MAV_PARAM_TYPE_REAL32))
        return self.wait("PARAM_VALUE", lambda m: m.param_id == name).param_value

    def read_param(self, name: str) -> float:
        """The vehicle's value of parameter name (PARAM_REQUEST_READ)."""
        self.send(mavlink2.MAVLink_param_request_read_message(self.target, 1, name.encode(), -1))
        return self.wait("PARAM_VALUE", lambda m: m.param_id == name).param_value

    def stream(self, msg_id: int, hz: float) -> None:
        """MAV_CMD_SET_MESSAGE_INTERVAL: message msg_id at hz (simulated Hz), which the vehicle must accept."""
        ack = self.command(mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 1e6 / hz)
        assert ack.result == mavlink2.MAV_RESULT_ACCEPTED, ack

    def patient(self) -> None:
        """A 60 s GCS failsafe timeout: on a busy machine the heartbeat thread may stall longer than
        5 s / speedup, which would trip the failsafe in tests that are not about it."""
        assert self.set_param("FS_GCS_TIMEOUT", 60.0) == 60.0

    def dive(self, depth_m: float, position_hz: float | None = None, patient: bool = True) -> None:
        """Start a GUIDED dive to depth_m (m) as a ground station does: a patient() failsafe (unless not patient),
        GLOBAL_POSITION_INT at position_hz (simulated Hz; None: the vehicle's own rate), armed, GUIDED, the goal."""
        if patient:
            self.patient()
        if position_hz is not None:
            self.stream(mavlink2.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, position_hz)
        self.arm()
        self.set_mode(GUIDED)
        self.goto_depth(depth_m)

    def upload_mission(self, items: list[tuple[int, float, float, float]]) -> None:
        """Home plus items (command, param1, param2, alt m) by the MISSION_* protocol, framed as QGroundControl and
        AP_Mission do (GLOBAL_RELATIVE_ALT, alt = -depth, even in MISSION_ITEM_INT)."""
        rows = [(mavlink2.MAV_CMD_NAV_WAYPOINT, mavlink2.MAV_FRAME_GLOBAL, 0.0, 0.0, 0.0)] + \
            [(cmd, mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT, p1, p2, alt) for cmd, p1, p2, alt in items]
        self.send(mavlink2.MAVLink_mission_count_message(self.target, 1, len(rows), 0))
        while True:
            msg = self.wait(["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"])
            if msg.get_type() == "MISSION_ACK":
                assert msg.type == mavlink2.MAV_MISSION_ACCEPTED, msg
                return
            cmd, frame, p1, p2, alt = rows[msg.seq]
            self.send(mavlink2.MAVLink_mission_item_int_message(
                self.target, 1, msg.seq, frame, cmd, 0, 1, p1, p2, 0, 0, 0, 0, alt, 0))

    def mission_count(self) -> int:
        self.send(mavlink2.MAVLink_mission_request_list_message(self.target, 1, 0))
        count = self.wait("MISSION_COUNT").count
        self.send(mavlink2.MAVLink_mission_ack_message(self.target, 1, mavlink2.MAV_MISSION_ACCEPTED, 0))
        return count

    def depth_m(self, timeout: float = 5.0) -> float:
        return -self.wait("GLOBAL_POSITION_INT", timeout=timeout).relative_alt / 1000.0

    def statustexts(self, seconds: float) -> list[str]:
        return [m.text for m in self.collect(seconds, ["STATUSTEXT"])]

    def close(self) -> None:
        self._closing.set()
        self._thread.join(1.0)
        self.conn.close()

    def __enter__(self) -> Gcs:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


__all__ = ["POSITION_MASK", "Gcs", "SitlProcess", "listening_station", "running", "mavlink_client_url", "mavlink2"]
