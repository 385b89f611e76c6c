"""Failsafes as ArduSub's failsafe.cpp: GCS heartbeat, pilot input, depth limit, battery, depth sensor."""

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from firmware_sim.vehicle.failsafe import DEPTH_LIMIT_MARGIN_M
from tests.support.firmware_rig import Rig

CRITICAL = mavlink2.MAV_STATE_CRITICAL


def param(rig: Rig, name: str, value: float) -> None:
    """Set name to value by PARAM_SET, which the firmware must take."""
    rig.set_param(name, value)
    assert rig.ap.param_values()[name] == value


def diving_rig(fs_gcs_enable: int) -> Rig:
    rig = Rig()
    param(rig, "FS_GCS_ENABLE", fs_gcs_enable)
    rig.run(2.0, gcs_heartbeat=True)
    rig.arm()
    rig.set_mode("GUIDED")
    rig.goal_global(3.0)
    rig.run(2.0, gcs_heartbeat=True)
    rig.clear()
    return rig


@pytest.mark.parametrize("enable, mode, armed", [(2, "GUIDED", False), (3, "ALT_HOLD", True), (4, "SURFACE", True),
                                                 (1, "GUIDED", True)])
def test_gcs_heartbeat_loss_triggers_the_configured_action(enable, mode, armed):
    rig = diving_rig(enable)
    rig.run(4.0)
    assert not rig.events_of("failsafe")                 # FS_GCS_TIMEOUT is 5 s from the last heartbeat
    rig.run(2.0)
    assert len(rig.events_of("failsafe")) == 1
    assert "MYGCS: 255, heartbeat lost" in rig.texts()
    snap = rig.ap.snapshot()
    assert snap["mode"] == mode and snap["armed"] is armed and snap["failsafe"] == ["gcs"]
    assert rig.received("HEARTBEAT")[-1].system_status == CRITICAL


def test_gcs_failsafe_clears_when_the_heartbeat_returns():
    rig = diving_rig(3)
    rig.run(7.0)
    assert rig.ap.snapshot()["failsafe"] == ["gcs"]
    rig.run(2.0, gcs_heartbeat=True)
    assert rig.ap.snapshot()["failsafe"] == []
    assert rig.received("HEARTBEAT")[-1].system_status == mavlink2.MAV_STATE_ACTIVE


def test_no_gcs_failsafe_without_a_first_heartbeat_or_while_disarmed():
    rig = Rig()
    rig.arm()
    rig.run(8.0)
    assert rig.ap.snapshot()["armed"] and not rig.events_of("failsafe")
    rig.ack(mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 0)
    rig.run(1.0, gcs_heartbeat=True)
    rig.run(7.0)
    assert "MYGCS: 255, heartbeat lost" in rig.texts()    # warned, but nothing to act on while disarmed
    assert not rig.events_of("failsafe") and rig.ap.snapshot()["failsafe"] == []


def test_gcs_failsafe_disabled():
    rig = diving_rig(0)
    rig.run(8.0)
    assert rig.ap.snapshot()["armed"] and not rig.events_of("failsafe")


def test_the_depth_limit_surfaces_the_vehicle():
    rig = Rig()
    param(rig, "FS_DEPTH_MAX", 1.5)
    rig.arm()
    rig.send(mavlink2.MAVLink_manual_control_message(1, 0, 0, 0, 0, 0))      # full down
    assert rig.run_until(lambda r: r.events_of("failsafe"), timeout_s=20.0)
    assert rig.z > 1.5 + DEPTH_LIMIT_MARGIN_M
    assert rig.ap.snapshot()["mode"] == "SURFACE" and rig.ap.snapshot()["failsafe"] == ["depth"]
    assert any("Depth limit" in t for t in rig.texts())


def test_low_battery_runs_batt_fs_low_act():
    rig = Rig()
    param(rig, "BATT_CAPACITY", 20)
    param(rig, "BATT_LOW_MAH", 19)
    param(rig, "BATT_FS_LOW_ACT", 2)
    rig.arm()
    assert rig.run_until(lambda r: r.events_of("failsafe"), timeout_s=60.0)
    trip = rig.events_of("failsafe")[0]
    assert trip["failsafe"] == "battery_low" and trip["text"].startswith("Battery 1 is low")
    assert not rig.ap.snapshot()["armed"]
    assert rig.arm() == mavlink2.MAV_RESULT_FAILED


def test_a_battery_failsafe_whose_surface_is_refused_keeps_the_vehicle_armed():
    rig = Rig()
    param(rig, "BATT_CAPACITY", 20)
    param(rig, "BATT_CRT_MAH", 19)
    param(rig, "BATT_FS_CRT_ACT", 3)  # surface
    rig.arm()
    rig.depth_healthy = False  # SURFACE needs the depth sensor, as ArduSub's ModeSurface::init
    assert rig.run_until(lambda r: any(e["failsafe"] == "battery_critical" for e in r.events_of("failsafe")),
                         timeout_s=60.0)
    rig.run(0.5)
    snap = rig.ap.snapshot()
    assert snap["armed"] and snap["mode"] != "SURFACE" and "battery_critical" in snap["failsafe"]
    assert any("Flight mode change failed" in t for t in rig.texts())


def test_a_depth_sensor_dropout_falls_back_to_manual():
    rig = Rig()
    rig.arm()
    rig.set_mode("ALT_HOLD")
    rig.depth_healthy = False
    rig.run(0.5)
    assert "Depth sensor error!" in rig.texts()
    assert rig.ap.snapshot()["mode"] == "MANUAL" and "sensor" in rig.ap.snapshot()["failsafe"]
    assert rig.set_mode("GUIDED") == mavlink2.MAV_RESULT_FAILED
    rig.depth_healthy = True
    rig.run(0.5)
    assert rig.set_mode("GUIDED") == mavlink2.MAV_RESULT_ACCEPTED


@pytest.mark.parametrize("action, armed", [(1, True), (2, False)])
def test_lost_pilot_input_neutralises_or_disarms(action, armed):
    rig = Rig()
    param(rig, "FS_PILOT_INPUT", action)
    rig.arm()
    rig.send(mavlink2.MAVLink_manual_control_message(1, 0, 0, 800, 0, 0))
    rig.run(1.0)
    assert rig.thrust < 0.0
    rig.run(3.0)
    assert "Lost manual control" in rig.texts()
    assert rig.ap.snapshot()["armed"] is armed
    assert rig.thrust == 0.0
