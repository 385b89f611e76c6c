"""ArduSub flight modes: numbers (ArduSub/mode.h), names as ground stations show them, HEARTBEAT base_mode bits."""

from __future__ import annotations

import math
from enum import IntEnum

from pymavlink.dialects.v20 import ardupilotmega as mavlink2


class Mode(IntEnum):
    """ArduSub's custom_mode numbers."""

    STABILIZE = 0
    ACRO = 1
    ALT_HOLD = 2
    AUTO = 3
    GUIDED = 4
    CIRCLE = 7
    SURFACE = 9
    POSHOLD = 16
    MANUAL = 19
    MOTOR_DETECT = 20
    SURFTRAK = 21


# The modes that hold or fly to a depth (ArduSub: those that need the depth sensor, requires_altitude()).
DEPTH_CONTROLLED: frozenset[Mode] = frozenset({Mode.ALT_HOLD, Mode.GUIDED, Mode.AUTO, Mode.SURFACE, Mode.SURFTRAK,
                                               Mode.CIRCLE, Mode.POSHOLD})
# The modes that need a horizontal position (ArduSub's requires_GPS(), mode.h)
REQUIRES_POSITION: frozenset[Mode] = frozenset({Mode.AUTO, Mode.GUIDED, Mode.CIRCLE, Mode.POSHOLD})
_GUIDED_FLAG_MODES = frozenset({Mode.AUTO, Mode.GUIDED, Mode.CIRCLE, Mode.POSHOLD})
_BASE = (mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mavlink2.MAV_MODE_FLAG_STABILIZE_ENABLED
         | mavlink2.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED)


def mode_name(mode: Mode) -> str:
    """The mode's name as ArduSub's texts give it (Mode::name(): MOTOR_DETECT's is "MOTORDETECT")."""
    return "MOTORDETECT" if mode == Mode.MOTOR_DETECT else mode.name


def entry_problem(mode: Mode, current: Mode, position_ok: bool, depth_healthy: bool, has_mission: bool) -> str | None:
    """Why ArduSub's Sub::set_mode refuses to enter mode from current, in its words (None: it may): the mode's
    requires_GPS() without a position, requires_altitude() without a depth from a mode without it, AUTO without a
    mission (ModeAuto::init's text, no colon)."""
    name = mode_name(mode)
    if mode in REQUIRES_POSITION and not position_ok:
        return f"Mode change failed: {name} requires position"
    if mode in DEPTH_CONTROLLED and current not in DEPTH_CONTROLLED and not depth_healthy:
        return f"Mode change failed: {name} need alt estimate"
    if mode == Mode.AUTO and not has_mission:
        return f"Flight mode change failed {name}"
    return None


def base_mode(mode: Mode, armed: bool) -> int:
    """HEARTBEAT.base_mode as GCS_MAVLINK_Sub::base_mode builds it: 81, + GUIDED_ENABLED, + SAFETY_ARMED."""
    bits = _BASE
    if mode in _GUIDED_FLAG_MODES:
        bits |= mavlink2.MAV_MODE_FLAG_GUIDED_ENABLED
    if armed:
        bits |= mavlink2.MAV_MODE_FLAG_SAFETY_ARMED
    return bits


def mode_from_number(value: float) -> Mode | None:
    """The Mode for a custom_mode number (a float from a command parameter), or None if ArduSub has none."""
    if not math.isfinite(value) or value != int(value):
        return None
    try:
        return Mode(int(value))
    except ValueError:
        return None
