"""The banner ArduSub sends a ground station that asks for the parameters (GCS_MAVLINK_Sub::send_banner on
PARAM_REQUEST_LIST): the firmware and its version, the board's unique id, the frame."""

from __future__ import annotations

import hashlib

FIRMWARE = "ArduSub V4.5.0 (uvsitl EET+SMC depth autopilot)"
# FRAME_CONFIG -> AP_Motors6DOF::get_frame_string
FRAME_NAMES = {0: "BLUEROV1", 1: "VECTORED", 2: "VECTORED_6DOF", 3: "VECTORED_6DOF_90DEG", 4: "SIMPLEROV_3",
               5: "SIMPLEROV_4", 6: "SIMPLEROV_5", 7: "CUSTOM"}


def board_id(sysid: int) -> str:
    """The simulated board's unique id, 32 hex digits as an STM32's 96-bit id is sent: stable for a system id."""
    return hashlib.md5(f"uvsitl board {sysid}".encode()).hexdigest()


def banner(sysid: int, frame_config: int) -> list[str]:
    """The banner's lines (INFO), in ArduSub's order."""
    return [FIRMWARE, board_id(sysid), f"Frame: {FRAME_NAMES.get(frame_config, 'CUSTOM')}"]
