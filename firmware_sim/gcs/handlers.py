"""The ground-station side of the firmware: every MAVLink message and command it handles, as ArduSub's
GCS_Mavlink.cpp / GCS_MAVLink_Sub.cpp and GCS_Common.cpp do.

GcsMavlink is an object the autopilot holds, as ArduSub holds its GCS_MAVLINK_Sub: it owns what is the GCS
side's (the stream schedule, the FTP server), reads and sets the parameters, and acts on the vehicle (modes,
arming, depth goals, failsafe inputs) only through the small Vehicle protocol (firmware_sim.gcs.vehicle_api)
the autopilot implements. What it has to say goes to the vehicle's Outbox.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from firmware_sim.gcs.ftp import FtpServer
from firmware_sim.gcs.mission import GRIPPER_ACTIONS
from firmware_sim.gcs.mission_link import MissionLink
from firmware_sim.gcs.streams import StreamScheduler
from firmware_sim.gcs.sys_files import tasks_txt
from firmware_sim.gcs.vehicle_api import Vehicle
from firmware_sim.vehicle.modes import Mode, mode_from_number
from firmware_sim.vehicle.stream_groups import GROUPS, GROUP_BY_STREAM_ID
from firmware_sim.gcs.telemetry import BUILDERS
from firmware_sim.vehicle.outbox import Outbox
from firmware_sim.vehicle.params import ParamTable
from firmware_sim.vehicle.state import VehicleState

MAGIC_FORCE_ARM = 2989
MAGIC_FORCE_ARM_DISARM = 21196
MAX_INTERVAL_US = 2**31 - 1  # us, the longest interval MESSAGE_INTERVAL (an int32) can report back
FLIGHT_SW_VERSION = (4 << 24) | (5 << 16) | (0 << 8) | mavlink2.FIRMWARE_VERSION_TYPE_OFFICIAL
CAPABILITIES = (mavlink2.MAV_PROTOCOL_CAPABILITY_MAVLINK2 | mavlink2.MAV_PROTOCOL_CAPABILITY_MISSION_INT
                | mavlink2.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT
                | mavlink2.MAV_PROTOCOL_CAPABILITY_COMMAND_INT | mavlink2.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
                | mavlink2.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST
                | mavlink2.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
                | mavlink2.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED)
_RELATIVE_ALT_FRAMES = (mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT, mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)
_REPOSITION_FRAMES = _RELATIVE_ALT_FRAMES + (mavlink2.MAV_FRAME_GLOBAL, mavlink2.MAV_FRAME_GLOBAL_INT)
_LOCAL_FRAMES = (mavlink2.MAV_FRAME_LOCAL_NED, mavlink2.MAV_FRAME_LOCAL_OFFSET_NED, mavlink2.MAV_FRAME_BODY_NED,
                 mavlink2.MAV_FRAME_BODY_OFFSET_NED, mavlink2.MAV_FRAME_BODY_FRD)
_Z_IGNORE = mavlink2.POSITION_TARGET_TYPEMASK_Z_IGNORE
_ACC_IGNORE = (mavlink2.POSITION_TARGET_TYPEMASK_AX_IGNORE | mavlink2.POSITION_TARGET_TYPEMASK_AY_IGNORE
               | mavlink2.POSITION_TARGET_TYPEMASK_AZ_IGNORE)


@dataclass(frozen=True)
class _Command:
    """COMMAND_LONG and COMMAND_INT in one shape: params 1-7 as floats, the frame (COMMAND_LONG: relative alt)."""

    command: int
    params: tuple[float, float, float, float, float, float, float]
    frame: int


class GcsMavlink:
    """The vehicle's MAVLink handler (see the module docstring): handle_message dispatches on the type."""

    def __init__(self, vehicle: Vehicle, state: VehicleState, params: ParamTable, mission: MissionLink,
                 outbox: Outbox) -> None:
        self.vehicle, self.state, self.params, self.mission, self.outbox = vehicle, state, params, mission, outbox
        self.streams = StreamScheduler({g.param: params.values["SR0_" + g.param] for g in GROUPS})
        self.ftp = FtpServer(params, {"tasks.txt": lambda: tasks_txt(self.streams)})

    def handle_message(self, msg, link: int, now_s: float) -> list:
        """Handle one received message; returns the replies for the link it came from."""
        self.vehicle.note_time(now_s)
        target = getattr(msg, "target_system", None)
        if target is not None and target not in (0, self.vehicle.sysid):
            return []
        component = getattr(msg, "target_component", None)
        if component is not None and component not in (0, mavlink2.MAV_COMP_ID_AUTOPILOT1):
            return []
        if msg.get_type() == "FILE_TRANSFER_PROTOCOL":
            return self.ftp.replies(msg, link, now_s)      # sessions are per link, so not in _HANDLERS
        handler = self._HANDLERS.get(msg.get_type())
        if handler is not None:
            return handler(self, msg, now_s)
        replies = self.mission.handle(msg, link, now_s)
        if replies is not None:
            return replies
        if msg.get_type() in ("MISSION_ITEM", "MISSION_ITEM_INT"):
            return self._handle_guided_item(msg)
        return []

    def update_send(self, now_s: float, streaming: bool) -> None:
        """GCS::update_send: the stream messages due at now_s (s), built only while something receives them
        (their deadlines run regardless, so a station gets them in phase), and the mission protocol's."""
        due = self.streams.due(now_s)
        if due and streaming:
            self.refresh_mission_state()
            st, send = self.state, self.outbox.send
            for msg_id in due:
                for msg in BUILDERS[msg_id](st):
                    send(msg)
        self.outbox.messages.extend(self.mission.drain_outgoing(now_s))

    def refresh_mission_state(self) -> None:
        """The mission's current item, count and state into the vehicle state, for MISSION_CURRENT."""
        st = self.state
        st.mission_seq, st.mission_total, st.mission_state = self.mission.current()

    def mode_or_refuse(self, mode: Mode | None, reason: str) -> int:
        """Ask the vehicle for a mode; a refusal is announced and FAILED (GCS_MAVLINK::_set_mode_common)."""
        problem = self.vehicle.set_mode(mode, reason)
        if problem is None:
            return mavlink2.MAV_RESULT_ACCEPTED
        self.outbox.refuse(f"Flight mode change failed: {problem}")
        return mavlink2.MAV_RESULT_FAILED

    def _handle_param_request_list(self, msg, now_s: float) -> list:
        return [self.params.value_message(name) for name in self.params.names]

    def _handle_param_request_read(self, msg, now_s: float) -> list:
        names = self.params.names
        if msg.param_index >= 0:
            if msg.param_index >= len(names):
                self.outbox.refuse(f"Param index {msg.param_index} out of range")
                return []
            return [self.params.value_message(names[msg.param_index])]
        name = msg.param_id
        if self.params.index_of(name) is None:
            self.outbox.refuse(f"Unknown parameter {name}")
            return []
        return [self.params.value_message(name)]

    def _handle_param_set(self, msg, now_s: float) -> list:
        name, value = msg.param_id, float(msg.param_value)
        problem = self.params.problem(name, value)
        if problem is not None:
            self.outbox.refuse(problem, param=name, value=value)      # each problem names the parameter first
            return [self.params.value_message(name)] if name in self.params.specs else []
        self.params.set(name, value)
        self.vehicle.param_changed(name, now_s)
        self.outbox.send(self.params.value_message(name))
        return []

    def _handle_request_data_stream(self, msg, now_s: float) -> list:
        rate = float(min(msg.req_message_rate, self.params.specs["SR0_EXTRA1"].max)) if msg.start_stop else 0.0
        if msg.req_stream_id == mavlink2.MAV_DATA_STREAM_ALL:
            groups = [g for g in GROUPS if g.param != "PARAMS"]
        elif msg.req_stream_id in GROUP_BY_STREAM_ID:
            groups = [GROUP_BY_STREAM_ID[msg.req_stream_id]]
        else:
            return []
        for g in groups:
            self.params.set("SR0_" + g.param, rate, persist=False)
            self.streams.set_group_rate(g.param, rate, now_s)
        return []

    def _handle_command_long(self, msg, now_s: float) -> list:
        cmd = _Command(msg.command, (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6,
                                     msg.param7), mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT)
        return self._run_command(cmd, msg)

    def _handle_command_int(self, msg, now_s: float) -> list:
        cmd = _Command(msg.command, (msg.param1, msg.param2, msg.param3, msg.param4, float(msg.x), float(msg.y),
                                     msg.z), msg.frame)
        return self._run_command(cmd, msg)

    def _run_command(self, cmd: _Command, msg) -> list:
        handler = self._COMMANDS.get(cmd.command)
        extra: list = []
        result = mavlink2.MAV_RESULT_UNSUPPORTED if handler is None else handler(self, cmd, extra)
        ack = mavlink2.MAVLink_command_ack_message(cmd.command, result, 0, 0, msg.get_srcSystem(),
                                                   msg.get_srcComponent())
        return [ack, *extra]

    def _cmd_arm_disarm(self, cmd: _Command, extra: list) -> int:
        p1, p2 = cmd.params[0], cmd.params[1]
        if p1 == 1.0:
            return self.vehicle.arm(force=p2 in (MAGIC_FORCE_ARM, MAGIC_FORCE_ARM_DISARM))
        if p1 == 0.0:
            self.vehicle.disarm("GCS command")
            return mavlink2.MAV_RESULT_ACCEPTED
        return mavlink2.MAV_RESULT_UNSUPPORTED

    def _cmd_do_set_mode(self, cmd: _Command, extra: list) -> int:
        return self._set_mode_common(cmd.params[0], cmd.params[1])

    def _set_mode_common(self, base: float, custom: float) -> int:
        """GCS_MAVLINK::_set_mode_common: only custom modes are understood."""
        if not math.isfinite(base) or not int(base) & mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            self.outbox.refuse("Flight mode change failed: custom mode flag not set")
            return mavlink2.MAV_RESULT_DENIED
        return self.mode_or_refuse(mode_from_number(custom), "GCS command")

    def _cmd_mission_start(self, cmd: _Command, extra: list) -> int:
        if cmd.params[0] != 0.0 or cmd.params[1] != 0.0:
            self.outbox.refuse("Mission start: first/last item not supported")
            return mavlink2.MAV_RESULT_DENIED
        if not self.state.armed:
            self.outbox.refuse("Mission start refused: disarmed")
            return mavlink2.MAV_RESULT_FAILED
        return self.mode_or_refuse(Mode.AUTO, "mission start")

    def _cmd_do_reposition(self, cmd: _Command, extra: list) -> int:
        change_mode = int(cmd.params[1]) & mavlink2.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE if math.isfinite(
            cmd.params[1]) else 0
        if self.state.mode != Mode.GUIDED and not change_mode:
            self.outbox.refuse("Reposition refused: not in GUIDED")
            return mavlink2.MAV_RESULT_DENIED
        if cmd.frame not in _REPOSITION_FRAMES:
            self.outbox.refuse(f"Reposition refused: frame {cmd.frame} not supported")
            return mavlink2.MAV_RESULT_DENIED
        depth = -cmd.params[6]
        problem = self.vehicle.goal_problem(depth)
        if problem is not None:
            self.outbox.refuse(f"Depth goal refused: {problem}", source="reposition", depth_m=depth)
            return mavlink2.MAV_RESULT_DENIED
        if self.state.mode != Mode.GUIDED:
            mode_problem = self.vehicle.set_mode(Mode.GUIDED, "reposition")
            if mode_problem is not None:
                self.outbox.refuse(f"Flight mode change failed: {mode_problem}")
                return mavlink2.MAV_RESULT_FAILED
        return self.vehicle.request_goal(depth, "reposition")

    def _cmd_surface(self, cmd: _Command, extra: list) -> int:
        return self.mode_or_refuse(Mode.SURFACE, "GCS command")

    def _cmd_request_message(self, cmd: _Command, extra: list) -> int:
        msg_id = int(cmd.params[0]) if math.isfinite(cmd.params[0]) else -1
        if msg_id == mavlink2.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            extra.append(self._autopilot_version())
        elif msg_id in BUILDERS:
            self.refresh_mission_state()
            extra.extend(BUILDERS[msg_id](self.state))
        else:
            return mavlink2.MAV_RESULT_FAILED   # silently, as GCS_MAVLINK: GCSs probe for messages (GIMBAL_*, ...)
        return mavlink2.MAV_RESULT_ACCEPTED

    def _cmd_get_home_position(self, cmd: _Command, extra: list) -> int:
        extra.extend(BUILDERS[mavlink2.MAVLINK_MSG_ID_HOME_POSITION](self.state))
        return mavlink2.MAV_RESULT_ACCEPTED

    def _cmd_request_capabilities(self, cmd: _Command, extra: list) -> int:
        if cmd.params[0] != 1.0:
            return mavlink2.MAV_RESULT_FAILED        # as GCS_MAVLINK: param1 must be 1
        extra.append(self._autopilot_version())
        return mavlink2.MAV_RESULT_ACCEPTED

    def _cmd_set_message_interval(self, cmd: _Command, extra: list) -> int:
        msg_id, interval = cmd.params[0], cmd.params[1]
        if not (math.isfinite(msg_id) and math.isfinite(interval)) or not -1 <= interval <= MAX_INTERVAL_US \
                or not self.streams.streamable(int(msg_id)):
            self.outbox.refuse(f"Message interval refused for id {msg_id:g}")
            return mavlink2.MAV_RESULT_DENIED
        self.streams.set_message_interval(int(msg_id), interval, self.outbox.now_s)
        return mavlink2.MAV_RESULT_ACCEPTED

    def _cmd_get_message_interval(self, cmd: _Command, extra: list) -> int:
        msg_id = int(cmd.params[0]) if math.isfinite(cmd.params[0]) else -1
        if not self.streams.streamable(msg_id):
            return mavlink2.MAV_RESULT_DENIED
        interval = self.streams.interval_s(msg_id)
        extra.append(mavlink2.MAVLink_message_interval_message(msg_id, -1 if math.isinf(interval)
                                                               else int(round(interval * 1e6))))
        return mavlink2.MAV_RESULT_ACCEPTED

    def _cmd_do_gripper(self, cmd: _Command, extra: list) -> int:
        """MAV_CMD_DO_GRIPPER as GCS_MAVLINK::handle_command_do_gripper: param1 the gripper (ignored: there is
        one), param2 the action (GRIPPER_ACTION_RELEASE or _GRAB), any other FAILED."""
        action = GRIPPER_ACTIONS.get(int(cmd.params[1])) if math.isfinite(cmd.params[1]) else None
        if action is None:
            return mavlink2.MAV_RESULT_FAILED
        self.outbox.send(*self.mission.gripper(action))
        return mavlink2.MAV_RESULT_ACCEPTED

    def _autopilot_version(self) -> mavlink2.MAVLink_autopilot_version_message:
        return mavlink2.MAVLink_autopilot_version_message(CAPABILITIES, FLIGHT_SW_VERSION, 0, 0, 0, [0] * 8, [0] * 8,
                                                          [0] * 8, 0, 0, self.vehicle.sysid)

    def _handle_heartbeat(self, msg, now_s: float) -> list:
        if msg.get_srcSystem() == int(self.params.values["SYSID_MYGCS"]):
            self.vehicle.gcs_heartbeat(now_s)
        return []

    def _handle_set_mode(self, msg, now_s: float) -> list:
        result = self._set_mode_common(float(msg.base_mode), float(msg.custom_mode))
        return [mavlink2.MAVLink_command_ack_message(mavlink2.MAV_CMD_DO_SET_MODE, result, 0, 0, msg.get_srcSystem(),
                                                     msg.get_srcComponent())]

    def _handle_manual_control(self, msg, now_s: float) -> list:
        if msg.target != self.vehicle.sysid:
            return []
        self.state.pilot_z = min(max(int(msg.z), 0), 1000)
        self.vehicle.pilot_input(now_s)
        return []

    def _handle_timesync(self, msg, now_s: float) -> list:
        if msg.tc1 != 0:
            return []
        return [mavlink2.MAVLink_timesync_message(int(now_s * 1e9), msg.ts1)]

    def _handle_position_target_global_int(self, msg, now_s: float) -> list:
        """SET_POSITION_TARGET_GLOBAL_INT as GCS_MAVLINK_Sub: alt (m, up) is the goal in GUIDED and ALT_HOLD."""
        mode = self.state.mode
        if mode not in (Mode.GUIDED, Mode.ALT_HOLD):
            self.outbox.refuse(f"Depth target ignored in {mode.name}")
            return []
        if msg.type_mask & _Z_IGNORE:
            return []
        if mode == Mode.GUIDED:
            if (msg.type_mask & _ACC_IGNORE) != _ACC_IGNORE:
                self.outbox.refuse("Guided: acceleration targets not supported")
                return []
            if msg.coordinate_frame not in _RELATIVE_ALT_FRAMES:
                self.outbox.refuse(f"Guided: frame {msg.coordinate_frame} not supported")
                return []
            if abs(msg.lat_int) > 900_000_000 or abs(msg.lon_int) > 1_800_000_000:
                self.outbox.refuse("Guided: invalid lat/lon")
                return []
        self.vehicle.request_goal(-float(msg.alt), "position_target_global_int")
        return []

    def _handle_position_target_local_ned(self, msg, now_s: float) -> list:
        """SET_POSITION_TARGET_LOCAL_NED in GUIDED: z (m, down), offset frames relative to the current depth."""
        if self.state.mode != Mode.GUIDED:
            self.outbox.refuse(f"Depth target ignored in {self.state.mode.name}")
            return []
        if msg.coordinate_frame not in _LOCAL_FRAMES:
            self.outbox.refuse(f"Guided: frame {msg.coordinate_frame} not supported")
            return []
        if msg.type_mask & _Z_IGNORE or (msg.type_mask & _ACC_IGNORE) != _ACC_IGNORE:
            return []
        depth = float(msg.z)
        if msg.coordinate_frame != mavlink2.MAV_FRAME_LOCAL_NED:
            depth += self.state.depth_m
        self.vehicle.request_goal(depth, "position_target_local_ned")
        return []

    def _handle_guided_item(self, msg) -> list:
        """MISSION_ITEM(_INT) with current=2 (guided goto) or 3 (altitude change): a depth goal in GUIDED."""
        if msg.current not in (2, 3):
            result = mavlink2.MAV_MISSION_UNSUPPORTED
        elif self.state.mode != Mode.GUIDED:
            self.outbox.refuse(f"Guided goto ignored in {self.state.mode.name}")
            result = mavlink2.MAV_MISSION_ERROR
        elif msg.frame not in _RELATIVE_ALT_FRAMES:
            self.outbox.refuse(f"Guided: frame {msg.frame} not supported")
            result = mavlink2.MAV_MISSION_UNSUPPORTED_FRAME
        else:
            accepted = self.vehicle.request_goal(-float(msg.z), "guided_goto") == mavlink2.MAV_RESULT_ACCEPTED
            result = mavlink2.MAV_MISSION_ACCEPTED if accepted else mavlink2.MAV_MISSION_ERROR
        return [mavlink2.MAVLink_mission_ack_message(msg.get_srcSystem(), msg.get_srcComponent(), result,
                                                     mavlink2.MAV_MISSION_TYPE_MISSION)]

    _HANDLERS = {
        "HEARTBEAT": _handle_heartbeat,
        "COMMAND_LONG": _handle_command_long,
        "COMMAND_INT": _handle_command_int,
        "SET_MODE": _handle_set_mode,
        "MANUAL_CONTROL": _handle_manual_control,
        "TIMESYNC": _handle_timesync,
        "SET_POSITION_TARGET_GLOBAL_INT": _handle_position_target_global_int,
        "SET_POSITION_TARGET_LOCAL_NED": _handle_position_target_local_ned,
        "PARAM_REQUEST_LIST": _handle_param_request_list,
        "PARAM_REQUEST_READ": _handle_param_request_read,
        "PARAM_SET": _handle_param_set,
        "REQUEST_DATA_STREAM": _handle_request_data_stream,
    }
    _COMMANDS = {
        mavlink2.MAV_CMD_COMPONENT_ARM_DISARM: _cmd_arm_disarm,
        mavlink2.MAV_CMD_DO_SET_MODE: _cmd_do_set_mode,
        mavlink2.MAV_CMD_MISSION_START: _cmd_mission_start,
        mavlink2.MAV_CMD_DO_REPOSITION: _cmd_do_reposition,
        mavlink2.MAV_CMD_NAV_LAND: _cmd_surface,
        mavlink2.MAV_CMD_NAV_RETURN_TO_LAUNCH: _cmd_surface,
        mavlink2.MAV_CMD_REQUEST_MESSAGE: _cmd_request_message,
        mavlink2.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: _cmd_request_capabilities,
        mavlink2.MAV_CMD_GET_HOME_POSITION: _cmd_get_home_position,
        mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL: _cmd_set_message_interval,
        mavlink2.MAV_CMD_GET_MESSAGE_INTERVAL: _cmd_get_message_interval,
        mavlink2.MAV_CMD_DO_GRIPPER: _cmd_do_gripper,
    }
