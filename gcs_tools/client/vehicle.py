"""A ground-station client of an ArduSub(-compatible) vehicle on pymavlink: uvsitl or a real sub.

Vehicle composes the link (protocol.connection: its threads, waits and STATUSTEXTs) with the protocols that
run over it (protocol.commands, .missions, .params) and adds the vehicle's actions: arm, modes, depth goals
and the waits for arrival and vehicle time. Depth is positive down here; MAVLink's altitude (-depth)
appears only at the boundary.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from gcs_tools.client.mission_item import MissionItem
from gcs_tools.client.protocol import commands, missions, params
from gcs_tools.client.protocol.ardusub import (ARDUSUB_MODES, DepthState, depth_state, energy_consumed_j, home_alt_m,
                                               is_armed, message_id, mode_name)
from gcs_tools.client.protocol.connection import Connection
from gcs_tools.client.protocol.errors import VehicleError
from gcs_tools.client.protocol.statustext import StatusText

DEFAULT_URL = "udpout:127.0.0.1:14551"
FORCE_ARM_MAGIC = 21196


def _from_connection(name: str, doc: str) -> property:
    """A read-only Vehicle attribute that is the same attribute of its Connection (the same object, so a
    list such as listeners is appended to in place)."""
    return property(lambda vehicle: getattr(vehicle.connection, name), doc=doc)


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
        self.connection = Connection(url, heartbeat_timeout_s=heartbeat_timeout_s, link_timeout_s=link_timeout_s,
                                     heartbeat_hz=heartbeat_hz, source_system=source_system,
                                     source_component=source_component, target_system=target_system)

    # -- lifetime ---------------------------------------------------------------------------------
    def close(self) -> None:
        """Stop the threads and close the socket (idempotent)."""
        self.connection.close()

    def __enter__(self) -> "Vehicle":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- the link (its state read from the connection) ---------------------------------------------
    url = _from_connection("url", "The pymavlink (or zenoh:) URL the vehicle was reached on.")
    conn = _from_connection("conn", "The pymavlink connection underneath.")
    link_timeout_s = _from_connection("link_timeout_s", "Wall seconds of silence that mean the link is lost.")
    target_system = _from_connection("target_system", "The vehicle's system id (picked by its first HEARTBEAT).")
    target_component = _from_connection("target_component", "The vehicle autopilot's component id.")
    telemetry = _from_connection("telemetry", "The latest message of each type from the vehicle, by type name.")
    statustexts = _from_connection("statustexts", "Every StatusText the vehicle sent since the connection opened.")
    listeners = _from_connection("listeners", "Called with each message poll() (so every wait) takes; append one.")
    time_s = _from_connection("time_s", "The vehicle's clock (s since boot) at its latest message carrying it.")
    heartbeat = _from_connection("heartbeat", "The vehicle autopilot's latest HEARTBEAT (None before one).")

    @property
    def time_scale(self) -> float:
        """Measured vehicle seconds per wall second."""
        return self.connection.clock.scale

    def poll(self, timeout_s: float = 0.0):
        """The next queued message from the vehicle, after the listeners saw it (None if none within timeout_s)."""
        return self.connection.poll(timeout_s)

    def wait_for(self, types: str | Iterable[str], timeout_s: float, predicate: Callable[[object], bool] | None = None,
                 what: str | None = None, while_armed: bool = False):
        """The next message of one of types satisfying predicate; VehicleTimeout or LinkLost otherwise.

        The link counts as lost only after first contact (the first vehicle HEARTBEAT). while_armed: a
        heartbeat saying disarmed (a failsafe, a pilot) ends the wait with VehicleError and the vehicle's words.
        """
        return self.connection.wait_for(types, timeout_s, predicate, what, while_armed)

    def wait_heartbeat(self, timeout_s: float = 10.0):
        """The vehicle's next HEARTBEAT; the first one also picks the target system and component."""
        return self.connection.wait_heartbeat(timeout_s)

    def texts_since(self, index: int) -> list[StatusText]:
        """STATUSTEXTs received after the first ``index`` ones."""
        return self.statustexts[index:]

    # -- state ------------------------------------------------------------------------------------
    @property
    def armed(self) -> bool:
        hb = self.heartbeat
        return bool(hb and is_armed(hb))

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
        return energy_consumed_j(msg) if msg is not None else None

    # -- commands ---------------------------------------------------------------------------------
    def command_long(self, command: int, *params: float, timeout_s: float = 3.0, retries: int = 2) -> None:
        """Send a COMMAND_LONG (retried with rising confirmation) and wait for an ACCEPTED COMMAND_ACK."""
        commands.command_long(self.connection, command, *params, timeout_s=timeout_s, retries=retries)

    def command_int(self, command: int, frame: int, params: Sequence[float] = (), x: int = 0, y: int = 0,
                    z: float = 0.0, timeout_s: float = 3.0, retries: int = 2) -> None:
        """Send a COMMAND_INT and wait for an ACCEPTED COMMAND_ACK."""
        commands.command_int(self.connection, command, frame, params, x, y, z, timeout_s, retries)

    def arm(self, force: bool = False, timeout_s: float = 10.0) -> None:
        """Arm the motors (force skips the pre-arm checks, 21196) and wait until the heartbeat says armed."""
        self.command_long(mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 1, FORCE_ARM_MAGIC if force else 0)
        self.connection.wait_heartbeat_until(is_armed, timeout_s, "armed")

    def disarm(self, force: bool = False, timeout_s: float = 10.0) -> None:
        """Disarm the motors and wait until the heartbeat says disarmed."""
        self.command_long(mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 0, FORCE_ARM_MAGIC if force else 0)
        self.connection.wait_heartbeat_until(lambda m: not is_armed(m), timeout_s, "disarmed")

    def set_mode(self, name: str, timeout_s: float = 10.0) -> None:
        """Switch to an ArduSub mode by name (DO_SET_MODE) and wait until the heartbeat shows it."""
        number = ARDUSUB_MODES.get(name.upper())
        if number is None:
            raise VehicleError(f"unknown mode {name!r}; ArduSub modes: {', '.join(ARDUSUB_MODES)}")
        self.command_long(mavlink2.MAV_CMD_DO_SET_MODE, mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, number)
        self.connection.wait_heartbeat_until(lambda m: m.custom_mode == number, timeout_s, f"mode {name.upper()}")

    def goto_depth(self, depth_m: float, timeout_s: float = 5.0) -> None:
        """Set a new depth goal in GUIDED where the vehicle is, as ArduSub flies it: DO_REPOSITION at its own
        latitude and longitude (the latest GLOBAL_POSITION_INT's) and at home's altitude less the depth, above mean
        sea level (ArduSub takes lat/lon 0,0 or a relative altitude 0 for "here" and refuses them, and flies to any
        other place it is sent).

        The vehicle plans the dive from its current state; a refusal raises CommandRefused with its reason, a
        vehicle with no position (lat/lon 0: no GUIDED) VehicleError.
        """
        if not math.isfinite(depth_m):
            raise VehicleError(f"depth must be a finite number, not {depth_m!r}")
        here = self.telemetry.get("GLOBAL_POSITION_INT") or self.wait_for("GLOBAL_POSITION_INT", timeout_s,
                                                                          what="the vehicle's position")
        if here.lat == 0 and here.lon == 0:
            raise VehicleError("the vehicle knows no position (lat/lon 0): GUIDED needs one; ALT_HOLD takes a "
                               "depth target alone")
        self.command_int(mavlink2.MAV_CMD_DO_REPOSITION, mavlink2.MAV_FRAME_GLOBAL_INT, (-1.0, 0.0, 0.0, math.nan),
                         x=here.lat, y=here.lon, z=home_alt_m(here) - float(depth_m))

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

    # -- missions (protocol.missions) -------------------------------------------------------------
    def upload_mission(self, items: Sequence[MissionItem], timeout_s: float = 5.0, home: bool = True) -> None:
        """Upload a mission (MISSION_COUNT, then each item the vehicle requests, until MISSION_ACK).

        home: prepend ArduPilot's item 0 (home, which the vehicle never flies) so items start at seq 1.
        """
        missions.upload_mission(self.connection, items, timeout_s, home)

    def download_mission(self, timeout_s: float = 5.0, home: bool = True) -> list[MissionItem]:
        """Download the stored mission (MISSION_REQUEST_LIST, one MISSION_REQUEST_INT per item, MISSION_ACK).

        home: drop ArduPilot's item 0 (home), the inverse of upload_mission.
        """
        return missions.download_mission(self.connection, timeout_s, home)

    def clear_mission(self, timeout_s: float = 5.0) -> None:
        """Delete the stored mission (MISSION_CLEAR_ALL) and wait for its MISSION_ACK."""
        missions.clear_mission(self.connection, timeout_s)

    def start_mission(self, timeout_s: float = 10.0) -> None:
        """Run the uploaded mission from its start (MAV_CMD_MISSION_START; the vehicle must be armed)."""
        missions.start_mission(self.connection, timeout_s)

    # -- parameters (protocol.params) -------------------------------------------------------------
    def get_param(self, name: str, timeout_s: float = 1.0, retries: int = 2) -> float:
        """The value of one parameter (PARAM_REQUEST_READ by name); ParamError if the vehicle lacks it."""
        return params.get_param(self.connection, name, timeout_s, retries)

    def set_param(self, name: str, value: float, timeout_s: float = 3.0) -> float:
        """Set a parameter (PARAM_SET) and return the value the vehicle echoes; ParamError if it kept another."""
        return params.set_param(self.connection, name, value, timeout_s)

    def list_params(self, timeout_s: float = 10.0) -> dict[str, float]:
        """Every parameter (PARAM_REQUEST_LIST, then PARAM_REQUEST_READ by index for any that got lost)."""
        return params.list_params(self.connection, timeout_s)
