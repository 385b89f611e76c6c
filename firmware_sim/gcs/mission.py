"""Missions as ArduSub keeps and runs them: the MAVLink mission protocol and the AUTO-mode sequencer.

Pure logic, no sockets, no clocks: every entry point takes the simulated time in seconds.
Read from ArduPilot's GCS_MAVLink/MissionItemProtocol*.cpp, GCS_Common.cpp, AP_Mission.cpp and
ArduSub/commands_logic.cpp.

Interface (the autopilot owns one MissionStore):

``MissionStore(max_depth_m, home_lat_e7=0, home_lon_e7=0, max_items=700, home_alt_m=0.0)``
  ``handle(msg, link, now_s) -> list | None``: a received pymavlink message in, the replies for that
  link out (MISSION_*, STATUSTEXT); None when ``msg`` is not a mission message, or is a
  MISSION_ITEM(_INT) with current=2/3, which ArduPilot treats as a guided goto / altitude change.
  The caller routes: only messages addressed to this vehicle (target_system 0 or ours) come here.
  ``tick(now_s) -> list[(msg, link)]``: upload re-requests (every 1 s) and the 8 s upload timeout.
  ``items``: the stored mission, a live list of MissionItem, ``items[0]`` is home; read only.
  ``to_dicts() -> list[dict]`` / ``load_items(list[dict])`` persist it (UvsitlError on bad data).
  ``current_seq``, ``total``, ``mission_state``: the MISSION_CURRENT fields for the EXT_STAT stream.
  ``max_depth_m``: settable; items deeper than it are refused (upload) and skipped (run time).
  ``executor``: the store's MissionExecutor, reading ``items`` live as AP_Mission reads storage.

``MissionExecutor(items, max_depth_m)`` (AP_Mission's state machine plus ArduSub's callbacks)
  ``start(now_s)`` / ``resume(now_s)`` on entering AUTO (ArduSub's MIS_RESTART=0 resumes),
  ``stop()`` on leaving it, ``set_current(seq, now_s) -> bool`` (MISSION_SET_CURRENT does this),
  ``update(now_s, depth_m, arrived) -> MissionCommand | None`` every AUTO tick: a new goal when
  there is one, else None; ``arrived`` says the last goal's trajectory has ended at its target.
  ``drain_messages()``: MISSION_ITEM_REACHED and STATUSTEXT ("Reached command #2", "BAD NAV ALT
  500.00", "Delaying 5 sec") for every link. ``state``: "stopped" | "running" | "complete".
  A "done" command means the mission ended: ArduSub goes to ALT_HOLD without a position fix.

ArduPilot's behaviour kept: uploads are driven by MISSION_REQUEST (not _INT; ArduPilot still sends
it and GCSs answer with MISSION_ITEM_INT), received in place over the old mission, so a timed-out
upload leaves a mix; every global frame is accepted at upload, stored as absolute, relative to home or above
terrain (frames 0, 3, 10 on download, the _INT ones as theirs); an alt > 0 or a frame not relative to home is
refused at run time ("BAD NAV ALT"/"BAD NAV AltFrame N", the item is skipped); CONDITION_DELAY is a "do" command that
runs beside the next navigation command and only delays other do commands; a waypoint with alt 0
holds the current depth. Deliberate differences: commands ArduSub would store but not run are
refused with MAV_MISSION_UNSUPPORTED; altitudes round to the nearest cm (ArduPilot truncates,
drifting 1 cm on some round trips); RTL and the delays
run (ArduSub's start_command reads their unused location bytes and refuses them); NAV_DELAY by UTC
time of day delays 0 s (no RTC); no opaque mission id.
"""

from __future__ import annotations

import math
import struct
from dataclasses import asdict, dataclass

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from firmware_sim.errors import UvsitlError

UPLOAD_TIMEOUT_MS = 8000      # MissionItemProtocol::upload_timeout_ms
REQUEST_RESEND_MS = 1000      # wp_recv_timeout_ms without stream slowdown
LOCATION_ALT_MAX_M = 83000.0  # AP_Mission's |z| limit (INVALID_PARAM7)

NAV_COMMANDS = frozenset({mavlink2.MAV_CMD_NAV_WAYPOINT, mavlink2.MAV_CMD_NAV_LOITER_TIME,
                          mavlink2.MAV_CMD_NAV_RETURN_TO_LAUNCH, mavlink2.MAV_CMD_NAV_LAND,
                          mavlink2.MAV_CMD_NAV_DELAY})
SUPPORTED_COMMANDS = NAV_COMMANDS | {mavlink2.MAV_CMD_CONDITION_DELAY, mavlink2.MAV_CMD_DO_GRIPPER}
GRIPPER_ACTIONS = {mavlink2.GRIPPER_ACTION_RELEASE: "release", mavlink2.GRIPPER_ACTION_GRAB: "grab"}
LOCATION_COMMANDS = frozenset({mavlink2.MAV_CMD_NAV_WAYPOINT, mavlink2.MAV_CMD_NAV_LOITER_TIME,
                               mavlink2.MAV_CMD_NAV_LAND})
PARAM4_MAY_BE_NAN = frozenset({mavlink2.MAV_CMD_NAV_WAYPOINT, mavlink2.MAV_CMD_NAV_LAND})
RELATIVE, TERRAIN = mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT, mavlink2.MAV_FRAME_GLOBAL_TERRAIN_ALT
# AP_Mission::mavlink_int_to_mission_cmd's frames and the one each is stored (and downloaded) as: its Location's
# altitude is absolute, relative to home or above terrain (mission_cmd_to_mavlink_int sends 0, 3 or 10 back)
ABSOLUTE = mavlink2.MAV_FRAME_GLOBAL
STORED_FRAME = {ABSOLUTE: ABSOLUTE, mavlink2.MAV_FRAME_GLOBAL_INT: ABSOLUTE, mavlink2.MAV_FRAME_MISSION: ABSOLUTE,
                RELATIVE: RELATIVE, mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT: RELATIVE, TERRAIN: TERRAIN,
                mavlink2.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT: TERRAIN}
ALT_FRAME = {ABSOLUTE: 0, RELATIVE: 1, TERRAIN: 3}   # Location::AltFrame of each: ABSOLUTE, ABOVE_HOME, ABOVE_TERRAIN
MISSION = mavlink2.MAV_MISSION_TYPE_MISSION
INFO, WARNING = mavlink2.MAV_SEVERITY_INFO, mavlink2.MAV_SEVERITY_WARNING


@dataclass(frozen=True)
class MissionItem:
    """One stored command in MISSION_ITEM_INT terms (x, y in degE7; z in m, positive up)."""

    command: int
    frame: int = 0
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x: int = 0
    y: int = 0
    z: float = 0.0

    @property
    def alt_cm(self) -> int:
        """Altitude as AP_Mission stores it (cm, positive up; depth is -alt)."""
        return round(self.z * 100.0)


@dataclass(frozen=True)
class MissionCommand:
    """What the autopilot must do next: plan to depth_m ("goto"), stay ("hold"), surface, or stop."""

    kind: str        # "goto" | "hold" | "surface" | "done"
    depth_m: float   # goal depth (m, positive down)
    hold_s: float    # hold after arrival ("goto") or delay ("hold"), s


def _f32(value: float) -> float:
    """Round to float32, as the MAVLink fields and AP_Mission store it."""
    return struct.unpack("<f", struct.pack("<f", value))[0]


def _clamp_int(value: float, high: int) -> int:
    """C float-to-unsigned conversion as on ARM: truncate, saturate at 0 and ``high``."""
    return min(max(int(value), 0), high)


def _text(severity: int, text: str):
    return mavlink2.MAVLink_statustext_message(severity, text.encode())


def _depth_limit_text(seq: int, depth_m: float, max_depth_m: float) -> str:
    return f"Mission item #{seq} at {depth_m:.2f} m is deeper than {max_depth_m:.2f} m"


def _ms(now_s: float) -> int:
    return round(now_s * 1000.0)


def normalize_item(raw: MissionItem) -> tuple[int, MissionItem | None]:
    """AP_Mission's upload checks and storage rounding: (MAV_MISSION_RESULT, item as downloaded)."""
    params = (raw.param1, raw.param2, raw.param3, raw.param4)
    for i, value in enumerate(params):
        nan_ok = i == 3 and raw.command in PARAM4_MAY_BE_NAN
        if math.isinf(value) or (math.isnan(value) and not nan_ok):
            return mavlink2.MAV_MISSION_INVALID_PARAM1 + i, None
    if raw.command not in SUPPORTED_COMMANDS:
        return mavlink2.MAV_MISSION_UNSUPPORTED, None
    location = {}
    if raw.command in LOCATION_COMMANDS:
        if abs(raw.x) > 900_000_000:
            return mavlink2.MAV_MISSION_INVALID_PARAM5_X, None
        if abs(raw.y) > 1_800_000_000:
            return mavlink2.MAV_MISSION_INVALID_PARAM6_Y, None
        if not abs(raw.z) < LOCATION_ALT_MAX_M:
            return mavlink2.MAV_MISSION_INVALID_PARAM7, None
        if raw.frame not in STORED_FRAME:
            return mavlink2.MAV_MISSION_UNSUPPORTED_FRAME, None
        alt_cm = round(_f32(raw.z) * 100.0)
        location = {"frame": STORED_FRAME[raw.frame], "x": raw.x, "y": raw.y, "z": _f32(alt_cm / 100.0)}
    p1 = float(_clamp_int(raw.param1, 0xFFFF))
    if raw.command == mavlink2.MAV_CMD_NAV_WAYPOINT:
        return mavlink2.MAV_MISSION_ACCEPTED, MissionItem(raw.command, param1=p1, **location)
    if raw.command == mavlink2.MAV_CMD_NAV_LOITER_TIME:
        return mavlink2.MAV_MISSION_ACCEPTED, MissionItem(
            raw.command, param1=p1, param3=-1.0 if raw.param3 < 0 else 1.0,
            param4=1.0 if raw.param4 > 0 else 0.0, **location)
    if raw.command == mavlink2.MAV_CMD_NAV_LAND:
        return mavlink2.MAV_MISSION_ACCEPTED, MissionItem(
            raw.command, param1=p1, param4=-1.0 if raw.param4 < 0 else 1.0, **location)
    if raw.command == mavlink2.MAV_CMD_NAV_DELAY:
        utc = [float(_clamp_int(p, 0xFF)) for p in params[1:]]
        return mavlink2.MAV_MISSION_ACCEPTED, MissionItem(raw.command, 0, _f32(raw.param1), *utc)
    if raw.command == mavlink2.MAV_CMD_CONDITION_DELAY:
        return mavlink2.MAV_MISSION_ACCEPTED, MissionItem(raw.command, param1=_f32(raw.param1))
    if raw.command == mavlink2.MAV_CMD_DO_GRIPPER:  # param1 gripper number, param2 GRIPPER_ACTIONS
        if raw.param2 not in GRIPPER_ACTIONS:
            return mavlink2.MAV_MISSION_INVALID_PARAM2, None
        return mavlink2.MAV_MISSION_ACCEPTED, MissionItem(raw.command, param1=p1, param2=float(raw.param2))
    return mavlink2.MAV_MISSION_ACCEPTED, MissionItem(raw.command)


def _raw_item(msg) -> MissionItem:
    return MissionItem(msg.command, msg.frame, msg.param1, msg.param2, msg.param3, msg.param4,
                       msg.x, msg.y, msg.z)


def _item_int_from_item(msg) -> tuple[int, MissionItem | None]:
    """AP_Mission::convert_MISSION_ITEM_to_MISSION_ITEM_INT: degrees to degE7, with its range checks."""
    if not abs(msg.x) <= 90.0:
        return mavlink2.MAV_MISSION_INVALID_PARAM5_X, None
    if not abs(msg.y) <= 180.0:
        return mavlink2.MAV_MISSION_INVALID_PARAM6_Y, None
    return mavlink2.MAV_MISSION_ACCEPTED, MissionItem(
        msg.command, msg.frame, msg.param1, msg.param2, msg.param3, msg.param4,
        int(_f32(_f32(msg.x) * 1e7)), int(_f32(_f32(msg.y) * 1e7)), msg.z)


class MissionExecutor:
    """AP_Mission's nav/do sequencer with ArduSub's start and verify callbacks, in simulated time."""

    def __init__(self, items: list[MissionItem], max_depth_m: float):
        self._items = items
        self.max_depth_m = max_depth_m
        self._state = "stopped"
        self.messages: list = []         # MISSION_ITEM_REACHED and STATUSTEXT until drain_messages
        self._pending: tuple[str, float | None, float] | None = None
        self._goal_depth_m: float | None = None
        self.actions: list[str] = []     # gripper actions until drain_actions
        self._reset()

    def _reset(self) -> None:
        self._nav: tuple[int, MissionItem] | None = None
        self._nav_loaded = False
        self._do: tuple[int, MissionItem] | None = None
        self._do_loaded = False
        self._do_all_done = False
        self._arrival_ms: int | None = None
        self._nav_start_ms = 0
        self._nav_delay_ms = 0
        self._do_start_ms = 0
        self._do_delay_ms = 0

    @property
    def state(self) -> str:
        """AP_Mission::state(): "stopped", "running" or "complete"."""
        return self._state

    @property
    def current_seq(self) -> int:
        """Index of the current navigation command (0 when none), as MISSION_CURRENT reports it."""
        return self._nav[0] if self._nav is not None else 0

    @property
    def awaiting_arrival(self) -> bool:
        """A running goto or hold waits for the vehicle to arrive, its do commands done: until it arrives,
        update changes nothing and returns None."""
        return (self._state == "running" and bool(self._items) and self._nav_loaded and self._pending is None
                and self._arrival_ms is None and self._nav[1].command != mavlink2.MAV_CMD_NAV_DELAY
                and self._do_all_done and not self._do_loaded)

    def drain_messages(self) -> list:
        """MISSION_ITEM_REACHED and STATUSTEXT produced since the last call (for every link)."""
        out, self.messages = self.messages, []
        return out

    def drain_actions(self) -> list[str]:
        """The gripper actions ("release", "grab") of the DO_GRIPPER commands started since the last call."""
        out, self.actions = self.actions, []
        return out

    def start(self, now_s: float) -> None:
        """Run the mission from its first command (AP_Mission::start)."""
        self._state = "running"
        self._reset()
        self._goal_depth_m = None
        if not self._advance_nav(_ms(now_s)):
            self._complete()

    def stop(self) -> None:
        """Pause on leaving AUTO; resume() restarts the command that was running."""
        if self._state == "running":
            self._state = "stopped"
        self._pending = None

    def resume(self, now_s: float) -> None:
        """Continue where the mission stopped, restarting its current command (AP_Mission::resume)."""
        if self._state == "complete":
            self.start(now_s)
            return
        self._state = "running"
        if self._nav is None or self._nav[0] >= len(self._items):
            self.start(now_s)
            return
        self._nav = (self._nav[0], self._items[self._nav[0]])
        if self._do_loaded and self._do is not None:
            self.set_current(self._do[0], now_s)
        elif self._nav_loaded:
            self.set_current(self._nav[0], now_s)

    def clear(self) -> bool:
        """Forget the position in the mission before the store empties it; refused while running."""
        if self._state == "running":
            return False
        self._reset()
        return True

    def set_current(self, seq: int, now_s: float) -> bool:
        """Jump to item ``seq`` (AP_Mission::set_current_cmd); False if there is nothing to jump to."""
        if seq >= len(self._items) or len(self._items) == 1:
            return False
        self._do, self._do_loaded, self._do_all_done = None, False, False
        self._nav_loaded = False
        seq = max(seq, 1)
        if self._state != "running":
            while not self._nav_loaded:
                if seq >= len(self._items):
                    self._nav = None
                    return False
                item = self._items[seq]
                if item.command in NAV_COMMANDS:
                    self._nav, self._nav_loaded = (seq, item), True
                elif not self._do_loaded:
                    self._do, self._do_loaded = (seq, item), True
                seq += 1
            self._do_all_done = not self._do_loaded
            self._state = "stopped"
            return True
        if not self._advance_nav(_ms(now_s), seq):
            self._complete()
            return False
        return True

    def update(self, now_s: float, depth_m: float, arrived: bool) -> MissionCommand | None:
        """One AUTO tick (AP_Mission::update): verify, advance, and return a new goal if there is one; depth_m
        (m) is where the vehicle would hold, the goal of an item at altitude 0 (ArduPilot's "here")."""
        now_ms = _ms(now_s)
        if self._state != "running" or not self._items:
            return self._emit(depth_m)
        advanced = True
        if not self._nav_loaded:
            advanced = self._advance_nav(now_ms)
        elif self._pending is None and self._verify_nav(now_ms, arrived):
            self._reached(self._nav[0])
            self._nav_loaded = False
            advanced = self._advance_nav(now_ms)
        if not advanced:
            self._complete()
        elif not self._do_loaded:
            self._advance_do(now_ms)
        elif now_ms - self._do_start_ms > max(self._do_delay_ms, 0):
            self._reached(self._do[0])
            self._do_loaded = False
        return self._emit(depth_m)

    def _emit(self, depth_m: float) -> MissionCommand | None:
        if self._pending is None:
            return None
        kind, goal, hold_s = self._pending
        self._pending = None
        if kind in ("goto", "hold"):
            goal = depth_m if goal is None else goal
            self._goal_depth_m = goal
            return MissionCommand(kind, goal, hold_s)
        self._goal_depth_m = 0.0
        return MissionCommand(kind, 0.0, 0.0)

    def _reached(self, seq: int) -> None:
        self.messages.append(mavlink2.MAVLink_mission_item_reached_message(seq))

    def _complete(self) -> None:
        self._state = "complete"
        self._pending = ("done", 0.0, 0.0)

    def _advance_nav(self, now_ms: int, start: int = 0) -> bool:
        """AP_Mission::advance_current_nav_cmd: start the next nav command, loading the first do command."""
        if self._state != "running" or self._nav_loaded:
            return False
        self._do, self._do_loaded, self._do_all_done = None, False, False
        seq = start if start > 0 else (self._nav[0] + 1 if self._nav is not None else 1)
        while not self._nav_loaded:
            if seq >= len(self._items):
                return False
            item = self._items[seq]
            if item.command in NAV_COMMANDS:
                self._nav = (seq, item)
                self._nav_loaded = self._start_nav(seq, item, now_ms)
            elif not self._do_loaded:
                self._do, self._do_loaded = (seq, item), True
                self._start_do(item, now_ms)
            seq += 1
        self._do_all_done = not self._do_loaded
        return True

    def _advance_do(self, now_ms: int) -> None:
        """AP_Mission::advance_current_do_cmd: the next do command before the next nav command."""
        if self._do_all_done:
            return
        seq = self._do[0] + 1 if self._do is not None else 1
        if seq < len(self._items) and self._items[seq].command not in NAV_COMMANDS:
            self._do, self._do_loaded = (seq, self._items[seq]), True
            self._start_do(self._items[seq], now_ms)
        else:
            self._do_all_done = True

    def _start_do(self, item: MissionItem, now_ms: int) -> None:
        """Sub::start_command for a do command: CONDITION_DELAY waits param1 s; DO_GRIPPER acts at once
        (ArduSub's do_gripper, AP_Gripper release or grab), done at the next update."""
        self._do_start_ms = now_ms
        self._do_delay_ms = int(item.param1 * 1000.0) if item.command == mavlink2.MAV_CMD_CONDITION_DELAY else 0
        if item.command == mavlink2.MAV_CMD_DO_GRIPPER:
            self.actions.append(GRIPPER_ACTIONS[int(item.param2)])

    def _start_nav(self, seq: int, item: MissionItem, now_ms: int) -> bool:
        """Sub::start_command: refuse what cannot run underwater, else set the goal and its timers."""
        if item.command in LOCATION_COMMANDS:
            if item.alt_cm > 0:
                self.messages.append(_text(WARNING, f"BAD NAV ALT {item.alt_cm:.2f}"))
                return False
            if item.frame != RELATIVE:
                self.messages.append(_text(WARNING, f"BAD NAV AltFrame {ALT_FRAME[item.frame]}"))
                return False
            if -item.alt_cm / 100.0 > self.max_depth_m:
                self.messages.append(_text(WARNING, _depth_limit_text(seq, -item.alt_cm / 100.0,
                                                                  self.max_depth_m)))
                return False
        self._arrival_ms = None
        depth = -item.alt_cm / 100.0 if item.alt_cm != 0 else None
        if item.command in (mavlink2.MAV_CMD_NAV_WAYPOINT, mavlink2.MAV_CMD_NAV_LOITER_TIME):
            self._pending = ("goto", depth, item.param1)
        elif item.command == mavlink2.MAV_CMD_NAV_DELAY:
            self._nav_start_ms = now_ms
            self._nav_delay_ms = int(item.param1 * 1000.0) if item.param1 > 0 else 0
            self.messages.append(_text(INFO, f"Delaying {self._nav_delay_ms // 1000} sec"))
            self._pending = ("hold", self._goal_depth_m, self._nav_delay_ms / 1000.0)
        else:
            self._pending = ("surface", 0.0, 0.0)
        return True

    def _verify_nav(self, now_ms: int, arrived: bool) -> bool:
        """Sub::verify_command for the running nav command: arrival, then its hold or delay."""
        seq, item = self._nav
        if item.command == mavlink2.MAV_CMD_NAV_DELAY:
            return now_ms - self._nav_start_ms > self._nav_delay_ms
        if self._arrival_ms is None:
            if not arrived:
                return False
            self._arrival_ms = now_ms
        if item.command in (mavlink2.MAV_CMD_NAV_LAND, mavlink2.MAV_CMD_NAV_RETURN_TO_LAUNCH):
            return True
        if (now_ms - self._arrival_ms) // 1000 < item.param1:
            return False
        if item.command == mavlink2.MAV_CMD_NAV_WAYPOINT:
            self.messages.append(_text(INFO, f"Reached command #{seq}"))
        return True


@dataclass
class _Upload:
    """An upload in progress (MissionItemProtocol's receiving state)."""

    link: int
    sysid: int
    compid: int
    next_seq: int
    last_seq: int
    last_receive_ms: int
    last_request_ms: int


class MissionStore:
    """The stored mission and ArduPilot's MISSION_* protocol over it (MissionItemProtocol_Waypoints)."""

    def __init__(self, max_depth_m: float, home_lat_e7: int = 0, home_lon_e7: int = 0,
                 max_items: int = 700, home_alt_m: float = 0.0):
        self.home = MissionItem(mavlink2.MAV_CMD_NAV_WAYPOINT, mavlink2.MAV_FRAME_GLOBAL,
                                x=home_lat_e7, y=home_lon_e7, z=_f32(home_alt_m))
        self.max_items = max_items
        self.items: list[MissionItem] = []
        self.executor = MissionExecutor(self.items, max_depth_m)
        self._upload: _Upload | None = None
        self._warned_request = False
        self._warned_item = False

    @property
    def max_depth_m(self) -> float:
        """Deepest item accepted at upload and run (m)."""
        return self.executor.max_depth_m

    @max_depth_m.setter
    def max_depth_m(self, value: float) -> None:
        self.executor.max_depth_m = value

    @property
    def current_seq(self) -> int:
        """MISSION_CURRENT.seq: the current navigation command."""
        return self.executor.current_seq

    @property
    def total(self) -> int:
        """MISSION_CURRENT.total: stored items without home."""
        return max(len(self.items) - 1, 0)

    @property
    def mission_state(self) -> int:
        """MISSION_CURRENT.mission_state (GCS_MAVLINK::mission_state)."""
        if len(self.items) <= 1:
            return mavlink2.MISSION_STATE_NO_MISSION
        return {"stopped": mavlink2.MISSION_STATE_NOT_STARTED, "running": mavlink2.MISSION_STATE_ACTIVE,
                "complete": mavlink2.MISSION_STATE_COMPLETE}[self.executor.state]

    def to_dicts(self) -> list[dict]:
        """The mission for the caller to persist (item 0 is home)."""
        return [asdict(item) for item in self.items]

    def load_items(self, dicts: list[dict]) -> None:
        """Replace the mission with a persisted one; UvsitlError (and nothing changed) if any item is bad."""
        loaded = []
        for seq, entry in enumerate(dicts):
            try:
                raw = MissionItem(**entry)
                if not all(isinstance(v, int) for v in (raw.command, raw.frame, raw.x, raw.y)):
                    raise TypeError("command, frame, x and y must be integers")
                result, item = normalize_item(raw)
            except (TypeError, ValueError, ArithmeticError) as exc:
                raise UvsitlError(f"stored mission item {seq} is malformed: {exc}") from None
            if result != mavlink2.MAV_MISSION_ACCEPTED:
                name = mavlink2.enums["MAV_MISSION_RESULT"][result].name
                raise UvsitlError(f"stored mission item {seq} refused: {name}")
            loaded.append(self.home if seq == 0 else item)
        self.items[:] = loaded

    def handle(self, msg, link: int, now_s: float) -> list | None:
        """Answer one mission message from ``link``; None if it is not one this store handles."""
        handler = {
            "MISSION_COUNT": self._on_count, "MISSION_ITEM_INT": self._on_item,
            "MISSION_ITEM": self._on_item, "MISSION_REQUEST_LIST": self._on_request_list,
            "MISSION_REQUEST_INT": self._on_request, "MISSION_REQUEST": self._on_request,
            "MISSION_CLEAR_ALL": self._on_clear_all, "MISSION_SET_CURRENT": self._on_set_current,
            "MISSION_WRITE_PARTIAL_LIST": self._on_partial_list, "MISSION_ACK": lambda *_: [],
        }.get(msg.get_type())
        return None if handler is None else handler(msg, link, _ms(now_s))

    @property
    def uploading(self) -> bool:
        """An upload is in progress (tick may re-request or cancel it)."""
        return self._upload is not None

    def tick(self, now_s: float) -> list[tuple[object, int]]:
        """Re-request the awaited item each second; cancel an upload silent for 8 s."""
        up = self._upload
        if up is None:
            return []
        now_ms = _ms(now_s)
        if now_ms - up.last_receive_ms > UPLOAD_TIMEOUT_MS:
            self._upload = None
            ack = mavlink2.MAVLink_mission_ack_message(
                up.sysid, up.compid, mavlink2.MAV_MISSION_OPERATION_CANCELLED, MISSION)
            return [(_text(WARNING, "Mission upload timeout"), up.link), (ack, up.link)]
        if now_ms - up.last_request_ms > REQUEST_RESEND_MS:
            return [(self._request_next(now_ms), up.link)]
        return []

    @staticmethod
    def _ack(msg, result: int, mission_type: int = MISSION):
        return mavlink2.MAVLink_mission_ack_message(msg.get_srcSystem(), msg.get_srcComponent(),
                                                    result, mission_type)

    def _request_next(self, now_ms: int):
        up = self._upload
        up.last_request_ms = now_ms
        return mavlink2.MAVLink_mission_request_message(up.sysid, up.compid, up.next_seq, MISSION)

    def _begin_upload(self, msg, link: int, first: int, last: int, now_ms: int) -> list:
        self._upload = _Upload(link, msg.get_srcSystem(), msg.get_srcComponent(), first, last,
                               now_ms, now_ms)
        self._warned_request = self._warned_item = False
        return [self._request_next(now_ms)]

    def _cancel_upload(self, msg) -> bool:
        """MissionItemProtocol::cancel_upload: only the uploader may restart its own upload."""
        up = self._upload
        if up is not None and (msg.get_srcSystem(), msg.get_srcComponent()) != (up.sysid, up.compid):
            return False
        self._upload = None
        return True

    def _transfer_complete(self, msg) -> list:
        self._upload = None
        return [_text(INFO, "Flight plan received"), self._ack(msg, mavlink2.MAV_MISSION_ACCEPTED)]

    def _on_count(self, msg, link: int, now_ms: int) -> list:
        if msg.mission_type != MISSION:
            return [self._ack(msg, mavlink2.MAV_MISSION_UNSUPPORTED, msg.mission_type)]
        if not self._cancel_upload(msg):
            return [self._ack(msg, mavlink2.MAV_MISSION_DENIED)]
        if msg.count > self.max_items:
            return [self._ack(msg, mavlink2.MAV_MISSION_NO_SPACE),
                    _text(WARNING, f"Only {self.max_items} items are supported")]
        del self.items[msg.count:]
        if msg.count == 0:
            return self._transfer_complete(msg)
        return self._begin_upload(msg, link, 0, msg.count - 1, now_ms)

    def _on_partial_list(self, msg, link: int, now_ms: int) -> list:
        if msg.mission_type != MISSION:
            return [self._ack(msg, mavlink2.MAV_MISSION_UNSUPPORTED, msg.mission_type)]
        if self._upload is not None:
            return [self._ack(msg, mavlink2.MAV_MISSION_DENIED)]
        count = len(self.items)
        if msg.start_index > count or msg.end_index > count or msg.end_index < msg.start_index \
                or msg.start_index < 0:
            return [_text(WARNING, "Flight plan update rejected"),
                    self._ack(msg, mavlink2.MAV_MISSION_ERROR)]
        return self._begin_upload(msg, link, msg.start_index, msg.end_index, now_ms)

    def _on_item(self, msg, link: int, now_ms: int) -> list | None:
        replies = []
        result, raw = ((mavlink2.MAV_MISSION_ACCEPTED, _raw_item(msg)) if msg.get_type() == "MISSION_ITEM_INT"
                       else _item_int_from_item(msg))
        if result != mavlink2.MAV_MISSION_ACCEPTED:
            return [self._ack(msg, result, msg.mission_type)]
        if msg.mission_type == MISSION and msg.current in (2, 3):
            return None
        if msg.mission_type != MISSION:
            return [self._ack(msg, mavlink2.MAV_MISSION_UNSUPPORTED, msg.mission_type)]
        if msg.get_type() == "MISSION_ITEM" and not self._warned_item:
            self._warned_item = True
            replies.append(_text(WARNING, "got MISSION_ITEM; GCS should send MISSION_ITEM_INT"))
        up = self._upload
        if up is None:
            return replies + [self._ack(msg, mavlink2.MAV_MISSION_ERROR)]
        if msg.seq != up.next_seq:
            return replies + [self._ack(msg, mavlink2.MAV_MISSION_INVALID_SEQUENCE)]
        if (msg.get_srcSystem(), msg.get_srcComponent()) != (up.sysid, up.compid):
            return replies + [self._ack(msg, mavlink2.MAV_MISSION_DENIED)]
        result, item = ((mavlink2.MAV_MISSION_ERROR, None) if msg.seq > len(self.items)
                        else normalize_item(raw))
        if result == mavlink2.MAV_MISSION_ACCEPTED and msg.seq > 0 and item.frame == RELATIVE \
                and -item.alt_cm / 100.0 > self.max_depth_m:
            result = mavlink2.MAV_MISSION_INVALID_PARAM7
            replies.append(_text(WARNING, _depth_limit_text(msg.seq, -item.alt_cm / 100.0,
                                                            self.max_depth_m)))
        if result != mavlink2.MAV_MISSION_ACCEPTED:
            self._upload = None
            return replies + [self._ack(msg, result)]
        item = self.home if msg.seq == 0 else item
        if msg.seq < len(self.items):
            self.items[msg.seq] = item
        else:
            self.items.append(item)
        up.last_receive_ms = now_ms
        up.next_seq += 1
        if up.next_seq > up.last_seq:
            return replies + self._transfer_complete(msg)
        return replies + [self._request_next(now_ms)]

    def _on_request_list(self, msg, link: int, now_ms: int) -> list:
        if msg.mission_type != MISSION:
            return [self._ack(msg, mavlink2.MAV_MISSION_UNSUPPORTED, msg.mission_type)]
        if self._upload is not None:
            return [self._ack(msg, mavlink2.MAV_MISSION_DENIED)]
        return [mavlink2.MAVLink_mission_count_message(msg.get_srcSystem(), msg.get_srcComponent(),
                                                       len(self.items), MISSION)]

    def _on_request(self, msg, link: int, now_ms: int) -> list:
        """MISSION_REQUEST_INT, and MISSION_REQUEST for old GCSs (answered with MISSION_ITEM, degrees)."""
        if msg.mission_type != MISSION:
            return []
        is_int = msg.get_type() == "MISSION_REQUEST_INT"
        if is_int and self._upload is not None:
            return [self._ack(msg, mavlink2.MAV_MISSION_DENIED)]
        sysid, compid = msg.get_srcSystem(), msg.get_srcComponent()
        if msg.seq != 0 and msg.seq >= len(self.items):
            count = [mavlink2.MAVLink_mission_count_message(sysid, compid, len(self.items), MISSION)]
            return (count if is_int else []) + [self._ack(msg, mavlink2.MAV_MISSION_INVALID_SEQUENCE)]
        item = self.home if msg.seq == 0 else self.items[msg.seq]
        current = int(msg.seq == self.executor.current_seq and msg.seq != 0)
        if is_int:
            return [mavlink2.MAVLink_mission_item_int_message(
                sysid, compid, msg.seq, item.frame, item.command, current, 1, item.param1,
                item.param2, item.param3, item.param4, item.x, item.y, item.z, MISSION)]
        replies = [mavlink2.MAVLink_mission_item_message(
            sysid, compid, msg.seq, item.frame, item.command, current, 1, item.param1, item.param2,
            item.param3, item.param4, _f32(_f32(item.x) * _f32(1e-7)),
            _f32(_f32(item.y) * _f32(1e-7)), item.z, MISSION)]
        if not self._warned_request:
            self._warned_request = True
            replies.append(_text(WARNING, "got MISSION_REQUEST; use MISSION_REQUEST_INT!"))
        return replies

    def _on_clear_all(self, msg, link: int, now_ms: int) -> list:
        if msg.mission_type != MISSION:
            return [self._ack(msg, mavlink2.MAV_MISSION_UNSUPPORTED, msg.mission_type)]
        if not self._cancel_upload(msg):
            return [self._ack(msg, mavlink2.MAV_MISSION_DENIED), self._ack(msg, mavlink2.MAV_MISSION_ERROR)]
        if not self.executor.clear():
            return [self._ack(msg, mavlink2.MAV_MISSION_ERROR)]
        self.items.clear()
        self._upload = None
        return [self._ack(msg, mavlink2.MAV_MISSION_ACCEPTED)]     # no text: ArduSub says nothing on a clear

    def _on_set_current(self, msg, link: int, now_ms: int) -> list:
        """MISSION_SET_CURRENT: jump; answered by MISSION_CURRENT echoing the requested seq, else silence."""
        if not self.executor.set_current(msg.seq, now_ms / 1000.0):
            return []
        return [mavlink2.MAVLink_mission_current_message(msg.seq, self.total, self.mission_state,
                                                         int(self.executor.state == "running"))]
