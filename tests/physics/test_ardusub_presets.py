"""The real ArduSub SITL binary (ARDUSUB_BIN) on uvsitl's plant in every environment preset: armed, GUIDED to a
depth, then ALT_HOLD, in lockstep over `uvsitl physics --ardupilot-json`, the truth seen on Zenoh and read back
from the MCAP the physics recorded for Foxglove (mcap's reader). Short flights at 10x real time: about 15 s of wall
a preset, most of it ArduSub's estimator waiting for its GPS before GUIDED takes a position goal (~57 s for the
four on 2 cores)."""

from __future__ import annotations

import math

import pytest

from tests.support.ardupilot_rig import ARRIVAL_TOLERANCE_M, ardusub_binary, fly_guided_then_hold, recorded_truth
from uvsitl.config import load_config, presets

pytestmark = [pytest.mark.sitl, pytest.mark.long]

GOAL_M, FLOOR_CLEARANCE_M, HOLD_S, SPEEDUP = 5.0, 1.0, 5.0, 10.0
ESTIMATE_OFFSET_M = 0.15


def goal_m(environment: str) -> float:
    """GOAL_M, or FLOOR_CLEARANCE_M above the preset's floor where that is shallower (the pool's)."""
    floor_m = load_config(None, (), None, environment)["environment"]["bottom_depth"]
    return min(GOAL_M, floor_m - FLOOR_CLEARANCE_M) if math.isfinite(floor_m) else GOAL_M


@pytest.mark.parametrize("environment", sorted(presets("environment")))
def test_real_arduSub_dives_and_holds_in_every_preset_with_its_truth_on_zenoh_and_in_the_mcap(environment, tmp_path):
    ardusub_binary()
    goal, mcap = goal_m(environment), tmp_path / "truth.mcap"
    flight = fly_guided_then_hold(["--environment", environment, "--mcap", str(mcap)], "vectored", goal, HOLD_S,
                                  SPEEDUP)
    print(f"\n{environment}: {flight}")
    assert flight.travel_s is not None, flight  # GUIDED: within ARRIVAL_TOLERANCE_M of the goal for two seconds
    # ALT_HOLD keeps the depth GUIDED reached: on average within the arrival's tolerance and the waves' own RMS
    # (the storm's swell moves it decimetres to metres about its mean in a hold of half its period)
    assert abs(flight.hold_mean_m - goal) < ARRIVAL_TOLERANCE_M + flight.hold_rms_m, flight
    # its depth is the plant's within what its barometer's zeroing at the surface leaves: in waves, where the vehicle
    # is rarely still at the surface, up to ~9 cm (open sea, measured)
    assert abs(flight.estimate_offset_m) < ESTIMATE_OFFSET_M, flight
    recorded = {row["time_s"]: row for row in recorded_truth(mcap)}
    missing = [x["time_s"] for x in flight.held
               if x["time_s"] not in recorded or any(x[k] != v for k, v in recorded[x["time_s"]].items())]
    assert not missing, f"{len(missing)} of the {len(flight.held)} truth samples Zenoh brought are not in the MCAP " \
                        f"as sent, the first at {missing[0]} s"
