"""One ground station's dialogue with a vehicle, run the same way against the real ArduSub SITL and `uvsitl run`,
and the row-by-row comparison of what the two answered.

The dialogue is what QGroundControl, MAVProxy and MAVSDK do on connecting and flying: read the heartbeat and
the streams, ask for messages and intervals, download the parameters, upload and download missions, switch
every mode number, arm, fly GUIDED. Each step records what the vehicle did as plain JSON data (a row), so two
runs compare key by key and the result can be written out for docs. Time is the vehicle's own clock (the
`time_boot_ms` it sends), so rates and waits mean simulated seconds whatever the speedup and the load.
"""

from __future__ import annotations

import fnmatch
import math
import os
import re
import shutil
import socket
import subprocess
import tempfile
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

os.environ.setdefault("MAVLINK20", "1")  # MISSION_ITEM_INT's mission_type and STATUSTEXT ids need MAVLink 2

from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import all as mav  # noqa: E402  (ardupilotmega and development: AVAILABLE_MODES too)

from gcs_tools.simulator.launcher import SitlProcess  # noqa: E402
from tests.support.ardupilot_rig import frame_defaults  # noqa: E402
from tests.support.loopback import free_port  # noqa: E402

HOME = (33.810313, -118.393867, 0.0, 0.0)  # lat deg, lon deg, alt m (the water surface), yaw deg: the README's
GCS_SYSID, GCS_COMPID = 255, mav.MAV_COMP_ID_MISSIONPLANNER
RECEIVE_BUFFER_BYTES = 4 << 20  # a parameter download comes in one burst; a busy reader thread must not lose it
STREAM_WINDOW_S = 5.0   # simulated s over which default stream rates are counted
BEAT_VEHICLE_S = 0.2  # vehicle s between heartbeats (and joystick frames): a short stall stays inside the failsafes
FIX_WAIT_S = 60.0       # simulated s a vehicle is given to report a horizontal position (ArduSub's EKF: ~41 s)
# simulated s a vehicle is given for a reply it always sends (an ack, a known parameter, a mission step): a busy
# machine can starve the thread that answers for a second of wall time while the vehicle's clock runs on, and a
# reply that comes after its wait is taken for the next request's
REPLY_S = 10.0
NO_REPLY_S = 2.0        # simulated s a reply that should not come (an unknown parameter's) is watched for
MODES = range(22)       # every ArduSub custom_mode number, mode.h's and the gaps between them
MANUAL, GUIDED = 19, 4
DIVE_GOAL_M = 5.0       # m, the GUIDED depth goal

# REQUEST_MESSAGE ids a ground station asks for: QGC (AUTOPILOT_VERSION, PROTOCOL_VERSION, HOME_POSITION,
# COMPONENT_METADATA, AVAILABLE_MODES), MAVSDK (GPS_GLOBAL_ORIGIN, FLIGHT_INFORMATION), the telemetry it shows, and
# an id no message has. pymavlink's dialects lack 300 and 397: whether those came is not told, only their ack.
REQUESTED_IDS = (148, 300, 242, 49, 1, 2, 24, 27, 116, 29, 137, 30, 32, 33, 74, 147, 132, 193, 42, 245, 264, 397, 435,
                 9999)
# The parameters QGroundControl's ArduSub setup pages read (src/AutoPilotPlugins/APM): a page whose parameter is
# missing reports it as missing. The battery ones of the Safety page are read with reportMissing false.
QGC_PAGES: dict[str, tuple[str, ...]] = {
    "Safety": ("FS_EKF_ACTION", "FS_EKF_THRESH", "FS_GCS_ENABLE", "FS_LEAK_ENABLE", "FS_PILOT_INPUT",
               "FS_PILOT_TIMEOUT", "FS_PRESS_ENABLE", "FS_PRESS_MAX", "FS_TEMP_ENABLE", "FS_TEMP_MAX", "LEAK1_PIN",
               "LEAK1_LOGIC", "ARMING_CHECK", "BATT_FS_LOW_ACT", "BATT_LOW_VOLT", "BATT_LOW_MAH"),
    "Tuning": ("ATC_ANG_PIT_P", "ATC_ANG_RLL_P", "ATC_ANG_YAW_P", "ATC_RAT_PIT_P", "ATC_RAT_PIT_I",
               "ATC_RAT_PIT_IMAX", "ATC_RAT_PIT_D", "ATC_RAT_RLL_P", "ATC_RAT_RLL_I", "ATC_RAT_RLL_IMAX",
               "ATC_RAT_RLL_D", "ATC_RAT_YAW_P", "ATC_RAT_YAW_I", "ATC_RAT_YAW_IMAX", "ATC_RAT_YAW_D",
               "PSC_POSXY_P", "PSC_POSZ_P", "PSC_VELXY_P", "PSC_VELXY_I", "PSC_VELXY_IMAX", "PSC_VELZ_P",
               "PSC_ACCZ_D", "PSC_ACCZ_FLTD", "PSC_ACCZ_FLTE", "PSC_ACCZ_FLTT", "PSC_ACCZ_I", "PSC_ACCZ_IMAX",
               "PSC_ACCZ_P", "WPNAV_ACCEL", "WPNAV_ACCEL_Z", "WPNAV_RADIUS", "WPNAV_SPEED", "WPNAV_SPEED_DN",
               "WPNAV_SPEED_UP", "LOIT_SPEED", "LOIT_ACC_MAX", "LOIT_ANG_MAX", "LOIT_BRK_ACCEL", "LOIT_BRK_DELAY",
               "LOIT_BRK_JERK"),
    "Motors": ("FRAME_CONFIG", *(f"MOT_{n}_DIRECTION" for n in range(1, 9))),
    "Joystick": ("JS_GAIN_DEFAULT", "JS_GAIN_MAX", "JS_GAIN_MIN", "JS_GAIN_STEPS", "JS_THR_GAIN", "JS_LIGHTS_STEPS",
                 "JS_CAM_TILT_STEP", *(f"BTN{n}_FUNCTION" for n in range(16)), *(f"BTN{n}_SFUNCTION" for n in range(16))),
}
# Parameters both must have under the names ground stations use (uvsitl keeps ArduSub 4.5's SR0_*/SYSID_THISMAV)
COMMON_PARAMS = ("FS_GCS_ENABLE", "FS_GCS_TIMEOUT", "FS_PILOT_INPUT", "FS_PILOT_TIMEOUT",
                 "FS_LEAK_ENABLE", "SURFACE_DEPTH", "ARMING_CHECK", "RNGFND1_TYPE", "BATT_MONITOR",
                 "BATT_FS_LOW_ACT", "BATT_FS_CRT_ACT")
# Frames a mission may come in: MISSION_ITEM_INT with the float frames (QGC), the _INT ones (MAVSDK), terrain
MISSION_FRAMES = (mav.MAV_FRAME_GLOBAL_RELATIVE_ALT, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mav.MAV_FRAME_GLOBAL,
                  mav.MAV_FRAME_GLOBAL_INT, mav.MAV_FRAME_GLOBAL_TERRAIN_ALT, mav.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT)
# SET_POSITION_TARGET_GLOBAL_INT type_mask: position (lat, lon, alt) used, velocity, acceleration and yaw ignored; or
# the altitude alone, latitude and longitude ignored too (what uvsitl's docs and tests send)
POSITION_MASK = 0b0000_1111_1111_1000
ALT_ONLY_MASK = 0b0000_1111_1111_1011


def enum_name(enum: str, value: int | None, prefix: str = "") -> str | None:
    """pymavlink's name of value in enum, prefix dropped (e.g. "ACCEPTED"); the number as text when unnamed."""
    if value is None:
        return None
    entry = mav.enums[enum].get(value)
    return entry.name.removeprefix(prefix) if entry is not None else str(value)


def flag_names(enum: str, value: int, prefix: str) -> list[str]:
    """The names of the bits of enum set in value (unnamed bits as hex)."""
    names = []
    for bit in range(32):
        if value & (1 << bit):
            entry = mav.enums[enum].get(1 << bit)
            names.append(entry.name.removeprefix(prefix) if entry is not None else hex(1 << bit))
    return names


def result_name(ack) -> str | None:
    """A COMMAND_ACK's result by name (None: no ack came)."""
    return None if ack is None else enum_name("MAV_RESULT", ack.result, "MAV_RESULT_")


def mission_result_name(value: int | None) -> str | None:
    """A MISSION_ACK type by name."""
    return enum_name("MAV_MISSION_RESULT", value, "MAV_MISSION_")


def mode_name(number: int) -> str:
    """ArduSub's name of a custom_mode (pymavlink names 0-19; "-" for a number that is no mode)."""
    return mavutil.mode_mapping_bynumber(mav.MAV_TYPE_SUBMARINE).get(number) or \
        {20: "MOTOR_DETECT", 21: "SURFTRAK"}.get(number, "-")


# STATUSTEXTs of a vehicle's sensors and estimator starting (ArduSub's EKF3, AHRS, GPS, barometers): when they come
# depends on the simulator's start-up, not on the dialogue, so they are compared as one set, not per step
STARTUP_TEXT = re.compile(r"^(EKF\d |AHRS: |GPS \d: |Barometer \d |ArduPilot Ready|RCInput: )")


BOARD_ID = re.compile(r"^[0-9a-f]{32}$")  # the banner's line of the board's unique id (an STM32's 96 bits, SITL's hash)


def normalized_text(text: str) -> str:
    """A STATUSTEXT with its numbers replaced by #, so runs that differ only in counts or times compare equal, the
    version banner as "ArduSub V<version>" (the version reported is an intended difference) and the banner's board
    id as "<board id>" (each board has its own)."""
    if text.startswith("ArduSub V"):
        return "ArduSub V<version>"
    if BOARD_ID.match(text):
        return "<board id>"
    return re.sub(r"-?\d+(\.\d+)?", "#", text)


@dataclass(frozen=True)
class Received:
    """One message from the vehicle, with the vehicle clock (ms) when it came and the dialogue step it came in."""
    clock_ms: int
    phase: str
    msg: Any


class Station:
    """A ground station on one vehicle's link: heartbeats every BEAT_VEHICLE_S of the vehicle's time (at most 0.1 s
    of wall time) from a thread, MANUAL_CONTROL with neutral sticks while `joystick` is set (as QGC with a
    joystick), every message from the vehicle kept."""

    def __init__(self, conn: mavutil.mavfile, speedup: float):
        self.conn = conn
        self.speedup = speedup
        self.log: list[Received] = []
        self.clock_ms = 0
        self.phase = "connect"
        self.target = 0
        self.joystick = threading.Event()
        self._changed = threading.Condition()
        self._send_lock = threading.Lock()
        self._closing = threading.Event()
        self._threads = [threading.Thread(target=self._read, daemon=True),
                         threading.Thread(target=self._beat, daemon=True)]
        for thread in self._threads:
            thread.start()

    def _read(self) -> None:
        while not self._closing.is_set():
            try:
                msg = self.conn.recv_match(blocking=True, timeout=0.1)
            except (OSError, ValueError):
                continue
            if msg is None or msg.get_type() == "BAD_DATA":
                continue
            if self.target == 0 and msg.get_type() == "HEARTBEAT" and msg.type != mav.MAV_TYPE_GCS:
                self.target = msg.get_srcSystem()
            if msg.get_srcSystem() != self.target or msg.get_srcComponent() != mav.MAV_COMP_ID_AUTOPILOT1:
                continue  # the autopilot's own messages only (ArduSub's gimbal speaks as another component)
            with self._changed:
                boot_ms = getattr(msg, "time_boot_ms", None)
                if isinstance(boot_ms, int):
                    self.clock_ms = max(self.clock_ms, boot_ms)
                self.log.append(Received(self.clock_ms, self.phase, msg))
                self._changed.notify_all()

    def _beat(self) -> None:
        period_s = min(0.1, BEAT_VEHICLE_S / self.speedup)
        while not self._closing.wait(period_s):
            self.send(mav.MAVLink_heartbeat_message(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0,
                                                    mav.MAV_STATE_ACTIVE, 3))
            if self.joystick.is_set() and self.target:
                self.send(mav.MAVLink_manual_control_message(self.target, 0, 0, 500, 0, 0))

    def send(self, msg) -> None:
        with self._send_lock:
            self.conn.mav.send(msg)

    def close(self) -> None:
        self._closing.set()
        for thread in self._threads:
            thread.join(1.0)
        self.conn.close()

    def mark(self) -> int:
        """A cursor: messages from now on are at or after it."""
        with self._changed:
            return len(self.log)

    def _wall_guard_s(self, sim_s: float) -> float:
        """Wall seconds beyond which a wait of sim_s simulated seconds gives up although the vehicle clock has
        not got there: a vehicle that stopped talking, or a very slow machine."""
        return sim_s / self.speedup * 6.0 + 10.0

    def scan(self, types: str | Sequence[str], cond: Callable[[Any], bool] = lambda m: True, within_s: float = 3.0,
             since: int | None = None) -> tuple[Any, int]:
        """The first message of types (after cursor since, else from now) meeting cond, waiting up to within_s
        simulated seconds (None if none came), and the cursor just after it."""
        types = (types,) if isinstance(types, str) else tuple(types)
        with self._changed:
            index = len(self.log) if since is None else since
            until_ms = self.clock_ms + within_s * 1000.0
            wall_end = time.monotonic() + self._wall_guard_s(within_s)
            while True:
                while index < len(self.log):
                    msg = self.log[index].msg
                    index += 1
                    if msg.get_type() in types and cond(msg):
                        return msg, index
                if self.clock_ms > until_ms or time.monotonic() > wall_end:
                    return None, index
                self._changed.wait(0.05)

    def next(self, types: str | Sequence[str], cond: Callable[[Any], bool] = lambda m: True, within_s: float = 3.0,
             since: int | None = None):
        """scan()'s message alone."""
        return self.scan(types, cond, within_s, since)[0]

    def pause(self, sim_s: float) -> None:
        """Wait sim_s simulated seconds."""
        with self._changed:
            until_ms = self.clock_ms + sim_s * 1000.0
            wall_end = time.monotonic() + self._wall_guard_s(sim_s)
            while self.clock_ms < until_ms and time.monotonic() < wall_end:
                self._changed.wait(0.05)

    def since(self, cursor: int, types: str | Sequence[str] | None = None) -> list[Received]:
        types = (types,) if isinstance(types, str) else types
        with self._changed:
            return [r for r in self.log[cursor:] if types is None or r.msg.get_type() in types]

    def command_long(self, command: int, *params: float, within_s: float = REPLY_S):
        """COMMAND_LONG and its final COMMAND_ACK (IN_PROGRESS skipped), None if none came."""
        cursor = self.mark()
        p = [*params, *[0.0] * (7 - len(params))]
        self.send(mav.MAVLink_command_long_message(self.target, 1, command, 0, *p))
        return self.next("COMMAND_ACK", lambda m: m.command == command and m.result != mav.MAV_RESULT_IN_PROGRESS,
                         within_s, cursor)

    def command_int(self, command: int, frame: int, params: Sequence[float], x: int, y: int, z: float,
                    within_s: float = REPLY_S):
        cursor = self.mark()
        p = [*params, *[0.0] * (4 - len(params))]
        self.send(mav.MAVLink_command_int_message(self.target, 1, frame, command, 0, 0, *p, x, y, z))
        return self.next("COMMAND_ACK", lambda m: m.command == command and m.result != mav.MAV_RESULT_IN_PROGRESS,
                         within_s, cursor)

    def request_message(self, msg_id: int, name: str, within_s: float = 1.0):
        """MAV_CMD_REQUEST_MESSAGE for msg_id: its COMMAND_ACK (None if none came) and the message name that came
        within within_s simulated seconds after it (None if none)."""
        cursor = self.mark()
        ack = self.command_long(mav.MAV_CMD_REQUEST_MESSAGE, msg_id)
        return ack, self.next(name, within_s=within_s, since=cursor)

    def custom_mode(self) -> int | None:
        """The mode of the next heartbeat."""
        hb = self.next("HEARTBEAT", within_s=2.0)
        return None if hb is None else hb.custom_mode


# ----------------------------------------------------------------------------------------------------------------
# the vehicles

def mavlink_link(url: str) -> mavutil.mavfile:
    """A pymavlink UDP connection as our ground station, with a large receive buffer."""
    conn = mavutil.mavlink_connection(url, source_system=GCS_SYSID, source_component=GCS_COMPID, dialect="all")
    conn.port.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RECEIVE_BUFFER_BYTES)
    return conn


def home_arg(home: Sequence[float]) -> str:
    """--home's LAT,LON,ALT,YAW text, as ArduPilot's SITL takes it, every digit kept (6 significant digits would
    move the home some 10 m)."""
    return ",".join(repr(float(v)) for v in home)


def ardusub_command(binary: Path, gcs_port: int, sink_port: int, rc_port: int, speedup: float,
                    home: Sequence[float]) -> list[str]:
    """The argv of ArduSub SITL on its own vectored-frame physics with the autotest defaults beside the binary:
    SERIAL0 sends to our ground station's port; SERIAL1/2 (TCP servers on every interface by default) send to a
    loopback port nobody reads; RC input on a free port."""
    return [str(binary), "--model", "vectored", "--speedup", f"{speedup:g}",
            "--defaults", str(frame_defaults(binary, "vectored")), "--home", home_arg(home),
            "--serial0", f"udpclient:127.0.0.1:{gcs_port}", "--serial1", f"udpclient:127.0.0.1:{sink_port}",
            "--serial2", f"udpclient:127.0.0.1:{sink_port}", "--rc-in-port", str(rc_port)]


@contextmanager
def ardusub_link(binary: Path, speedup: float, home: Sequence[float] = HOME) -> Iterator[mavutil.mavfile]:
    """A running ArduSub SITL in a scratch directory (its eeprom.bin and logs), and the udpin connection it
    sends to; the process is stopped and the directory removed afterwards."""
    conn = mavlink_link("udpin:127.0.0.1:0")
    sink = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sink.bind(("127.0.0.1", 0))
    workdir = tempfile.mkdtemp(prefix="ardusub-parity-")
    output = Path(workdir, "ardusub.out")
    argv = ardusub_command(binary, conn.port.getsockname()[1], sink.getsockname()[1], free_port(socket.SOCK_DGRAM),
                           speedup, home)
    with output.open("wb") as out:
        proc = subprocess.Popen(argv, cwd=workdir, stdin=subprocess.DEVNULL, stdout=out, stderr=subprocess.STDOUT,
                                start_new_session=True)
    try:
        yield conn
        if proc.poll() is not None:
            raise RuntimeError(f"ardusub exited with code {proc.returncode}: {output.read_text()[-500:]}")
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        conn.close()
        sink.close()
        shutil.rmtree(workdir, ignore_errors=True)


@contextmanager
def uvsitl_link(speedup: float, home: Sequence[float] = HOME) -> Iterator[mavutil.mavfile]:
    """A running `uvsitl run` on a free loopback port (gcs_tools.simulator.launcher) and a udpout connection to it,
    bound to 127.0.0.1 before anything is sent."""
    with SitlProcess(args=["--home", home_arg(home)], speedup=speedup, ready_timeout_s=120.0) as sitl:
        conn = mavlink_link(sitl.mavlink_url)
        conn.port.bind(("127.0.0.1", 0))
        try:
            yield conn
        finally:
            conn.close()


# ----------------------------------------------------------------------------------------------------------------
# the dialogue: each step records rows (compared) and details (kept for the docs and the facts)

@dataclass
class Record:
    rows: dict[str, Any] = field(default_factory=dict)
    details: dict[str, Any] = field(default_factory=dict)


def heartbeat_row(hb) -> dict[str, Any]:
    """What a ground station reads from a HEARTBEAT, flags and states by name."""
    return {"type": hb.type, "autopilot": hb.autopilot,
            "base_mode": flag_names("MAV_MODE_FLAG", hb.base_mode, "MAV_MODE_FLAG_"),
            "system_status": enum_name("MAV_STATE", hb.system_status, "MAV_STATE_"),
            "mavlink_version": hb.mavlink_version}


def ekf_row(report) -> Any:
    """EKF_STATUS_REPORT's flags by name (None: no report)."""
    return None if report is None else flag_names("EKF_STATUS_FLAGS", report.flags, "EKF_")


def ekf_detail(report) -> dict[str, Any] | None:
    """EKF_STATUS_REPORT's flags and variances, for the record."""
    if report is None:
        return None
    return {"flags": report.flags, "names": ekf_row(report),
            **{f: round(getattr(report, f), 4) for f in ("velocity_variance", "pos_horiz_variance",
                                                       "pos_vert_variance", "compass_variance", "terrain_alt_variance",
                                                       "airspeed_variance")}}


def latlon(lat_e7: int, lon_e7: int) -> list[float]:
    """degE7 to degrees rounded to 1e-5 (about 1 m): what a map shows."""
    return [round(lat_e7 / 1e7, 5), round(lon_e7 / 1e7, 5)]



def half_metres(metres: float) -> float:
    """metres to the nearest 0.5 m (a home set from a barometer is a few cm off the surface)."""
    return round(metres * 2.0) / 2.0 + 0.0


def step_connect(st: Station, rec: Record) -> None:
    """The vehicle's first heartbeat."""
    hb = st.next("HEARTBEAT", lambda m: m.type != mav.MAV_TYPE_GCS, within_s=60.0, since=0)
    if hb is None:
        raise RuntimeError("no HEARTBEAT from the vehicle")
    rec.rows["heartbeat (first)"] = heartbeat_row(hb)
    rec.details["sysid_compid"] = [hb.get_srcSystem(), hb.get_srcComponent()]


def step_before_fix(st: Station, rec: Record) -> None:
    """What a ground station sees in the first seconds, before any horizontal position."""
    st.phase = "before a position fix"
    st.next("EKF_STATUS_REPORT", lambda m: m.flags & mav.EKF_ATTITUDE, within_s=20.0)
    report = st.next("EKF_STATUS_REPORT", within_s=3.0)
    rec.rows["EKF_STATUS_REPORT flags (before a position fix)"] = ekf_row(report)
    rec.details["EKF_STATUS_REPORT (before a position fix)"] = ekf_detail(report)
    for msg_id, name in ((mav.MAVLINK_MSG_ID_HOME_POSITION, "HOME_POSITION"),
                         (mav.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN, "GPS_GLOBAL_ORIGIN")):
        ack, got = st.request_message(msg_id, name)
        rec.rows[f"REQUEST_MESSAGE {name} (before a position fix)"] = {"ack": result_name(ack), "came": got is not None}
    accepted = []
    for mode in MODES:
        ack = st.command_long(mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, mode)
        if ack is not None and ack.result == mav.MAV_RESULT_ACCEPTED:
            accepted.append(mode)
    st.command_long(mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, MANUAL)
    rec.rows["modes accepted by DO_SET_MODE (before a position fix)"] = accepted


def param_download(st: Station) -> tuple[int | None, dict[str, float]]:
    """PARAM_REQUEST_LIST, then PARAM_REQUEST_READ by index for what did not come, as QGC does: the count the
    vehicle states and every name -> value."""
    by_index: dict[int, tuple[str, float]] = {}
    count = None

    def collect(cursor: int, quiet_s: float) -> int:
        nonlocal count
        while True:
            msg, cursor = st.scan("PARAM_VALUE", within_s=quiet_s, since=cursor)
            if msg is None:
                return cursor
            count = msg.param_count
            if msg.param_index < msg.param_count:
                by_index[msg.param_index] = (msg.param_id, msg.param_value)
            if len(by_index) >= count:
                return cursor

    cursor = st.mark()
    st.send(mav.MAVLink_param_request_list_message(st.target, 1))
    cursor = collect(cursor, 2.0)
    for _ in range(3):
        missing = [] if count is None else [i for i in range(count) if i not in by_index]
        if not missing:
            break
        for start in range(0, len(missing), 10):  # in tens, as a vehicle queues only a few reads at a time
            for index in missing[start:start + 10]:
                st.send(mav.MAVLink_param_request_read_message(st.target, 1, b"", index))
            cursor = collect(cursor, 1.0)
    return count, {name: value for name, value in by_index.values()}


def param_reply(st: Station, name: str, send, within_s: float) -> dict[str, Any] | None:
    """The PARAM_VALUE of name a request brings (its value, index), None if none comes within within_s simulated
    seconds (ArduSub answers reads from its parameter thread, a moment later)."""
    cursor = st.mark()
    send()
    msg = st.next("PARAM_VALUE", lambda m: m.param_id == name, within_s=within_s, since=cursor)
    return None if msg is None else {"value": round(msg.param_value, 4),
                                     "param_index": msg.param_index if msg.param_index < msg.param_count else -1}


def param_read(st: Station, name: str, within_s: float = REPLY_S):
    """PARAM_REQUEST_READ by name and its reply."""
    return param_reply(st, name, lambda: st.send(mav.MAVLink_param_request_read_message(st.target, 1, name.encode(),
                                                                                        -1)), within_s)


def param_set(st: Station, name: str, value: float, within_s: float = REPLY_S):
    """PARAM_SET and the PARAM_VALUE echoed."""
    return param_reply(st, name, lambda: st.send(mav.MAVLink_param_set_message(st.target, 1, name.encode(), value,
                                                                               mav.MAV_PARAM_TYPE_REAL32)), within_s)


def step_parameters(st: Station, rec: Record) -> None:
    st.phase = "parameters"
    count, params = param_download(st)
    rec.rows["PARAM_REQUEST_LIST count"] = count
    rec.rows["PARAM_REQUEST_LIST complete"] = count is not None and len(params) == count
    rec.details["parameters"] = {name: round(value, 6) for name, value in sorted(params.items())}
    for page, names in QGC_PAGES.items():
        rec.rows[f"parameters missing for QGC's {page} page"] = [n for n in names if n not in params]
        rec.details[f"QGC {page} page defaults"] = {n: params.get(n) for n in names}
    rec.rows["common parameters' defaults"] = {n: params.get(n) for n in COMMON_PARAMS}
    rec.rows["FS_PILOT_INPUT default"] = params.get("FS_PILOT_INPUT")
    rec.rows["SMC_*/EET_* parameters"] = sorted(n for n in params if n.startswith(("SMC_", "EET_")))
    rec.rows["SR0_*/MAV1_* parameter names"] = sorted(n for n in params if n.startswith(("SR0_", "MAV1_")))
    rec.rows["SYSID_THISMAV, SYSID_MYGCS / MAV_SYSID, MAV_GCS_SYSID"] = sorted(
        n for n in params if n in ("SYSID_THISMAV", "SYSID_MYGCS", "MAV_SYSID", "MAV_GCS_SYSID"))
    rec.rows["VEH_*/SIM_* parameters"] = sorted(n for n in params if n.startswith(("VEH_", "SIM_")))
    read = param_read(st, "FS_GCS_TIMEOUT")
    rec.rows["PARAM_REQUEST_READ by name (FS_GCS_TIMEOUT)"] = None if read is None else read["value"]
    rec.rows["PARAM_REQUEST_READ unknown name"] = param_read(st, "NO_SUCH_PARAM", NO_REPLY_S)
    timeout = params.get("FS_GCS_TIMEOUT", 5.0)
    for label, value in (("in range (FS_GCS_TIMEOUT 7)", 7.0), ("out of range (FS_GCS_TIMEOUT 1000)", 1000.0)):
        reply = param_set(st, "FS_GCS_TIMEOUT", value)
        rec.rows[f"PARAM_SET {label}"] = None if reply is None else reply["value"]
    param_set(st, "FS_GCS_TIMEOUT", timeout)
    rec.rows["PARAM_SET unknown name"] = param_set(st, "NO_SUCH_PARAM", 1.0, NO_REPLY_S)


def step_wait_fix(st: Station, rec: Record) -> None:
    """Up to FIX_WAIT_S for the EKF's horizontal position (ArduSub's GPS), from boot."""
    st.phase = "waiting for a position fix"
    report = st.next("EKF_STATUS_REPORT", lambda m: m.flags & mav.EKF_POS_HORIZ_ABS, within_s=FIX_WAIT_S, since=0)
    rec.rows[f"EKF horizontal position within {FIX_WAIT_S:g} s"] = report is not None
    rec.details["position fix at (vehicle s)"] = None if report is None else st.clock_ms / 1000.0


def stream_rates(st: Station, window_s: float) -> dict[str, float]:
    """Messages per simulated second of each type over the next window_s simulated seconds."""
    cursor, start_ms = st.mark(), st.clock_ms
    st.pause(window_s)
    got = st.since(cursor)
    span_s = max((st.clock_ms - start_ms) / 1000.0, 1e-3)
    counts: dict[str, int] = {}
    for r in got:
        counts[r.msg.get_type()] = counts.get(r.msg.get_type(), 0) + 1
    return {name: round(n / span_s, 2) for name, n in sorted(counts.items())}


def step_streams(st: Station, rec: Record) -> None:
    """The heartbeat once settled, and what streams unasked: rates, internal sensors, NAMED_VALUE_FLOATs."""
    st.phase = "default streams"
    hb = st.next("HEARTBEAT", within_s=2.0)
    rec.rows["heartbeat (disarmed)"] = None if hb is None else heartbeat_row(hb)
    rates = stream_rates(st, STREAM_WINDOW_S)
    rec.details["default stream rates (Hz)"] = rates
    for name, hz in rates.items():
        if name not in ("STATUSTEXT", "COMMAND_ACK", "PARAM_VALUE", "TIMESYNC", "NAMED_VALUE_FLOAT"):
            rec.rows[f"rate {name}"] = hz
    rec.rows["internal sensors streamed (SCALED_PRESSURE, RAW_IMU, SCALED_IMU2)"] = \
        [name in rates for name in ("SCALED_PRESSURE", "RAW_IMU", "SCALED_IMU2")]
    named = st.since(0, "NAMED_VALUE_FLOAT")
    names: dict[str, list[float]] = {}
    for r in named:
        names.setdefault(r.msg.name, []).append(r.msg.value)
    span_s = max((named[-1].clock_ms - named[0].clock_ms) / 1000.0, 1e-3) if named else 1.0
    rec.rows["NAMED_VALUE_FLOAT names"] = sorted(names)
    # the rate of each name: which names stream is the row above's (uvsitl streams more of them)
    rec.rows["rate NAMED_VALUE_FLOAT (each name)"] = round(len(named) / span_s / len(names), 2) if names else None
    rec.details["NAMED_VALUE_FLOAT (Hz, first and last value)"] = {
        n: [round(len(v) / span_s, 2), round(v[0], 4), round(v[-1], 4)] for n, v in sorted(names.items())}
    pressure = st.next("SCALED_PRESSURE", within_s=2.0)
    rec.details["SCALED_PRESSURE at the surface"] = None if pressure is None else \
        {"press_abs_hPa": round(pressure.press_abs, 2), "temperature_cdegC": pressure.temperature}
    pressure2 = st.next("SCALED_PRESSURE2", within_s=2.0)
    rec.details["SCALED_PRESSURE2 at the surface"] = None if pressure2 is None else \
        {"press_abs_hPa": round(pressure2.press_abs, 2), "temperature_cdegC": pressure2.temperature}


def step_position(st: Station, rec: Record) -> None:
    """Where the vehicle says it is: EKF flags, home, origin, GLOBAL_POSITION_INT, GPS_RAW_INT."""
    st.phase = "position"
    report = st.next("EKF_STATUS_REPORT", within_s=3.0)
    rec.rows["EKF_STATUS_REPORT flags (with a position fix)"] = ekf_row(report)
    rec.details["EKF_STATUS_REPORT (with a position fix)"] = ekf_detail(report)
    for msg_id, name in ((mav.MAVLINK_MSG_ID_HOME_POSITION, "HOME_POSITION"),
                         (mav.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN, "GPS_GLOBAL_ORIGIN")):
        ack, got = st.request_message(msg_id, name)
        rec.rows[f"{name} lat/lon"] = None if got is None else latlon(got.latitude, got.longitude)
        rec.rows[f"{name} altitude (m, to 0.5)"] = None if got is None else half_metres(got.altitude / 1000.0)
        rec.details[f"REQUEST_MESSAGE {name} ack"] = result_name(ack)
    gpi = st.next("GLOBAL_POSITION_INT", within_s=2.0)
    rec.rows["GLOBAL_POSITION_INT lat/lon"] = None if gpi is None else latlon(gpi.lat, gpi.lon)
    raw = st.next("GPS_RAW_INT", within_s=2.0)
    rec.rows["GPS_RAW_INT"] = None if raw is None else \
        {"fix_type": enum_name("GPS_FIX_TYPE", raw.fix_type, "GPS_FIX_TYPE_"), "lat/lon": latlon(raw.lat, raw.lon)}
    rec.details["GPS_RAW_INT"] = None if raw is None else \
        {"fix_type": raw.fix_type, "satellites_visible": raw.satellites_visible, "eph": raw.eph, "epv": raw.epv}


def message_name(msg_id: int) -> str:
    """pymavlink's type name of a message id (UNKNOWN_<id> for one outside the dialect)."""
    return mav.mavlink_map[msg_id].msgname if msg_id in mav.mavlink_map else f"UNKNOWN_{msg_id}"


def step_request_message(st: Station, rec: Record) -> None:
    """MAV_CMD_REQUEST_MESSAGE for each of REQUESTED_IDS: the ack and whether the message came."""
    st.phase = "REQUEST_MESSAGE"
    for msg_id in REQUESTED_IDS:
        name = message_name(msg_id)
        ack, got = st.request_message(msg_id, name)
        rec.rows[f"REQUEST_MESSAGE {msg_id} {name}"] = {"ack": result_name(ack), "came": got is not None} \
            if msg_id in mav.mavlink_map else {"ack": result_name(ack)}
        if name == "AUTOPILOT_VERSION" and got is not None:
            rec.rows["AUTOPILOT_VERSION capabilities"] = flag_names("MAV_PROTOCOL_CAPABILITY", got.capabilities,
                                                                    "MAV_PROTOCOL_CAPABILITY_")
            version = got.flight_sw_version
            rec.rows["AUTOPILOT_VERSION flight_sw_version"] = \
                f"{version >> 24 & 255}.{version >> 16 & 255}.{version >> 8 & 255} type {version & 255}"
            rec.details["AUTOPILOT_VERSION"] = {
                "capabilities": got.capabilities, "flight_sw_version": version,
                "flight_custom_version": bytes(got.flight_custom_version).rstrip(b"\0").decode(errors="replace"),
                "board_version": got.board_version, "vendor_id": got.vendor_id, "product_id": got.product_id,
                "os_sw_version": got.os_sw_version, "middleware_sw_version": got.middleware_sw_version}


def get_interval(st: Station, msg_id: int) -> dict[str, Any]:
    """MAV_CMD_GET_MESSAGE_INTERVAL's ack and the MESSAGE_INTERVAL it brings (us; -1 not streamed)."""
    cursor = st.mark()
    ack = st.command_long(mav.MAV_CMD_GET_MESSAGE_INTERVAL, msg_id)
    reply = st.next("MESSAGE_INTERVAL", lambda m: m.message_id == msg_id, within_s=REPLY_S, since=cursor)
    return {"ack": result_name(ack), "interval_us": None if reply is None else reply.interval_us}


def measured_rate(st: Station, name: str, window_s: float = 3.0) -> float:
    """name's rate (per simulated s) over window_s once a change had half a second to take effect."""
    st.pause(0.5)  # the new rate in force
    return stream_rates(st, window_s).get(name, 0.0)


def step_intervals(st: Station, rec: Record) -> None:
    """GET/SET_MESSAGE_INTERVAL on ATTITUDE (2 Hz, off, default) and an unknown id; REQUEST_DATA_STREAM."""
    st.phase = "message intervals"
    attitude = mav.MAVLINK_MSG_ID_ATTITUDE
    rec.rows["GET_MESSAGE_INTERVAL ATTITUDE (default)"] = get_interval(st, attitude)
    rec.rows["GET_MESSAGE_INTERVAL HOME_POSITION (not streamed)"] = get_interval(st, mav.MAVLINK_MSG_ID_HOME_POSITION)
    for label, interval_us in (("2 Hz", 500_000), ("-1, off", -1), ("0, default", 0)):
        ack = st.command_long(mav.MAV_CMD_SET_MESSAGE_INTERVAL, attitude, interval_us)
        rec.rows[f"SET_MESSAGE_INTERVAL ATTITUDE {label}"] = {
            "ack": result_name(ack), "rate_Hz": measured_rate(st, "ATTITUDE"),
            "GET interval_us": get_interval(st, attitude)["interval_us"]}
    rec.rows["SET_MESSAGE_INTERVAL unknown id 9999"] = result_name(
        st.command_long(mav.MAV_CMD_SET_MESSAGE_INTERVAL, 9999, 100_000))
    st.send(mav.MAVLink_request_data_stream_message(st.target, 1, mav.MAV_DATA_STREAM_EXTRA1, 4, 1))
    rec.rows["REQUEST_DATA_STREAM EXTRA1 4 Hz: ATTITUDE rate"] = measured_rate(st, "ATTITUDE")
    default = rec.details["default stream rates (Hz)"].get("ATTITUDE", 10.0)
    st.send(mav.MAVLink_request_data_stream_message(st.target, 1, mav.MAV_DATA_STREAM_EXTRA1, round(default), 1))


def mission_items(lat: float, lon: float) -> list[tuple[int, float, float, float]]:
    """Three NAV_WAYPOINTs as MAVSDK's Mission plugin sends them to ArduPilot (the first one standing for home):
    (command, lat deg, lon deg, alt m), at the surface, 2 and 4 m deep, a metre apart."""
    return [(mav.MAV_CMD_NAV_WAYPOINT, lat, lon, 0.0), (mav.MAV_CMD_NAV_WAYPOINT, lat + 1e-5, lon, -2.0),
            (mav.MAV_CMD_NAV_WAYPOINT, lat + 2e-5, lon, -4.0)]


def mission_upload(st: Station, frame: int, items) -> dict[str, Any]:
    """MISSION_COUNT, then each MISSION_ITEM_INT the vehicle asks for: its final MISSION_ACK and the last seq asked."""
    cursor = st.mark()
    st.send(mav.MAVLink_mission_count_message(st.target, 1, len(items), mav.MAV_MISSION_TYPE_MISSION))
    asked, requests = None, set()
    while True:
        msg, cursor = st.scan(["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"], within_s=REPLY_S,
                              since=cursor)
        if msg is None:
            return {"ack": None, "last_seq_asked": asked, "asked_with": sorted(requests)}
        if msg.get_type() == "MISSION_ACK":
            return {"ack": mission_result_name(msg.type), "last_seq_asked": asked, "asked_with": sorted(requests)}
        asked = msg.seq
        requests.add(msg.get_type())
        cmd, lat, lon, alt = items[msg.seq]
        st.send(mav.MAVLink_mission_item_int_message(st.target, 1, msg.seq, frame, cmd, 0, 1, 0, 0, 0, 0,
                                                     round(lat * 1e7), round(lon * 1e7), alt,
                                                     mav.MAV_MISSION_TYPE_MISSION))


def mission_download(st: Station) -> list[Any] | None:
    """MISSION_REQUEST_LIST, each item by MISSION_REQUEST_INT, the closing ACK: [frame, command, lat, lon, alt]s."""
    cursor = st.mark()
    st.send(mav.MAVLink_mission_request_list_message(st.target, 1, mav.MAV_MISSION_TYPE_MISSION))
    count = st.next("MISSION_COUNT", within_s=REPLY_S, since=cursor)
    if count is None:
        return None
    items = []
    for seq in range(count.count):
        cursor = st.mark()
        st.send(mav.MAVLink_mission_request_int_message(st.target, 1, seq, mav.MAV_MISSION_TYPE_MISSION))
        item = st.next(["MISSION_ITEM_INT", "MISSION_ITEM"], lambda m: m.seq == seq, within_s=REPLY_S, since=cursor)
        if item is None:
            items.append(None)
            continue
        x, y = (item.x, item.y) if item.get_type() == "MISSION_ITEM_INT" else (round(item.x * 1e7), round(item.y * 1e7))
        items.append([enum_name("MAV_FRAME", item.frame, "MAV_FRAME_"), item.command, *latlon(x, y),
                      half_metres(item.z)])
    st.send(mav.MAVLink_mission_ack_message(st.target, 1, mav.MAV_MISSION_ACCEPTED, mav.MAV_MISSION_TYPE_MISSION))
    return items


def step_missions(st: Station, rec: Record, lat: float, lon: float) -> None:
    """Upload and download in each of MISSION_FRAMES (every item in that frame), then MISSION_CLEAR_ALL."""
    for frame in MISSION_FRAMES:
        label = enum_name("MAV_FRAME", frame, "MAV_FRAME_")
        st.phase = f"mission in frame {frame} {label}"
        rec.rows[f"mission upload, frame {frame} {label}"] = mission_upload(st, frame, mission_items(lat, lon))
        rec.rows[f"mission download after frame {frame} {label}"] = mission_download(st)
    st.phase = "MISSION_CLEAR_ALL"
    cursor = st.mark()
    st.send(mav.MAVLink_mission_clear_all_message(st.target, 1, mav.MAV_MISSION_TYPE_MISSION))
    ack = st.next("MISSION_ACK", within_s=REPLY_S, since=cursor)
    rec.rows["MISSION_CLEAR_ALL"] = {"ack": None if ack is None else mission_result_name(ack.type),
                                     "items after": mission_download(st)}


def step_commands(st: Station, rec: Record, lat: float, lon: float) -> None:
    """An unknown command both ways, RTL, and DO_REPOSITION (MAVSDK's goto_location) while disarmed."""
    st.phase = "commands"
    rec.rows["unknown command (COMMAND_LONG 31999)"] = result_name(st.command_long(31999))
    rec.rows["unknown command (COMMAND_INT 31999)"] = result_name(
        st.command_int(31999, mav.MAV_FRAME_GLOBAL_INT, (), 0, 0, 0.0))
    rtl = st.command_long(mav.MAV_CMD_NAV_RETURN_TO_LAUNCH)
    rec.rows["NAV_RETURN_TO_LAUNCH (disarmed)"] = {"ack": result_name(rtl), "mode after": mode_name(st.custom_mode())}
    st.command_long(mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, MANUAL)
    reposition = st.command_int(mav.MAV_CMD_DO_REPOSITION, mav.MAV_FRAME_GLOBAL_INT,
                                (-1, mav.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE, 0, math.nan),
                                round(lat * 1e7), round(lon * 1e7), -3.0)
    rec.rows["DO_REPOSITION as COMMAND_INT (disarmed)"] = {"ack": result_name(reposition),
                                                           "mode after": mode_name(st.custom_mode())}
    st.command_long(mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, MANUAL)


def step_modes(st: Station, rec: Record) -> None:
    """Every mode number by DO_SET_MODE and by SET_MODE, back to MANUAL after each: acks and heartbeats."""
    st.phase = "modes"
    for mode in MODES:
        ack = st.command_long(mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, mode)
        by_command = st.custom_mode() if ack is not None and ack.result == mav.MAV_RESULT_ACCEPTED else None
        st.command_long(mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, MANUAL)
        cursor = st.mark()
        st.send(mav.MAVLink_set_mode_message(st.target, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, mode))
        set_mode_ack = st.next("COMMAND_ACK", lambda m: m.command == mav.MAVLINK_MSG_ID_SET_MODE, within_s=1.0,
                               since=cursor)
        by_message = st.custom_mode() if set_mode_ack is None or set_mode_ack.result == mav.MAV_RESULT_ACCEPTED else None
        st.command_long(mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, MANUAL)
        rec.rows[f"mode {mode} {mode_name(mode)}"] = {
            "DO_SET_MODE": result_name(ack), "heartbeat after": by_command,
            "SET_MODE ack": result_name(set_mode_ack), "heartbeat after SET_MODE": by_message}


def depth_m(st: Station) -> float | None:
    """The depth (m) of the next GLOBAL_POSITION_INT (-relative_alt)."""
    gpi = st.next("GLOBAL_POSITION_INT", within_s=2.0)
    return None if gpi is None else -gpi.relative_alt / 1000.0


def dive(st: Station, mask: int, lat_e7: int, lon_e7: int, seconds: float) -> dict[str, Any]:
    """A GUIDED goal DIVE_GOAL_M deep at lat/lon, SET_POSITION_TARGET_GLOBAL_INT in GLOBAL_RELATIVE_ALT_INT with
    type_mask mask as a script sends it, and the depths (m) before and seconds (simulated) after."""
    start = depth_m(st)
    st.send(mav.MAVLink_set_position_target_global_int_message(
        0, st.target, 1, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mask, lat_e7, lon_e7, -DIVE_GOAL_M, 0, 0, 0, 0, 0, 0,
        0, 0))
    st.pause(seconds)
    end = depth_m(st)
    return {"start_m": None if start is None else round(start, 2), "end_m": None if end is None else round(end, 2)}


def at_goal(depths: dict[str, Any]) -> bool:
    """Whether a dive ended within 1 m of DIVE_GOAL_M."""
    return depths["end_m"] is not None and abs(depths["end_m"] - DIVE_GOAL_M) <= 1.0


def step_armed(st: Station, rec: Record) -> None:
    """Arm in MANUAL with the joystick streaming, GUIDED dives with three kinds of target, disarm. The pilot-input
    failsafe is off for it (FS_PILOT_INPUT 0, its default recorded before): a loaded machine can hold the joystick's
    thread past FS_PILOT_TIMEOUT, 3 simulated s (0.6 s of wall time at speedup 5), and the vehicle then disarms
    mid-dive ("Lost manual control"), which says nothing of how it answers."""
    st.phase = "arming"
    param_set(st, "FS_PILOT_INPUT", 0)
    st.joystick.set()
    st.command_long(mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, MANUAL)
    arm = None
    for _ in range(5):
        arm = st.command_long(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        if arm is not None and arm.result == mav.MAV_RESULT_ACCEPTED:
            break
        st.pause(2.0)
    armed_hb = st.next("HEARTBEAT", lambda m: m.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED, within_s=3.0)
    rec.rows["arm in MANUAL"] = result_name(arm)
    rec.rows["heartbeat (armed, MANUAL)"] = None if armed_hb is None else heartbeat_row(armed_hb)
    if armed_hb is not None:
        st.phase = "GUIDED"
        guided = st.command_long(mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, GUIDED)
        rec.rows["GUIDED (armed)"] = result_name(guided)
        gpi = st.next("GLOBAL_POSITION_INT", within_s=2.0)
        own = (gpi.lat, gpi.lon) if gpi is not None else (0, 0)
        for label, mask, (lat, lon), seconds in (("lat/lon ignored by type_mask", ALT_ONLY_MASK, own, 10.0),
                                                 ("at lat/lon 0,0", POSITION_MASK, (0, 0), 10.0),
                                                 ("at its own lat/lon", POSITION_MASK, own, 15.0)):
            depths = dive(st, mask, lat, lon, seconds)
            rec.rows[f"GUIDED 5 m goal, {label}: at 5 m (within 1 m) {seconds:g} s later"] = at_goal(depths)
            rec.details[f"GUIDED 5 m goal, {label}"] = depths
        for name in ("SCALED_PRESSURE", "SCALED_PRESSURE2"):
            msg = st.next(name, within_s=2.0)
            rec.details[f"{name} submerged"] = None if msg is None else \
                {"depth_m": depth_m(st), "press_abs_hPa": round(msg.press_abs, 2), "temperature_cdegC": msg.temperature}
    st.phase = "disarming"
    disarm = st.command_long(mav.MAV_CMD_COMPONENT_ARM_DISARM, 0)
    rec.rows["disarm"] = result_name(disarm)
    disarmed = st.next("HEARTBEAT", lambda m: not m.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED, within_s=3.0)
    rec.rows["heartbeat after disarm"] = None if disarmed is None else heartbeat_row(disarmed)
    st.joystick.clear()


def step_summary(st: Station, rec: Record) -> None:
    """Every STATUSTEXT of the dialogue, per step (severity and text, numbers as #), and the heartbeat's changes."""
    by_phase: dict[str, set[str]] = {}
    texts = []
    for r in st.since(0, "STATUSTEXT"):
        severity = enum_name("MAV_SEVERITY", r.msg.severity, "MAV_SEVERITY_")
        phase = "sensor start-up (any step)" if STARTUP_TEXT.match(r.msg.text) else r.phase
        by_phase.setdefault(phase, set()).add(f"{severity}: {normalized_text(r.msg.text)}")
        texts.append({"vehicle_s": r.clock_ms / 1000.0, "phase": r.phase, "severity": severity, "text": r.msg.text})
    for phase, seen in by_phase.items():
        rec.rows[f"STATUSTEXT during {phase}"] = sorted(seen)
    rec.rows["STATUSTEXT at WARNING or worse"] = sorted(
        {f"{enum_name('MAV_SEVERITY', r.msg.severity, 'MAV_SEVERITY_')}: {normalized_text(r.msg.text)}"
         for r in st.since(0, "STATUSTEXT") if r.msg.severity <= mav.MAV_SEVERITY_WARNING})
    rec.details["STATUSTEXT"] = texts
    changes, last = [], None
    for r in st.since(0, "HEARTBEAT"):
        state = [enum_name("MAV_STATE", r.msg.system_status, "MAV_STATE_"), mode_name(r.msg.custom_mode),
                 bool(r.msg.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED)]
        if state != last:
            changes.append([r.clock_ms / 1000.0, *state])
            last = state
    rec.details["heartbeat changes (vehicle s, system_status, mode, armed)"] = changes


def run_dialogue(conn: mavutil.mavfile, speedup: float, home: Sequence[float] = HOME) -> Record:
    """The whole dialogue on conn: rows to compare and details, and how long it took (wall and vehicle s)."""
    began = time.monotonic()
    st = Station(conn, speedup)
    rec = Record()
    try:
        step_connect(st, rec)
        step_before_fix(st, rec)
        step_parameters(st, rec)
        step_wait_fix(st, rec)
        step_streams(st, rec)
        step_position(st, rec)
        step_request_message(st, rec)
        step_intervals(st, rec)
        step_missions(st, rec, home[0], home[1])
        step_commands(st, rec, home[0], home[1])
        step_modes(st, rec)
        step_armed(st, rec)
        step_summary(st, rec)
    finally:
        rec.details["dialogue wall s"] = round(time.monotonic() - began, 1)
        rec.details["dialogue vehicle s"] = st.clock_ms / 1000.0
        st.close()
    return rec


# ----------------------------------------------------------------------------------------------------------------
# the comparison

def rates_agree(a: Any, b: Any) -> bool:
    """Two stream rates (Hz) agree within a quarter, or 0.3 Hz: a few-second count is not exact."""
    if a is None or b is None:
        return a is None and b is None
    return abs(a - b) <= max(0.25 * max(a, b), 0.3)


def same(name: str, a: Any, b: Any) -> bool:
    """Whether row name agrees: rates within rates_agree, everything else exactly."""
    if name.startswith("rate ") or name.endswith("ATTITUDE rate"):
        return rates_agree(a, b)
    if name.startswith("SET_MESSAGE_INTERVAL ATTITUDE") and isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(rates_agree(a[k], b[k]) if k == "rate_Hz" else a[k] == b[k] for k in a)
    return a == b


OWN_PARAM_PREFIXES = ("SMC_", "EET_", "SR0_", "SYSID_", "VEH_", "SIM_")  # compared in rows of their own


def unknown_to_ardusub(ardusub: Record, uvsitl: Record) -> list[str]:
    """uvsitl's parameter names that ArduSub has not, beyond those of OWN_PARAM_PREFIXES: a ground station or a
    parameter file made on one vehicle would not find them on the other."""
    theirs = ardusub.details.get("parameters", {})
    return sorted(n for n in uvsitl.details.get("parameters", {})
                  if n not in theirs and not n.startswith(OWN_PARAM_PREFIXES))


def item_reasons(name: str, intended_items: dict[str, dict[str, str]]) -> dict[str, str]:
    """The intended items (patterns, fnmatch's) of row name: those of its own entry and of every pattern entry
    ("STATUSTEXT *") that matches it."""
    out: dict[str, str] = {}
    for row, items in intended_items.items():
        if fnmatch.fnmatchcase(name, row):
            out.update(items)
    return out


def differing_items(a: Any, b: Any) -> list[str]:
    """The items in which two list or dict rows differ: list entries one has and the other not, dict keys whose
    values differ (as text, what an intended item's pattern matches); none for other rows. A list row one vehicle
    did not record (no STATUSTEXT in that step) is an empty list."""
    a, b = ([] if a is None and isinstance(b, list) else a), ([] if b is None and isinstance(a, list) else b)
    if isinstance(a, dict) and isinstance(b, dict):
        return [str(k) for k in sorted(set(a) | set(b), key=str) if a.get(k) != b.get(k)]
    if isinstance(a, list) and isinstance(b, list):
        return sorted({str(v) for v in a} ^ {str(v) for v in b})
    return []


def compare(ardusub: Record, uvsitl: Record, intended: dict[str, str],
            intended_items: dict[str, dict[str, str]] | None = None) -> list[dict[str, Any]]:
    """One row per name either recorded (ArduSub's order first), and the uvsitl parameters ArduSub has not: both
    values, equal, and the reason when the difference is an intended one: the whole row's (intended), or, where
    every item the row differs in matches an intended item of it (intended_items: row or row pattern -> item
    pattern -> reason), those items' reasons. Each row also names the intended items that made up its difference
    (intended_items_used), so a stale one shows."""
    names = list(ardusub.rows) + [n for n in uvsitl.rows if n not in ardusub.rows]
    pairs = [(name, ardusub.rows.get(name), uvsitl.rows.get(name)) for name in names]
    pairs.append(("parameters ArduSub has not (beyond SMC_, EET_, SR0_, SYSID_, VEH_, SIM_)", [],
                  unknown_to_ardusub(ardusub, uvsitl)))
    rows = []
    for name, a, b in pairs:
        equal, reason, used = same(name, a, b), intended.get(name), []
        if not equal and reason is None:
            items = item_reasons(name, intended_items or {})
            differing = differing_items(a, b)
            matches = {d: next((p for p in items if fnmatch.fnmatchcase(d, p)), None) for d in differing}
            if differing and all(matches.values()):
                used = sorted(set(matches.values()))
                reason = "; ".join(dict.fromkeys(items[p] for p in used))
        rows.append({"name": name, "ardusub": a, "uvsitl": b, "equal": equal, "intended": reason,
                     "intended_items_used": used})
    return rows


def open_rows(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The rows that differ without an intended reason."""
    return [r for r in rows if not r["equal"] and not r["intended"]]
