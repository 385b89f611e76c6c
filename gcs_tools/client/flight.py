"""Flying dive steps with a Vehicle: one at a time in GUIDED, or as an uploaded mission in AUTO.

Both record the depth-axis telemetry and return one StepResult per step (vehicle time throughout, so
the figures are the same at any SITL speedup); fly_mission flies a mission either way and disarms.
"""

from __future__ import annotations

import re
import sys
from collections.abc import Iterator, Sequence
from typing import TextIO

from gcs_tools.client.metrics import StepResult, step_result
from gcs_tools.client.mission_file import MissionStep, to_mission_items
from gcs_tools.client.progress import DepthProgress
from gcs_tools.client.protocol.ardusub import depth_state
from gcs_tools.client.protocol.errors import CommandRefused
from gcs_tools.client.protocol.statustext import StatusText
from gcs_tools.client.telemetry import TelemetrySeries
from gcs_tools.client.vehicle import Vehicle
from gcs_tools.errors import GcsError

# Vehicle-time rates (Hz) the plots and progress need; a vehicle that refuses one keeps its default.
STREAM_RATES_HZ = {"GLOBAL_POSITION_INT": 10.0, "POSITION_TARGET_GLOBAL_INT": 10.0, "NAMED_VALUE_FLOAT": 10.0,
                   "BATTERY_STATUS": 2.0}
# uvsitl's plan announcement, "Plan 12.00 m: arrive in 13.4 s"
_PLANNED = re.compile(r"\bplan\s+(-?\d+(?:\.\d+)?)\s*m\b.*?\barriv\w*\b\D*?(\d+(?:\.\d+)?)\s*s\b", re.IGNORECASE)


def find_plan(texts: Sequence[StatusText], goal_m: float) -> tuple[int, float] | None:
    """(index in texts, planned travel s) of the first plan announced for goal_m; None if there is none."""
    for index, status in enumerate(texts):
        match = _PLANNED.search(status.text)
        if match and abs(float(match.group(1)) - goal_m) < 0.01:
            return index, float(match.group(2))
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
        vehicle.wait_arrival(step.depth_m, timeout_s, step.tolerance_m, progress)
    finally:
        progress.close()
    vehicle.wait_time(step.hold_s, timeout_s)
    plan = find_plan(vehicle.texts_since(texts), step.depth_m)
    return step_result(series, step.label, step.depth_m, step.tolerance_m, start_s, vehicle.time_s,
                       plan[1] if plan else None)


def fly_guided(vehicle: Vehicle, series: TelemetrySeries, steps: Sequence[MissionStep], timeout_s: float,
               stream: TextIO = sys.stdout) -> Iterator[StepResult]:
    """Arm, GUIDED, and every step in turn; yields each step's result as it ends."""
    vehicle.arm()
    vehicle.set_mode("GUIDED")
    for index, step in enumerate(steps, start=1):
        yield fly_guided_step(vehicle, series, step, index, timeout_s, stream)


def fly_auto(vehicle: Vehicle, series: TelemetrySeries, steps: Sequence[MissionStep], timeout_s: float,
             stream: TextIO = sys.stdout) -> Iterator[StepResult]:
    """Upload the steps as a mission, arm, MISSION_START, and follow MISSION_ITEM_REACHED step by step;
    yields each step's result as it ends.

    Item 0 is home, then each step's item, after its DO_GRIPPER when it releases. As in ArduPilot,
    MISSION_ITEM_REACHED comes once a waypoint's hold is over, which ends its step; a surface step (NAV_LAND,
    no hold of its own) waits hold_s more.
    """
    vehicle.upload_mission(to_mission_items(list(steps)))
    vehicle.arm()
    start_s, texts = vehicle.time_s, len(vehicle.statustexts)
    vehicle.start_mission()
    item = 0
    for index, step in enumerate(steps, start=1):
        item += 1 + step.release
        series.add("goal_m", start_s, step.depth_m)
        progress = _progress(step, index, vehicle, stream)

        def reached(msg, seq=item, progress=progress) -> bool:
            if msg.get_type() == "GLOBAL_POSITION_INT":
                progress(depth_state(msg))
                return False
            return msg.seq == seq

        try:
            vehicle.wait_for(("GLOBAL_POSITION_INT", "MISSION_ITEM_REACHED"), timeout_s, reached,
                             what=f"MISSION_ITEM_REACHED {item} ({step.label})", while_armed=True)
        finally:
            progress.close()
        if step.depth_m == 0.0:
            vehicle.wait_time(step.hold_s, timeout_s)
        end_s = vehicle.time_s
        plan = find_plan(vehicle.texts_since(texts), step.depth_m)  # the next plan may share this tick
        yield step_result(series, step.label, step.depth_m, step.tolerance_m, start_s, end_s,
                          plan[1] if plan else None)
        start_s, texts = end_s, (texts + plan[0] + 1 if plan else texts)


FLY = {"auto": fly_auto, "guided": fly_guided}  # a mission's flying mode -> how its steps are flown


class MissionAborted(GcsError):
    """A step failed (refusal, timeout, lost link); carries the steps done and the telemetry so far."""

    def __init__(self, cause: GcsError, results: list[StepResult], series: TelemetrySeries):
        super().__init__(f"step {len(results) + 1}: {cause}")
        self.results, self.series = results, series


def fly_mission(vehicle: Vehicle, steps: Sequence[MissionStep], mode: str, timeout_s: float,
                stream: TextIO) -> tuple[list[StepResult], TelemetrySeries]:
    """Fly the steps in mode, then disarm; the results and the recorded telemetry (MissionAborted on failure)."""
    series = start_recording(vehicle)
    results: list[StepResult] = []
    try:
        results.extend(FLY[mode](vehicle, series, steps, timeout_s, stream))
        vehicle.disarm()
    except GcsError as exc:
        raise MissionAborted(exc, results, series) from None
    return results, series
