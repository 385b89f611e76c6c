"""End to end: a GUIDED dive flown by the real SITL over MAVLink arrives on its plan and holds the goal,
judged on the plant's truth (SIM_STATE). A case is its extra `uvsitl run` arguments and its limits."""

from __future__ import annotations

import pytest

from tests.support.dive_rig import fly_dive
from tests.support.ground_station import Gcs

GOAL_M = 12.0
FAST = ("--speedup", "max", "--set", "failsafe.gcs_enable=0")  # flat out: a station's heartbeats lag in sim time


@pytest.mark.parametrize("args, late, overshoot_m, hold_rms_m", [
    pytest.param([], 0.15, 0.1, 0.02, id="defaults"),
    pytest.param(["--environment", "harbour"], 0.25, 0.2, 0.05, id="harbour"),   # chop Hs 0.25 m Tp 3 s, current 1 N
    pytest.param(["--environment", "open-sea"], 0.25, 0.2, 0.05, id="open-sea"), # Hs 2 m Tp 8 s: e^-kz 0.47 at 12 m
])
def test_a_guided_dive_arrives_on_its_plan_and_holds(running, args, late, overshoot_m, hold_rms_m):
    """Arrival within `late` of the planned travel time, overshoot under overshoot_m, hold error RMS under
    hold_rms_m over 10 s after arrival, all on the truth."""
    with running(*FAST, *args) as sitl, Gcs(sitl) as gcs:
        dive = fly_dive(gcs, GOAL_M)
    assert dive.samples > 100, dive
    assert abs(dive.ratio - 1.0) <= late, dive
    assert dive.overshoot_m < overshoot_m, dive
    assert dive.hold_rms_m < hold_rms_m, dive
