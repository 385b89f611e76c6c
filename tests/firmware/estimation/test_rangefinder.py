"""The firmware's rangefinder messages from its state, as GCS_Common's send_distance_sensor / send_rangefinder."""

from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import ardupilotmega as M

from firmware_sim.autopilot import Autopilot
from firmware_sim.vehicle.config import FirmwareConfig
from firmware_sim.estimation.rangefinder import RangefinderConfig, filter_fresh, filter_range
from firmware_sim.vehicle.state import VehicleState
from firmware_sim.gcs.telemetry import distance_sensor, rangefinder, sensor_status


def _state(range_m: float | None) -> VehicleState:
    return VehicleState(rangefinder=True, range_m=range_m, range_min_m=0.5, range_max_m=30.0)


def test_every_reading_is_sent_in_or_out_of_range_with_the_mavlink_backends_unknown_signal_quality():
    (inside,), (near,), (none,) = (distance_sensor(_state(r)) for r in (7.25, 0.3, math.inf))
    assert (inside.current_distance, inside.signal_quality, inside.orientation) == (725, 0, 25)
    assert (near.current_distance, near.signal_quality) == (30, 0)       # closer than RNGFND1_MIN_CM
    assert (none.current_distance, none.signal_quality) == (3001, 0)     # no echo: past RNGFND1_MAX_CM
    assert [m.distance for r in (7.25, math.inf) for m in rangefinder(_state(r))] == [7.25, 30.01]


def test_distance_sensor_waits_for_a_reading_rangefinder_does_not_and_sys_status_says_which():
    assert distance_sensor(_state(None)) == ()
    assert [m.distance for m in rangefinder(_state(None))] == [0.0]   # send_rangefinder: the instance exists
    assert distance_sensor(VehicleState(range_m=5.0)) == () == rangefinder(VehicleState(range_m=5.0))  # TYPE 0
    laser = M.MAV_SYS_STATUS_SENSOR_LASER_POSITION
    assert [tuple(bool(bits & laser) for bits in sensor_status(st)) for st in
            (VehicleState(), _state(None), _state(math.inf))] == [(False,) * 3, (True, True, False), (True,) * 3]


def test_the_rngfnd1_parameters_set_what_is_reported():
    ap = Autopilot(FirmwareConfig(rangefinder=RangefinderConfig(fitted=True)))
    assert [ap.params.values[n] for n in ("RNGFND1_TYPE", "RNGFND1_ORIENT", "RNGFND1_MIN_CM", "RNGFND1_MAX_CM")] == \
        [10, 25, 50, 3000]
    assert ap.state.rangefinder and (ap.state.range_min_m, ap.state.range_max_m) == (0.5, 30.0)
    assert not Autopilot(FirmwareConfig()).state.rangefinder   # ArduSub's default: none


def test_only_the_modelled_rangefinder_types_are_accepted():
    ap = Autopilot(FirmwareConfig())
    assert ap.params.problem("RNGFND1_TYPE", 10) is None and ap.params.problem("RNGFND1_TYPE", 0) is None
    assert ap.params.problem("RNGFND1_TYPE", 1) == "RNGFND1_TYPE: 1 not modelled, only 0, 10"


def test_the_range_surftrak_follows_is_low_passed_at_a_quarter_hz_and_restarts_after_a_second():
    f = None
    for k in range(400):   # 1 s at 400 Hz of a step from 8 m to 9 m
        f = filter_range(f, k / 400.0, 8.0 if k == 0 else 9.0)
    assert f.range_m == pytest.approx(9.0 - math.exp(-2.0 * math.pi * 0.25 * 1.0), abs=0.01)  # tau = 0.64 s
    assert filter_fresh(f, f.time_s + 0.9) and not filter_fresh(f, f.time_s + 1.1)
    assert filter_range(f, f.time_s + 1.1, 5.0).range_m == 5.0   # a stale filter restarts at the reading
