"""The end-to-end measurement of a dive over MAVLink: a GUIDED depth goal flown by a real SITL, judged on the
plant's truth (SIM_STATE) against the vehicle's own plan.

The plan is what the vehicle announces when it accepts the goal (STATUSTEXT "Plan D m: arrive in S s at t=T");
the truth is SIM_STATE, dated by the ATTITUDE the SITL sends it with (docs/sitl.md, Looking like ArduSub).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from gcs_tools.client.metrics import overshoot_m, settled_at
from tests.support.ground_station import Gcs

PLAN_TEXT = re.compile(r"Plan (?P<goal>[\d.]+) m: arrive in (?P<travel>[\d.]+) s at t=(?P<arrival>[\d.]+)")
ARRIVAL_TOLERANCE_M = 0.1   # within this of the goal, for good, is arrived (the firmware's autopilot.arrival_tolerance)
LATE_ALLOWANCE = 0.5        # the truth is recorded up to this share of the planned travel past the planned arrival


@dataclass(frozen=True)
class DiveMeasurement:
    """One GUIDED dive, times in vehicle seconds: planned_s the vehicle's planned travel time, travel_s the
    truth's (from the plan's start until it stays within ARRIVAL_TOLERANCE_M of the goal; None: never),
    overshoot_m the truth's furthest excursion beyond the goal, hold_rms_m the RMS of truth - goal over
    hold_s from the later of the truth's and the plan's arrival (the plan holds from its arrival on; before it
    the reference is still closing the last centimetres)."""

    goal_m: float
    planned_s: float
    travel_s: float | None
    overshoot_m: float
    hold_rms_m: float
    samples: int

    @property
    def ratio(self) -> float:
        """Travel time over planned travel time (nan when it never arrived)."""
        return math.nan if self.travel_s is None else self.travel_s / self.planned_s


def _plans(text: str, goal_m: float) -> bool:
    """The text announces a plan to goal_m (not the small one a hold may make when armed)."""
    plan = PLAN_TEXT.search(text)
    return plan is not None and float(plan["goal"]) == round(goal_m, 2)


def record_truth(gcs: Gcs, until_s: float, timeout_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(times s, true depths m) of the SIM_STATEs received until one dated until_s or later."""
    times: list[float] = []
    depths: list[float] = []
    stamp = [math.nan]

    def take(msg) -> bool:
        if msg.get_type() == "ATTITUDE":
            stamp[0] = msg.time_boot_ms / 1000.0
        elif not math.isnan(stamp[0]):
            times.append(stamp[0])
            depths.append(-msg.alt)
        return bool(times) and times[-1] >= until_s

    gcs.wait(["ATTITUDE", "SIM_STATE"], take, timeout_s)
    return np.array(times), np.array(depths)


def fly_dive(gcs: Gcs, goal_m: float, hold_s: float = 10.0, timeout_s: float = 120.0) -> DiveMeasurement:
    """Dive to goal_m (m) in GUIDED (Gcs.dive: SET_POSITION_TARGET_GLOBAL_INT) and measure the dive on the truth."""
    gcs.dive(goal_m, patient=False)
    plan = PLAN_TEXT.search(gcs.wait_text(lambda text: _plans(text, goal_m), timeout_s))
    planned_s, arrival_s = float(plan["travel"]), float(plan["arrival"])
    start_s = arrival_s - planned_s
    times, depths = record_truth(gcs, arrival_s + LATE_ALLOWANCE * planned_s + hold_s, timeout_s)
    during = times >= start_s
    times, depths = times[during], depths[during]
    arrived_s = settled_at(times, depths, goal_m, ARRIVAL_TOLERANCE_M)
    hold_from_s = arrival_s if arrived_s is None else max(arrived_s, arrival_s)
    hold = (times >= hold_from_s) & (times <= hold_from_s + hold_s)
    return DiveMeasurement(goal_m, planned_s, None if arrived_s is None else arrived_s - start_s,
                           overshoot_m(depths, float(depths[0]), goal_m),
                           float(np.sqrt(np.mean((depths[hold] - goal_m) ** 2))), len(times))
