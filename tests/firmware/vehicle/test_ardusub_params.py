"""ArduSub's own parameters and modes where a GCS looks for them: ARMING_CHECK, FRAME_CONFIG,
BARO_SPEC_GRAV with ArduSub's defaults and types, doing what they say; ACRO accepted and flown as MANUAL."""

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from firmware_sim.vehicle.config import FirmwareConfig
from firmware_sim.control.energy import PowerModel
from tests.support.firmware_rig import Rig
from tests.support.ground_station import Gcs
from tests.support.parity_dialogue import QGC_PAGES

ACCEPTED, FAILED = mavlink2.MAV_RESULT_ACCEPTED, mavlink2.MAV_RESULT_FAILED
REAL32, INT32 = mavlink2.MAV_PARAM_TYPE_REAL32, mavlink2.MAV_PARAM_TYPE_INT32
ACRO = 1


def read(rig: Rig, name: str):
    return rig.send(mavlink2.MAVLink_param_request_read_message(1, 1, name.encode(), -1))[0]


@pytest.mark.parametrize("name, default, ptype", [("ARMING_CHECK", 1, INT32), ("FRAME_CONFIG", 1, INT32),
                                                  ("BARO_SPEC_GRAV", 1.0, REAL32)])
def test_ardusubs_parameters_exist_with_its_defaults_and_types(name, default, ptype):
    msg = read(Rig(), name)
    assert (msg.param_id, msg.param_value, msg.param_type) == (name, default, ptype)


def test_frame_config_follows_the_vertical_thrusters_and_is_fixed_by_them():
    assert Rig(FirmwareConfig(power=PowerModel(thrusters=4))).ap.param_values()["FRAME_CONFIG"] == 2   # Heavy
    assert Rig(FirmwareConfig(power=PowerModel(thrusters=3))).ap.param_values()["FRAME_CONFIG"] == 7   # custom
    rig = Rig()
    rig.set_param("FRAME_CONFIG", 2, INT32)
    assert rig.ap.param_values()["FRAME_CONFIG"] == 1 and "FRAME_CONFIG is read-only" in rig.texts()


@pytest.mark.parametrize("mask", [0, 256])       # none, or the battery check only: the depth check is skipped
def test_arming_check_without_the_depth_bit_arms_with_a_failing_depth_sensor(mask):
    rig = Rig()
    rig.depth_healthy = False
    rig.step()
    assert rig.arm() == FAILED and "PreArm: Depth sensor error" in rig.texts()
    rig.set_param("ARMING_CHECK", mask, INT32)
    assert rig.arm() == ACCEPTED and rig.ap.snapshot()["armed"]


def test_arming_check_with_the_baro_bit_still_checks_the_depth_sensor():
    rig = Rig()
    rig.set_param("ARMING_CHECK", 2, INT32)
    rig.depth_healthy = False
    rig.step()
    assert rig.arm() == FAILED


def test_baro_spec_grav_changes_the_firmwares_depth_not_the_water():
    rig = Rig()
    rig.z = 5.0
    rig.run(0.5)
    fresh = rig.ap.snapshot()["depth_m"]
    assert fresh == pytest.approx(rig.z, abs=1e-3)
    rig.set_param("BARO_SPEC_GRAV", 1.024)
    rig.run(0.5)
    assert rig.ap.snapshot()["depth_m"] == pytest.approx(rig.z / 1.024, abs=1e-3)
    assert rig.ap.param_values()["BARO_SPEC_GRAV"] == pytest.approx(1.024)


def test_acro_flies_the_depth_axis_as_manual():
    thrusts = {}
    for mode in ("MANUAL", "ACRO"):
        rig = Rig()
        rig.depth_healthy = False                   # ACRO, as MANUAL, needs no depth estimate
        rig.set_param("ARMING_CHECK", 0, INT32)
        assert rig.set_mode(mode) == ACCEPTED and rig.arm() == ACCEPTED
        thrusts[mode] = []
        for z in (500, 1000, 0, 750):
            rig.send(mavlink2.MAVLink_manual_control_message(1, 0, 0, z, 0, 0))
            rig.step()
            thrusts[mode].append(rig.thrust)
    assert thrusts["ACRO"] == thrusts["MANUAL"]
    assert thrusts["ACRO"][2] == Rig().config.thrust.max_n * 0.5      # full stick at JS_GAIN_DEFAULT 0.5


def test_acro_is_accepted_over_mavlink(running):
    with running() as sitl, Gcs(sitl) as gcs:
        gcs.set_mode(ACRO)                          # COMMAND_ACK accepted and the heartbeat shows it
        gcs.arm()
        assert gcs.wait("HEARTBEAT", lambda m: m.custom_mode == ACRO).base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED


@pytest.mark.parametrize("name, default, ptype", [
    ("BATT_LOW_VOLT", 10.5, REAL32), ("BATT_CRT_VOLT", 0.0, REAL32), ("BATT_LOW_TIMER", 10, INT32),
    ("BATT_MONITOR", 4, INT32), ("LEAK1_PIN", 27, INT32), ("LEAK1_LOGIC", 0, INT32)])
def test_the_parameters_qgroundcontrols_sub_pages_read_are_there(name, default, ptype):
    msg = read(Rig(), name)
    assert (msg.param_id, msg.param_value, msg.param_type) == (name, default, ptype)


@pytest.mark.parametrize("thrusters, motors", [(2, {5: 37, 6: 38}), (4, {5: 37, 6: 38, 7: 39, 8: 40})])
def test_servo_functions_are_the_vertical_thrusters_motors_and_nothing_else(thrusters, motors):
    values = Rig(FirmwareConfig(power=PowerModel(thrusters=thrusters))).ap.param_values()
    assert {n: values[f"SERVO{n}_FUNCTION"] for n in range(5, 15)} == {n: motors.get(n, 0) for n in range(5, 15)}


def test_a_voltage_under_batt_low_volt_for_its_timer_is_a_low_battery():
    rig = Rig()
    rig.arm()
    rig.run(0.1, gcs_heartbeat=True)
    volts = rig.ap.snapshot()["battery_voltage_v"]
    rig.set_param("BATT_FS_LOW_ACT", 1, INT32)
    rig.set_param("BATT_LOW_TIMER", 3, INT32)
    rig.set_param("BATT_LOW_VOLT", volts + 0.5)
    rig.run(2.5, gcs_heartbeat=True)
    assert "battery_low" not in rig.ap.snapshot()["failsafe"]             # under it, but not for 3 s yet
    rig.run(1.0, gcs_heartbeat=True)
    assert "battery_low" in rig.ap.snapshot()["failsafe"]
    assert any(t.startswith("Battery 1 is low") for t in rig.texts())


def test_qgcs_sub_pages_find_every_parameter_they_read_with_ardusubs_defaults(running):
    """QGroundControl's Safety, Tuning, Motors and Joystick pages (the names tests/support/parity_dialogue.py lists from
    its source) find every parameter they read, over a real PARAM_REQUEST_LIST, which the banner precedes as
    ArduSub's does (firmware, board id, frame); the Safety page's values are ArduSub's defaults, but ARMING_CHECK
    (4.5's 1) and LEAK1_PIN (the Navigator's 27)."""
    with running(speedup=5) as sitl, Gcs(sitl) as gcs:
        gcs.send(mavlink2.MAVLink_param_request_list_message(gcs.target, 1))
        first = gcs.wait("PARAM_VALUE")
        values = {first.param_id: first.param_value}
        while len(values) < first.param_count:
            msg = gcs.wait("PARAM_VALUE")
            values[msg.param_id] = msg.param_value
        banner = [t for t in gcs.texts if t.startswith(("ArduSub V", "Frame:")) or len(t) == 32]
    assert banner[0].startswith("ArduSub V4.5.0") and banner[2] == "Frame: VECTORED" and int(banner[1], 16) >= 0
    missing = {page: [n for n in names if n not in values] for page, names in QGC_PAGES.items()}
    assert missing == {"Safety": [], "Tuning": [], "Motors": [], "Joystick": ["JS_CAM_TILT_STEP"]}  # 4.7 has none
    assert {n: values[n] for n in QGC_PAGES["Safety"]} == pytest.approx({
        "FS_EKF_ACTION": 0, "FS_EKF_THRESH": 0.8, "FS_GCS_ENABLE": 2, "FS_LEAK_ENABLE": 1, "FS_PILOT_INPUT": 2,
        "FS_PILOT_TIMEOUT": 3.0, "FS_PRESS_ENABLE": 0, "FS_PRESS_MAX": 105000, "FS_TEMP_ENABLE": 0,
        "FS_TEMP_MAX": 62, "LEAK1_PIN": 27, "LEAK1_LOGIC": 0, "ARMING_CHECK": 1, "BATT_FS_LOW_ACT": 0,
        "BATT_LOW_VOLT": 10.5, "BATT_LOW_MAH": 0})
    assert values["JS_GAIN_DEFAULT"] == 0.5 and values["BTN11_FUNCTION"] == 42 and values["MOT_5_DIRECTION"] == 1
