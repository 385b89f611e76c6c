"""Flying dive steps with a Vehicle: one at a time in GUIDED, or as an uploaded mission in AUTO.

Both record the depth-axis telemetry and return one StepResult per step (vehicle time throughout, so
the figures are the same at any SITL speedup).
"""

from __future__ import annotations

import re
import sys
from collections.abc import Sequence
from typing import TextIO

from gcs_tools.metrics import StepResult, step_result
from gcs_tools.mission_file import MissionStep, to_mission_items
from gcs_tools.progress import DepthProgress
from gcs_tools.telemetry import TelemetrySeries
from gcs_tools.vehicle import CommandRefused, StatusText, Vehicle, depth_state

# Vehicle-time rates (Hz) the plots and progress need; a vehicle that refuses one keeps its default.
STREAM_RATES_HZ = {"GLOBAL_POSITION_INT": 10.0, "POSITION_TARGET_GLOBAL_INT": 10.0, "NAMED_VALUE_FLOAT": 10.0,
                   "BATTERY_STATUS": 2.0}
# A plan announcement such as "EET plan I: 12.0 m, arrive in 14.3 s"
_PLANNED = re.compile(r"\bplan\b.*?\b(?:arriv\w*|eta)\b\D*?(\d+(?:\.\d+)?)\s*s\b", re.IGNORECASE)


def planned_travel_s(texts: Sequence[StatusText]) -> float | None:
    """The travel time (s) of the latest plan the vehicle announced in texts (None if it announced none)."""
    for status in reversed(texts):
        match = _PLANNED.search(status.text)
        if match:
            return float(match.group(1))
    return None


def start_recording(vehicle: Vehicle) -> TelemetrySeries:
    """Ask for the streams the metrics need and record every message into a new series."""
    for name, rate in STREAM_RATES_HZ.items():
        try:
            vehicle.set_message_interval(name, rate)
        except CommandRefused:
            pass  # a real ArduSub has no NAMED_VALUE_FLOAT thrust; its plots just lack that panel
    series = TelemetrySeries()
    vehicle.listeners.append(series.feed)
    vehicle.wait_for("GLOBAL_POSITION_INT", 10.0, what="the first depth report")
    return series


def _progress(step: MissionStep, index: int, vehicle: Vehicle, stream: TextIO) -> DepthProgress:
    now = vehicle.depth()
    return DepthProgress(f"step {index} {step.label}", now.depth_m if now else 0.0, step.depth_m, stream)


def fly_guided_step(vehicle: Vehicle, series: TelemetrySeries, step: MissionStep, index: int,
                    timeout_s: float, stream: TextIO = sys.stdout) -> StepResult:
    """Set the step's depth goal in GUIDED, wait for arrival (progress bar), hold, and summarise it."""
    start_s, texts = vehicle.time_s, len(vehicle.statustexts)
    progress = _progress(step, index, vehicle, stream)
    vehicle.goto_depth(step.depth_m)
    series.add("goal_m", start_s, step.depth_m)
    try:
        arrival = vehicle.wait_arrival(step.depth_m, timeout_s, step.tolerance_m, progress)
    finally:
        progress.close()
    vehicle.wait_time(step.hold_s, timeout_s)
    return step_result(series, step.label, step.depth_m, start_s, vehicle.time_s, arrival.time_s,
                       planned_travel_s(vehicle.texts_since(texts)))


def fly_guided(vehicle: Vehicle, series: TelemetrySeries, steps: Sequence[MissionStep], timeout_s: float,
               stream: TextIO = sys.stdout) -> list[StepResult]:
    """Arm, GUIDED, and every step in turn."""
    vehicle.arm()
    vehicle.set_mode("GUIDED")
    return [fly_guided_step(vehicle, series, step, i, timeout_s, stream) for i, step in enumerate(steps, start=1)]


def fly_auto(vehicle: Vehicle, series: TelemetrySeries, steps: Sequence[MissionStep], timeout_s: float,
             stream: TextIO = sys.stdout) -> list[StepResult]:
    """Upload the steps as a mission, arm, MISSION_START, and follow MISSION_ITEM_REACHED step by step.

    Item i + 1 is step i (item 0 is home). A step ends hold_s after the vehicle reports it reached.
    """
    vehicle.upload_mission(to_mission_items(list(steps)))
    vehicle.arm()
    start_s, texts = vehicle.time_s, len(vehicle.statustexts)
    vehicle.start_mission()
    results = []
    for index, step in enumerate(steps, start=1):
        series.add("goal_m", start_s, step.depth_m)
        progress = _progress(step, index, vehicle, stream)
        arrival_s: list[float] = []

        def reached(msg, seq=index, step=step, progress=progress, arrival_s=arrival_s) -> bool:
            if msg.get_type() == "GLOBAL_POSITION_INT":
                state = depth_state(msg)
                progress(state)
                if not arrival_s and abs(state.depth_m - step.depth_m) <= step.tolerance_m:
                    arrival_s.append(state.time_s)
                return False
            return msg.seq == seq

        try:
            vehicle.wait_for(("GLOBAL_POSITION_INT", "MISSION_ITEM_REACHED"), timeout_s, reached,
                             what=f"MISSION_ITEM_REACHED {index} ({step.label})")
        finally:
            progress.close()
        reached_s = vehicle.time_s
        vehicle.wait_time(step.hold_s, timeout_s)
        end_s = vehicle.time_s
        results.append(step_result(series, step.label, step.depth_m, start_s, end_s,
                                   arrival_s[0] if arrival_s else reached_s,
                                   planned_travel_s(vehicle.texts_since(texts))))
        start_s, texts = end_s, len(vehicle.statustexts)
    return results
