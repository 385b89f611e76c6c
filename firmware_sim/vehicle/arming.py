"""The pre-arm checks ArduSub runs (AP_Arming_Sub), those ARMING_CHECK enables (AP_Arming::check_enabled)."""

from __future__ import annotations

from firmware_sim.vehicle.params import ARMING_CHECK_ALL, ARMING_CHECK_BARO, ARMING_CHECK_BATTERY
from firmware_sim.vehicle.state import VehicleState


def check_enabled(arming_check: float, bit: int) -> bool:
    """ARMING_CHECK enables this pre-arm check: its bit or 1 (all) set."""
    return bool(int(arming_check) & (ARMING_CHECK_ALL | bit))


def prearm_problem(arming_check: float, state: VehicleState) -> str | None:
    """The first failing pre-arm check arming_check (ARMING_CHECK) enables, as its STATUSTEXT; None when arming
    may go ahead."""
    if check_enabled(arming_check, ARMING_CHECK_BARO) and not state.depth_healthy:
        return "PreArm: Depth sensor error"
    if check_enabled(arming_check, ARMING_CHECK_BATTERY) and state.battery_failsafe:
        return "PreArm: Battery failsafe"
    return None
