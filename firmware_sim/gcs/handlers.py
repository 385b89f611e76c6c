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

from firmware_sim.flight.joystick import ARM, ARM_TOGGLE, DISARM, MODE_BUTTONS, Joystick, throttle_z
from firmware_sim.gcs.banner import banner
from firmware_sim.gcs.ftp import FtpServer
from firmware_sim.gcs.guided_link import GuidedLink
from firmware_sim.gcs.mission import GRIPPER_ACTIONS
from firmware_sim.gcs.mission_link import MissionLink
from firmware_sim.gcs.streams import StreamScheduler
from firmware_sim.gcs.sys_files import tasks_txt
from firmware_sim.gcs.telemetry import BUILDERS
from firmware_sim.gcs.vehicle_api import Vehicle
from firmware_sim.vehicle.modes import Mode, mode_from_number
from firmware_sim.vehicle.outbox import Outbox
from firmware_sim.vehicle.params import ParamTable
from firmware_sim.vehicle.state import VehicleState, boot_us
from firmware_sim.gcs.stream_groups import GROUPS, GROUP_BY_STREAM_ID

MAGIC_FORCE_ARM = 2989
MAGIC_FORCE_ARM_DISARM = 21196
MAX_INTERVAL_US = 2**31 - 1  # us, the longest interval MESSAGE_INTERVAL (an int32) can report back
FLIGHT_SW_VERSION = (4 << 24) | (5 << 16) | (0 << 8) | mavlink2.FIRMWARE_VERSION_TYPE_OFFICIAL
# GCS_MAVLINK_Sub::capabilities and GCS_MAVLINK's, less what this vehicle has not: attitude targets, a compass
# to calibrate, fences and rally points (ArduSub sets neither COMMAND_INT nor PARAM_ENCODE_C_CAST, though it takes
# COMMAND_INT and encodes parameters by value; ground stations know ArduPilot by its autopilot type)
CAPABILITIES = (mavlink2.MAV_PROTOCOL_CAPABILITY_MAVLINK2 | mavlink2.MAV_PROTOCOL_CAPABILITY_MISSION_INT
                | mavlink2.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT | mavlink2.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
                | mavlink2.MAV_PROTOCOL_CAPABILITY_FTP | mavlink2.MAV_PROTOCOL_CAPABILITY_FLIGHT_TERMINATION
                | mavlink2.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
                | mavlink2.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED)


def param_value(params: ParamTable, name: str) -> mavlink2.MAVLink_param_value_message:
    """PARAM_VALUE for name with param_count / param_index of the whole table (an integer one as INT32)."""
    ptype = mavlink2.MAV_PARAM_TYPE_INT32 if params.specs[name].integer else mavlink2.MAV_PARAM_TYPE_REAL32
    return mavlink2.MAVLink_param_value_message(name.encode(), params.values[name], ptype, len(params.names),
                                                params.index_of(name))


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
        self.guided = GuidedLink(vehicle, state, params, outbox)
        self.joystick = Joystick(params.values)
        state.pilot_gain = self.joystick.gain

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
            return self.guided.guided_item(msg)
        return []

    def update_send(self, now_s: float, streaming: bool) -> None:
        """GCS::update_send: the stream messages due at now_s (s), built only while something receives them
        (their deadlines run regardless, so a station gets them in phase), and the mission protocol's."""
        due = self.streams.due(now_s) if now_s >= self.streams.next_due_s else ()   # most ticks: none due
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

    def mode_or_refuse(self, mode: Mode | None, number: float, reason: str) -> int:
        """Ask the vehicle for a mode (ArduSub's custom_mode number); FAILED when refused, which the vehicle has
        said why (Sub::set_mode), or when there is no such mode ("No such mode N", notify_no_such_mode)."""
        if mode is None:
            self.outbox.refuse(f"No such mode {number:g}" if math.isfinite(number) else "No such mode")
            return mavlink2.MAV_RESULT_FAILED
        return mavlink2.MAV_RESULT_ACCEPTED if self.vehicle.set_mode(mode, reason) is None else mavlink2.MAV_RESULT_FAILED

    def _handle_param_request_list(self, msg, now_s: float) -> list:
        """The banner to the asking station (GCS_MAVLINK_Sub::send_banner, on its channel alone), then every
        parameter."""
        texts = [mavlink2.MAVLink_statustext_message(mavlink2.MAV_SEVERITY_INFO, text.encode())
                 for text in banner(self.vehicle.sysid, int(self.params.values["FRAME_CONFIG"]))]
        return texts + [param_value(self.params, name) for name in self.params.names]

    def _handle_param_request_read(self, msg, now_s: float) -> list:
        """The value asked for; none for a name or index the vehicle has not (ArduPilot answers nothing: the
        event says why)."""
        names = self.params.names
        if msg.param_index >= 0:
            if msg.param_index >= len(names):
                self.outbox.event("refusal", f"Param index {msg.param_index} out of range", "WARNING")
                return []
            return [param_value(self.params, names[msg.param_index])]
        name = msg.param_id
        if self.params.index_of(name) is None:
            self.outbox.event("refusal", f"Unknown parameter {name}", "WARNING", param=name)
            return []
        return [param_value(self.params, name)]

    def _handle_param_set(self, msg, now_s: float) -> list:
        """Set and echo a value; an unknown name gets no reply (ArduPilot's), a value out of range or not modelled is
        refused with a warning and the value kept is echoed (stricter than ArduSub, which stores any value)."""
        name, value = msg.param_id, float(msg.param_value)
        if name not in self.params.specs:
            self.outbox.event("refusal", f"Unknown parameter {name}", "WARNING", param=name, value=value)
            return []
        problem = self.params.problem(name, value)
        if problem is not None:
            self.outbox.refuse(problem, param=name, value=value)      # each problem names the parameter first
            return [param_value(self.params, name)]
        self.params.set(name, value)
        self.vehicle.param_changed(name, now_s)
        self.outbox.send(param_value(self.params, name))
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
        """A COMMAND_LONG as the COMMAND_INT it stands for (GCS_MAVLINK::convert_COMMAND_LONG_to_COMMAND_INT):
        altitude relative to home, and a location command's latitude and longitude (degrees) as degE7."""
        x, y = msg.param5, msg.param6
        if msg.command == mavlink2.MAV_CMD_DO_REPOSITION:
            x, y = (round(v * 1e7) if math.isfinite(v) else v for v in (x, y))
        cmd = _Command(msg.command, (msg.param1, msg.param2, msg.param3, msg.param4, x, y, msg.param7),
                       mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT)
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
            self.outbox.refuse("Mode change refused: custom mode flag not set")
            return mavlink2.MAV_RESULT_DENIED
        return self.mode_or_refuse(mode_from_number(custom), custom, "GCS command")

    def _cmd_mission_start(self, cmd: _Command, extra: list) -> int:
        if cmd.params[0] != 0.0 or cmd.params[1] != 0.0:
            self.outbox.refuse("Mission start: first/last item not supported")
            return mavlink2.MAV_RESULT_DENIED
        if not self.state.armed:
            self.outbox.refuse("Mission start refused: disarmed")
            return mavlink2.MAV_RESULT_FAILED
        return self.mode_or_refuse(Mode.AUTO, Mode.AUTO, "mission start")

    def _cmd_do_reposition(self, cmd: _Command, extra: list) -> int:
        return self.guided.reposition(cmd.frame, cmd.params)

    def _cmd_surface(self, cmd: _Command, extra: list) -> int:
        return self.mode_or_refuse(Mode.SURFACE, Mode.SURFACE, "GCS command")

    def _cmd_loiter_unlimited(self, cmd: _Command, extra: list) -> int:
        """MAV_CMD_NAV_LOITER_UNLIM: POSHOLD (GCS_MAVLINK_Sub::handle_MAV_CMD_NAV_LOITER_UNLIM)."""
        return self.mode_or_refuse(Mode.POSHOLD, Mode.POSHOLD, "GCS command")

    def _cmd_flight_termination(self, cmd: _Command, extra: list) -> int:
        """MAV_CMD_DO_FLIGHTTERMINATION: param1 > 0.5 disarms (GCS_MAVLINK_Sub::handle_flight_termination)."""
        if not cmd.params[0] > 0.5:
            return mavlink2.MAV_RESULT_FAILED
        self.vehicle.disarm("flight termination")
        return mavlink2.MAV_RESULT_ACCEPTED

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
        if not (math.isfinite(msg_id) and math.isfinite(interval)) or not -1 <= interval <= MAX_INTERVAL_US:
            self.outbox.refuse(f"Message interval refused for id {msg_id:g}")
            return mavlink2.MAV_RESULT_DENIED
        if not self.streams.streamable(int(msg_id)):   # GCS_MAVLINK::set_message_interval's text
            self.outbox.refuse(f"No ap_message for mavlink id ({int(msg_id)})", severity="INFO")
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
        """SET_MODE changes the mode as DO_SET_MODE does, with no COMMAND_ACK (ArduSub 4.7 sends none)."""
        self._set_mode_common(float(msg.base_mode), float(msg.custom_mode))
        return []

    def _handle_manual_control(self, msg, now_s: float) -> list:
        """GCS_MAVLINK_Sub's MANUAL_CONTROL: from our ground station (SYSID_MYGCS) to us only; the throttle through
        the joystick's gain, the buttons' functions (firmware_sim.flight.joystick); pilot input and a GCS
        heartbeat for the failsafes."""
        p = self.params.values
        if msg.get_srcSystem() != int(p["SYSID_MYGCS"]) or msg.target != self.vehicle.sysid:
            return []
        joystick, armed = self.joystick, self.state.armed
        for press in joystick.presses(int(msg.buttons), p):
            if (press.function == ARM or press.function == ARM_TOGGLE and not press.held) and not armed:
                self.vehicle.arm(force=False)
            elif (press.function == DISARM or press.function == ARM_TOGGLE and not press.held) and armed:
                self.vehicle.disarm("joystick")
            elif press.function in MODE_BUTTONS:
                self.vehicle.set_mode(MODE_BUTTONS[press.function], "joystick")
            elif not press.held and (text := joystick.step_gain(press.function, p)) is not None:
                self.outbox.announce("statustext", text, "INFO", gain=joystick.gain)
        self.state.pilot_gain = joystick.gain
        self.state.pilot_z = throttle_z(min(max(int(msg.z), 0), 1000), joystick.gain, p["JS_THR_GAIN"])
        self.vehicle.pilot_input(now_s)
        self.vehicle.gcs_heartbeat(now_s)
        return []

    def _handle_timesync(self, msg, now_s: float) -> list:
        if msg.tc1 != 0:
            return []
        return [mavlink2.MAVLink_timesync_message(boot_us(now_s) * 1000, msg.ts1)]  # ns, of the tick's us

    def _handle_position_target_global_int(self, msg, now_s: float) -> list:
        self.guided.position_target_global_int(msg)
        return []

    def _handle_position_target_local_ned(self, msg, now_s: float) -> list:
        self.guided.position_target_local_ned(msg)
        return []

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
        mavlink2.MAV_CMD_NAV_LOITER_UNLIM: _cmd_loiter_unlimited,
        mavlink2.MAV_CMD_DO_FLIGHTTERMINATION: _cmd_flight_termination,
        mavlink2.MAV_CMD_REQUEST_MESSAGE: _cmd_request_message,
        mavlink2.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: _cmd_request_capabilities,
        mavlink2.MAV_CMD_GET_HOME_POSITION: _cmd_get_home_position,
        mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL: _cmd_set_message_interval,
        mavlink2.MAV_CMD_GET_MESSAGE_INTERVAL: _cmd_get_message_interval,
        mavlink2.MAV_CMD_DO_GRIPPER: _cmd_do_gripper,
    }
