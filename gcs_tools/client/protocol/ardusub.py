"""What ArduSub's MAVLink means to a ground station: its mode numbers, a vehicle's heartbeat, the depth in
GLOBAL_POSITION_INT and in a ground station's goals (positive down here; MAVLink's altitude is -depth), the
battery's energy, NAMED_VALUE_FLOAT names, message ids and enum names."""

from __future__ import annotations

from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from gcs_tools.client.protocol.errors import VehicleError

# ArduSub mode numbers (ArduSub/mode.h); pymavlink's mode_mapping_sub stops at MANUAL.
ARDUSUB_MODES: dict[str, int] = {
    "STABILIZE": 0, "ACRO": 1, "ALT_HOLD": 2, "AUTO": 3, "GUIDED": 4, "CIRCLE": 7, "SURFACE": 9,
    "POSHOLD": 16, "MANUAL": 19, "MOTOR_DETECT": 20, "SURFTRAK": 21,
}
MODE_NAMES: dict[int, str] = {number: name for name, number in ARDUSUB_MODES.items()}


@dataclass(frozen=True)
class DepthState:
    """Depth (m, positive down) and vertical velocity (m/s, positive down) at vehicle time (s since boot)."""

    time_s: float
    depth_m: float
    velocity_mps: float


def depth_state(msg) -> DepthState:
    """DepthState of a GLOBAL_POSITION_INT (relative_alt is -depth in mm, vz positive down in cm/s)."""
    return DepthState(msg.time_boot_ms / 1000.0, -msg.relative_alt / 1000.0, msg.vz / 100.0)


_ABSOLUTE_FRAMES = (mavlink2.MAV_FRAME_GLOBAL, mavlink2.MAV_FRAME_GLOBAL_INT)


def home_alt_m(global_position_int) -> float:
    """Home's altitude above mean sea level (m), the water surface's: GLOBAL_POSITION_INT's alt less relative_alt."""
    return (global_position_int.alt - global_position_int.relative_alt) / 1000.0


def depth_goal(msg, home_alt: float = 0.0) -> float | None:
    """The depth goal (m, positive down) a ground station's message sets: a COMMAND_INT DO_REPOSITION or a
    SET_POSITION_TARGET_GLOBAL_INT that does not ignore its altitude, whose altitude is -depth above home, or home's
    altitude (home_alt, m above mean sea level) less the depth in the absolute frames; else None."""
    kind = msg.get_type()
    if kind == "COMMAND_INT" and msg.command == mavlink2.MAV_CMD_DO_REPOSITION:
        alt, frame = msg.z, msg.frame
    elif kind == "SET_POSITION_TARGET_GLOBAL_INT" and not msg.type_mask & mavlink2.POSITION_TARGET_TYPEMASK_Z_IGNORE:
        alt, frame = msg.alt, msg.coordinate_frame
    else:
        return None
    return home_alt - alt if frame in _ABSOLUTE_FRAMES else -alt


def energy_consumed_j(battery_status) -> float | None:
    """Energy drawn from the battery since boot (J) of a BATTERY_STATUS (energy_consumed in hJ, -1: unknown)."""
    if battery_status.energy_consumed < 0:
        return None
    return battery_status.energy_consumed * 100.0


def is_vehicle_heartbeat(msg) -> bool:
    """A HEARTBEAT from a vehicle's autopilot (not from another ground station)."""
    return msg.type != mavlink2.MAV_TYPE_GCS and msg.autopilot != mavlink2.MAV_AUTOPILOT_INVALID


def is_armed(heartbeat) -> bool:
    """Whether a HEARTBEAT says the motors are armed."""
    return bool(heartbeat.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED)


def mode_name(custom_mode: int) -> str:
    """ArduSub's name of a mode number (the number itself when unknown)."""
    return MODE_NAMES.get(custom_mode, str(custom_mode))


def named_value_name(msg) -> str:
    """The name of a NAMED_VALUE_FLOAT without its NUL padding."""
    name = msg.name if isinstance(msg.name, str) else msg.name.decode(errors="replace")
    return name.rstrip("\x00")


def enum_name(enum: str, value: int, prefix: str) -> str:
    """The name of a MAVLink enum value without its prefix (the number itself when unknown)."""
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
