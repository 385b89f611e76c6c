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
    for _ in range(300):                    # full down, streamed as a joystick does (its loss would disarm)
        rig.send(mavlink2.MAVLink_manual_control_message(1, 0, 0, 0, 0, 0))
        if rig.run_until(lambda r: r.events_of("failsafe"), timeout_s=0.1):
            break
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
    assert "Mode change failed: SURFACE need alt estimate" in rig.texts()       # Sub::set_mode's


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


def test_enclosure_pressure_and_temperature_failsafes_trip_as_ardusubs():
    """Sub::failsafe_internal_pressure_check (and _temperature_): above FS_PRESS_MAX for 2 s the flag (HEARTBEAT
    CRITICAL), the WARNING 30 s after the last good reading and every 30 s; off by default; disabling it after
    leaves the flag latched, as ArduSub's early return does. SCALED_PRESSURE carries the board barometer's reading."""
    rig = Rig()
    rig.enclosure = (106_000.0, 70.0)               # above 105000 Pa and 62 degC
    rig.run(5.0)
    assert rig.ap.snapshot()["failsafe"] == [] and not rig.texts()       # FS_PRESS_ENABLE, FS_TEMP_ENABLE 0
    press = rig.received("SCALED_PRESSURE")[-1]
    assert press.press_abs == pytest.approx(1060.0) and press.temperature == 7000
    param(rig, "FS_PRESS_ENABLE", 1)
    param(rig, "FS_TEMP_ENABLE", 1)
    rig.run(1.5)
    assert rig.ap.snapshot()["failsafe"] == []                           # not 2 s yet
    rig.run(1.0)
    assert rig.ap.snapshot()["failsafe"] == ["internal_pressure", "internal_temperature"]
    rig.run(1.0)
    assert rig.received("HEARTBEAT")[-1].system_status == CRITICAL and not rig.texts()
    rig.run(29.0)
    assert rig.texts() == ["Internal pressure critical!", "Internal temperature critical!"]
    rig.run(30.0)
    assert rig.texts().count("Internal pressure critical!") == 2
    param(rig, "FS_PRESS_ENABLE", 0)
    rig.enclosure = (101_000.0, 70.0)
    rig.run(1.0)
    assert "internal_pressure" in rig.ap.snapshot()["failsafe"]         # latched while disabled
    param(rig, "FS_PRESS_ENABLE", 1)
    rig.run(1.0)
    assert rig.ap.snapshot()["failsafe"] == ["internal_temperature"]


def test_the_ekf_failsafe_watches_the_estimators_velocity_ratio():
    """Sub::failsafe_ekf_check on EKF_STATUS_REPORT's ratios: a depth sensor out, the estimate dead-reckons and its
    velocity ratio grows past FS_EKF_THRESH; 2 s later "EKF bad" and, with FS_EKF_ACTION 2, disarmed; the
    failsafe also takes the position away (Sub::position_ok): GUIDED refused."""
    rig = Rig()
    param(rig, "FS_EKF_ACTION", 2)
    param(rig, "FS_EKF_THRESH", 0.25)
    rig.arm()
    rig.run(1.0)
    assert rig.received("EKF_STATUS_REPORT")[-1].velocity_variance < 0.01
    rig.depth_healthy = False
    assert rig.run_until(lambda r: "EKF bad" in r.texts(), timeout_s=10.0)
    assert 4.0 < rig.t - 1.0 < 5.0                     # ratio 0.25 after 2.5 s of dead reckoning, then 2 s solid
    report = rig.received("EKF_STATUS_REPORT")[-1]
    assert report.velocity_variance >= 0.25
    assert not rig.ap.snapshot()["armed"] and "ekf" in rig.ap.snapshot()["failsafe"]
    assert rig.set_mode("GUIDED") == mavlink2.MAV_RESULT_FAILED
    assert rig.texts()[-1] == "Mode change failed: GUIDED requires position"
