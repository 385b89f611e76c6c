"""What a ground station sees and can ask: HEARTBEAT and modes, streams and their rates, commands and acks."""

import math

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from tests.support.firmware_rig import SUB_MODE_NUMBERS, Rig
from firmware_sim.vehicle.config import FirmwareConfig
from firmware_sim.vehicle.position import Home, PositionConfig
from firmware_sim.vehicle.state import VehicleState

ACCEPTED, DENIED, FAILED, UNSUPPORTED = (mavlink2.MAV_RESULT_ACCEPTED, mavlink2.MAV_RESULT_DENIED,
                                         mavlink2.MAV_RESULT_FAILED, mavlink2.MAV_RESULT_UNSUPPORTED)


def last_heartbeat(rig: Rig):
    rig.clear()
    rig.run(1.0)
    return rig.received("HEARTBEAT")[-1]


def test_heartbeat_is_an_ardusub_submarine_with_mode_names_mavutil_understands():
    rig = Rig()
    rig.run(3.0)
    beats = rig.received("HEARTBEAT")
    assert len(beats) == 3
    hb = beats[-1]
    assert hb.type == mavlink2.MAV_TYPE_SUBMARINE and hb.autopilot == mavlink2.MAV_AUTOPILOT_ARDUPILOTMEGA
    assert hb.base_mode == 81 and hb.system_status == mavlink2.MAV_STATE_STANDBY
    assert mavutil.mode_string_v10(hb) == "MANUAL"
    for name in ("ALT_HOLD", "STABILIZE", "SURFACE", "MANUAL"):
        assert rig.set_mode(name) == ACCEPTED
        hb = last_heartbeat(rig)
        assert mavutil.mode_string_v10(hb) == name and hb.custom_mode == SUB_MODE_NUMBERS[name]
        assert hb.base_mode == 81
    rig.arm()
    rig.set_mode("GUIDED")
    hb = last_heartbeat(rig)
    assert hb.base_mode == 81 | mavlink2.MAV_MODE_FLAG_GUIDED_ENABLED | mavlink2.MAV_MODE_FLAG_SAFETY_ARMED
    assert hb.system_status == mavlink2.MAV_STATE_ACTIVE
    assert mavutil.mode_string_v10(hb) == "GUIDED"


def test_set_mode_message_changes_the_mode_as_do_set_mode_without_an_ack():
    """ArduSub 4.7 answers SET_MODE with no COMMAND_ACK; the heartbeat that follows at once tells the change."""
    rig = Rig()
    replies = rig.send(mavlink2.MAVLink_set_mode_message(1, mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 2))
    assert replies == [] and rig.received("HEARTBEAT")[-1].custom_mode == 2
    assert rig.ap.snapshot()["mode"] == "ALT_HOLD" and not any(t.startswith("Mode") for t in rig.texts())


@pytest.mark.parametrize("base, custom, result, text", [
    (1, 5, FAILED, "No such mode 5"), (1, 3, FAILED, "Flight mode change failed AUTO"),
    (0, 4, DENIED, "Mode change refused: custom mode flag not set")])
def test_modes_it_cannot_enter_are_refused_with_ardusubs_text(base, custom, result, text):
    rig = Rig()
    assert rig.ack(mavlink2.MAV_CMD_DO_SET_MODE, base, custom) == result
    assert rig.ap.snapshot()["mode"] == "MANUAL"
    assert rig.events_of("refusal") and rig.texts()[-1] == text


def test_every_ardusub_mode_is_accepted_with_a_position_and_four_need_one():
    """CIRCLE, POSHOLD and MOTOR_DETECT are flown too; without a position source GUIDED, AUTO, CIRCLE and POSHOLD
    are refused as Sub::set_mode refuses them (requires_GPS)."""
    rig = Rig()
    rig.send(mavlink2.MAVLink_mission_count_message(1, 1, 0, 0))
    for number in (0, 1, 2, 4, 7, 9, 16, 19, 20, 21):
        assert rig.ack(mavlink2.MAV_CMD_DO_SET_MODE, 1, number) == ACCEPTED, number
        assert rig.received("HEARTBEAT")[-1].custom_mode == number
    blind = Rig(FirmwareConfig(position=PositionConfig(gps=False)))
    for number, name in ((4, "GUIDED"), (3, "AUTO"), (7, "CIRCLE"), (16, "POSHOLD")):
        assert blind.ack(mavlink2.MAV_CMD_DO_SET_MODE, 1, number) == FAILED
        assert blind.texts()[-1] == f"Mode change failed: {name} requires position"
    for number in (0, 1, 2, 9, 19, 20, 21):
        assert blind.ack(mavlink2.MAV_CMD_DO_SET_MODE, 1, number) == ACCEPTED


def test_return_to_launch_is_unsupported_and_loiter_unlimited_is_poshold():
    """GCS_MAVLINK_Sub handles no MAV_CMD_NAV_RETURN_TO_LAUNCH (UNSUPPORTED, mode unchanged); NAV_LOITER_UNLIM
    enters POSHOLD; NAV_LAND SURFACE; DO_FLIGHTTERMINATION disarms."""
    rig = Rig()
    rig.arm()
    assert rig.ack(mavlink2.MAV_CMD_NAV_RETURN_TO_LAUNCH) == UNSUPPORTED and rig.ap.snapshot()["mode"] == "MANUAL"
    assert rig.ack(mavlink2.MAV_CMD_NAV_LOITER_UNLIM) == ACCEPTED and rig.ap.snapshot()["mode"] == "POSHOLD"
    assert rig.ack(mavlink2.MAV_CMD_NAV_LAND) == ACCEPTED and rig.ap.snapshot()["mode"] == "SURFACE"
    assert rig.ack(mavlink2.MAV_CMD_DO_FLIGHTTERMINATION, 0) == FAILED and rig.ap.snapshot()["armed"]
    assert rig.ack(mavlink2.MAV_CMD_DO_FLIGHTTERMINATION, 1) == ACCEPTED and not rig.ap.snapshot()["armed"]


def test_arming_and_forced_disarm_and_arming_refused_without_a_depth_sensor():
    rig = Rig()
    assert rig.arm() == ACCEPTED and rig.ap.snapshot()["armed"]
    assert rig.arm() == ACCEPTED
    assert rig.ack(mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 0, 21196) == ACCEPTED
    assert not rig.ap.snapshot()["armed"]
    assert [e["type"] for e in rig.events if e["type"] in ("arm", "disarm")] == ["arm", "disarm"]
    rig.depth_healthy = False
    rig.run(0.5)
    assert rig.arm() == FAILED
    assert any(t.startswith("PreArm") for t in rig.texts())
    assert rig.ack(mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 1, 21196) == ACCEPTED


def test_every_command_gets_exactly_one_ack_and_unknown_ones_are_unsupported():
    rig = Rig()
    for cmd in (mavlink2.MAV_CMD_DO_SET_SERVO, mavlink2.MAV_CMD_PREFLIGHT_CALIBRATION, 12345):
        assert rig.ack(cmd, 1, 2) == UNSUPPORTED
        assert rig.ack(cmd, 1, 2, as_int=True) == UNSUPPORTED


def test_mission_start_needs_arming_and_a_mission():
    rig = Rig()
    assert rig.ack(mavlink2.MAV_CMD_MISSION_START) == FAILED
    rig.arm()
    assert rig.ack(mavlink2.MAV_CMD_MISSION_START) == FAILED     # no mission
    assert rig.ap.snapshot()["mode"] == "MANUAL"
    assert len(rig.events_of("refusal")) == 2


def test_messages_for_another_system_or_component_are_ignored():
    rig = Rig()
    assert rig.command(mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 1, target=9) == []
    assert rig.send(mavlink2.MAVLink_command_long_message(1, 100, mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 0,
                                                          1, 0, 0, 0, 0, 0, 0)) == []
    assert not rig.ap.snapshot()["armed"]
    assert rig.ack(mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 1, target=0) == ACCEPTED   # broadcast


def test_default_stream_rates_are_ardusubs():
    rig = Rig()
    rig.run(0.5)
    rig.clear()
    rig.run(10.0)
    expected = {"HEARTBEAT": 1, "GLOBAL_POSITION_INT": 3, "LOCAL_POSITION_NED": 3, "VFR_HUD": 10, "ATTITUDE": 10,
                "AHRS2": 10, "SCALED_PRESSURE2": 2, "SYS_STATUS": 2, "BATTERY_STATUS": 3, "SYSTEM_TIME": 3,
                "SERVO_OUTPUT_RAW": 2, "RC_CHANNELS": 2, "NAV_CONTROLLER_OUTPUT": 2, "MISSION_CURRENT": 2,
                "RAW_IMU": 2, "SCALED_IMU2": 2, "SCALED_PRESSURE": 2, "GPS_RAW_INT": 2, "EKF_STATUS_REPORT": 3,
                "POSITION_TARGET_GLOBAL_INT": 0, "POSITION_TARGET_LOCAL_NED": 0}   # no reference flown: none
    counts = {t: len(rig.received(t)) for t in expected}
    for name, hz in expected.items():
        assert abs(counts[name] - 10 * hz) <= 1, name
    names = {m.name for m in rig.received("NAMED_VALUE_FLOAT")}
    assert names == {"CamTilt", "CamPan", "TetherTrn", "Lights1", "Lights2", "PilotGain", "InputHold", "RollPitch",
                     "RFTarget", "SMC_S", "THRUST_N", "ENERGY_J"}
    assert abs(len(rig.received("NAMED_VALUE_FLOAT")) - 10 * 2 * len(names)) <= len(names)
    rig.arm()
    rig.set_mode("GUIDED")
    rig.clear()
    rig.run(10.0)
    for name, hz in (("POSITION_TARGET_GLOBAL_INT", 2), ("POSITION_TARGET_LOCAL_NED", 3)):
        assert abs(len(rig.received(name)) - 10 * hz) <= 1, name       # the hold's reference


def test_set_message_interval_sets_disables_and_restores_one_message():
    rig = Rig()
    gpi = mavlink2.MAVLINK_MSG_ID_GLOBAL_POSITION_INT
    assert rig.ack(mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL, gpi, 50_000) == ACCEPTED      # 20 Hz
    rig.clear()
    rig.run(2.0)
    assert abs(len(rig.received("GLOBAL_POSITION_INT")) - 40) <= 1
    assert abs(len(rig.received("LOCAL_POSITION_NED")) - 6) <= 1                         # group unchanged
    replies = rig.command(mavlink2.MAV_CMD_GET_MESSAGE_INTERVAL, gpi)
    assert replies[1].get_type() == "MESSAGE_INTERVAL" and replies[1].interval_us == 50_000
    assert rig.ack(mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL, gpi, -1) == ACCEPTED
    rig.clear()
    rig.run(2.0)
    assert rig.received("GLOBAL_POSITION_INT") == []
    assert rig.ack(mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL, gpi, 0) == ACCEPTED
    rig.clear()
    rig.run(2.0)
    assert abs(len(rig.received("GLOBAL_POSITION_INT")) - 6) <= 1
    assert rig.ack(mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL, 4242, 100_000) == DENIED
    assert rig.ack(mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL, gpi, 2**31) == DENIED  # MESSAGE_INTERVAL could not say it
    assert rig.command(mavlink2.MAV_CMD_GET_MESSAGE_INTERVAL, gpi)[1].interval_us == 333_333  # unchanged: 3 Hz


def test_request_data_stream_sets_a_group_and_all():
    rig = Rig()
    rig.send(mavlink2.MAVLink_request_data_stream_message(1, 1, mavlink2.MAV_DATA_STREAM_POSITION, 5, 1))
    rig.clear()
    rig.run(2.0)
    assert abs(len(rig.received("GLOBAL_POSITION_INT")) - 10) <= 1
    rig.send(mavlink2.MAVLink_request_data_stream_message(1, 1, mavlink2.MAV_DATA_STREAM_ALL, 0, 0))
    rig.clear()
    rig.run(2.0)
    assert {m.get_type() for m, _ in rig.sent} == {"HEARTBEAT"}
    assert rig.ap.drain_changed_params() == {}        # as ArduPilot: stream requests are not persisted


def test_units_and_signs_follow_ardusub_at_depth():
    rig = Rig()
    rig.arm()
    rig.set_mode("GUIDED")
    rig.goal_global(5.0)
    rig.run_until(lambda r: r.events_of("arrival"), timeout_s=20.0)
    rig.clear()
    rig.run(1.0)
    z = rig.ap.snapshot()["depth_m"]
    gpi = rig.received("GLOBAL_POSITION_INT")[-1]
    assert gpi.relative_alt == pytest.approx(-z * 1000, abs=2) and gpi.relative_alt < -4900
    assert rig.received("LOCAL_POSITION_NED")[-1].z == pytest.approx(z, abs=1e-3)
    hud = rig.received("VFR_HUD")[-1]
    assert hud.alt == pytest.approx(-z, abs=1e-3)
    assert hud.throttle < 50                        # holding pushes down a little: below ArduSub's neutral 50 %
    press = rig.received("SCALED_PRESSURE2")[-1]
    assert press.press_abs == pytest.approx((101325 + 1000 * 9.80665 * z) / 100, rel=1e-4)
    assert press.temperature == 1500
    servo = rig.received("SERVO_OUTPUT_RAW")[-1]
    u = rig.ap.snapshot()["thrust_n"]
    assert servo.servo5_raw == round(1500 + 400 * u / rig.config.thrust.max_n) and servo.servo1_raw == 1500
    target = rig.received("POSITION_TARGET_GLOBAL_INT")[-1]
    assert target.alt == pytest.approx(-5.0, abs=1e-3)
    assert rig.received("POSITION_TARGET_LOCAL_NED")[-1].z == pytest.approx(5.0, abs=1e-3)
    assert abs(rig.received("NAV_CONTROLLER_OUTPUT")[-1].alt_error) < 0.01
    battery = rig.received("BATTERY_STATUS")[-1]
    snap = rig.ap.snapshot()
    assert battery.current_consumed > 0 and battery.energy_consumed == pytest.approx(snap["energy_j"] / 100, abs=2)
    assert rig.received("SYS_STATUS")[-1].voltage_battery == pytest.approx(snap["battery_voltage_v"] * 1000, abs=2)
    named = {m.name: m.value for m in rig.received("NAMED_VALUE_FLOAT")[-3:]}
    assert named["THRUST_N"] == pytest.approx(u, abs=0.5) and named["ENERGY_J"] > 0


def test_request_message_and_autopilot_capabilities():
    rig = Rig()
    replies = rig.command(mavlink2.MAV_CMD_REQUEST_MESSAGE, mavlink2.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    assert [r.get_type() for r in replies] == ["COMMAND_ACK", "AUTOPILOT_VERSION"]
    caps = replies[1].capabilities
    for bit in (mavlink2.MAV_PROTOCOL_CAPABILITY_MAVLINK2, mavlink2.MAV_PROTOCOL_CAPABILITY_MISSION_INT,
                mavlink2.MAV_PROTOCOL_CAPABILITY_FTP, mavlink2.MAV_PROTOCOL_CAPABILITY_FLIGHT_TERMINATION,
                mavlink2.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT,
                mavlink2.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED):
        assert caps & bit
    for bit in (mavlink2.MAV_PROTOCOL_CAPABILITY_COMMAND_INT, mavlink2.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST):
        assert not caps & bit     # ArduSub sets neither
    replies = rig.command(mavlink2.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1)
    assert [r.get_type() for r in replies] == ["COMMAND_ACK", "AUTOPILOT_VERSION"]
    assert rig.ack(mavlink2.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 0) == FAILED
    replies = rig.command(mavlink2.MAV_CMD_REQUEST_MESSAGE, mavlink2.MAVLINK_MSG_ID_BATTERY_STATUS)
    assert [r.get_type() for r in replies] == ["COMMAND_ACK", "BATTERY_STATUS"]
    assert rig.ack(mavlink2.MAV_CMD_REQUEST_MESSAGE, mavlink2.MAVLINK_MSG_ID_GIMBAL_MANAGER_INFORMATION) == FAILED
    assert not rig.events_of("refusal")          # a message the vehicle does not have is not a bad request


def test_home_and_origin_at_the_surface_are_sent_at_boot_and_on_request():
    """MAVSDK asks REQUEST_MESSAGE(HOME_POSITION) at connect; ArduSub sends home and the EKF origin once set: at
    the configured home, on the water surface (its altitude above mean sea level)."""
    home = Home(-27.598524, -48.459752, 12.5, 90.0)
    rig = Rig(FirmwareConfig(position=PositionConfig(gps=True, home=home)))
    assert len(rig.received("HOME_POSITION")) == len(rig.received("GPS_GLOBAL_ORIGIN")) == 1
    for msg_id, name in ((mavlink2.MAVLINK_MSG_ID_HOME_POSITION, "HOME_POSITION"),
                         (mavlink2.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN, "GPS_GLOBAL_ORIGIN")):
        replies = rig.command(mavlink2.MAV_CMD_REQUEST_MESSAGE, msg_id)
        assert [(r.get_type(), getattr(r, "result", None)) for r in replies] == [("COMMAND_ACK", ACCEPTED),
                                                                                  (name, None)]
        assert (replies[1].latitude, replies[1].longitude, replies[1].altitude) == (-275985240, -484597520, 12500)
    replies = rig.command(mavlink2.MAV_CMD_GET_HOME_POSITION)
    assert [r.get_type() for r in replies] == ["COMMAND_ACK", "HOME_POSITION"] and replies[0].result == ACCEPTED
    assert replies[1].q == pytest.approx([1.0, 0.0, 0.0, 0.0])
    rig.run(1.0)
    gpi = rig.received("GLOBAL_POSITION_INT")[-1]
    assert (gpi.lat, gpi.lon, gpi.alt, gpi.relative_alt, gpi.hdg) == (-275985240, -484597520, 12500, 0, 9000)
    assert rig.received("ATTITUDE")[-1].yaw == pytest.approx(math.pi / 2)
    assert rig.received("VFR_HUD")[-1].heading == 90 and rig.received("VFR_HUD")[-1].alt == pytest.approx(12.5)


def test_without_a_position_source_there_is_no_home_and_no_lat_lon():
    """ArduSub without a GPS: REQUEST_MESSAGE of home or the origin ACCEPTED and nothing comes, GLOBAL_POSITION_INT
    at lat/lon/alt 0 with the depth in relative_alt, GPS_RAW_INT streamed with NO_GPS, EKF in constant-position
    mode."""
    rig = Rig(FirmwareConfig(position=PositionConfig(gps=False)))
    assert not rig.received("HOME_POSITION") and not rig.received("GPS_GLOBAL_ORIGIN")
    for msg_id in (mavlink2.MAVLINK_MSG_ID_HOME_POSITION, mavlink2.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN):
        replies = rig.command(mavlink2.MAV_CMD_REQUEST_MESSAGE, msg_id)
        assert [(r.get_type(), r.result) for r in replies] == [("COMMAND_ACK", ACCEPTED)]
    rig.run(1.0)
    gpi = rig.received("GLOBAL_POSITION_INT")[-1]
    assert (gpi.lat, gpi.lon, gpi.alt) == (0, 0, 0)
    raw = rig.received("GPS_RAW_INT")[-1]
    assert (raw.fix_type, raw.lat, raw.satellites_visible, raw.eph) == (mavlink2.GPS_FIX_TYPE_NO_GPS, 0, 0, 65535)
    flags = rig.received("EKF_STATUS_REPORT")[-1].flags
    assert flags == (mavlink2.EKF_ATTITUDE | mavlink2.EKF_VELOCITY_HORIZ | mavlink2.EKF_VELOCITY_VERT
                     | mavlink2.EKF_POS_VERT_ABS | mavlink2.EKF_CONST_POS_MODE)


def test_ekf_status_and_gps_stream_what_the_estimator_knows():
    """With a position: ArduSub's EKF3 flags with its GPS (0x33F) at 3 Hz, GPS_RAW_INT at 2 Hz at home's place and
    the altitude above mean sea level; a depth sensor out long enough leaves the vertical position and velocity
    unknown (their ratios past 1)."""
    rig = Rig()
    rig.run(2.0)
    reports = rig.received("EKF_STATUS_REPORT")
    assert 5 <= len(reports) <= 7 and reports[-1].flags == 0x33F
    assert reports[-1].velocity_variance < 0.01 and reports[-1].pos_vert_variance < 1.0
    raw = rig.received("GPS_RAW_INT")
    assert 3 <= len(raw) <= 5
    home = rig.config.position.home
    assert (raw[-1].fix_type, raw[-1].lat, raw[-1].lon, raw[-1].alt) == (
        mavlink2.GPS_FIX_TYPE_RTK_FIXED, home.lat_e7, home.lon_e7, round(home.alt_m * 1000))
    rig.depth_healthy = False
    rig.clear()
    rig.run(12.0)
    last = rig.received("EKF_STATUS_REPORT")[-1]
    assert last.velocity_variance > 1.0 and last.pos_vert_variance > 1.0
    assert not last.flags & (mavlink2.EKF_VELOCITY_VERT | mavlink2.EKF_POS_VERT_ABS)
    assert last.flags & mavlink2.EKF_POS_HORIZ_ABS


def test_timesync_is_answered_with_simulated_time():
    rig = Rig()
    rig.run(1.5)
    replies = rig.send(mavlink2.MAVLink_timesync_message(0, 123456789))
    assert len(replies) == 1 and replies[0].ts1 == 123456789
    assert replies[0].tc1 == pytest.approx(rig.t * 1e9, rel=1e-6)
    assert rig.send(mavlink2.MAVLink_timesync_message(5, 6)) == []


def test_a_timesync_reply_and_the_telemetry_of_its_tick_carry_the_same_ms():
    """At some tick times a float product truncated falls a unit short (265.335 s * 1e9 is 265334999999 ns): the
    reply, stamped with its tick's time, would then seem to come before the telemetry sent just ahead of it."""
    rig = Rig()
    rig.run(0.1)
    ticks_s = [k * 2500 / 1e6 for k in range(106_120, 106_150)]  # 400 Hz ticks round 265.335 s
    for request, rig.t in enumerate(ticks_s, start=1):
        (reply,) = rig.send(mavlink2.MAVLink_timesync_message(0, request))
        assert reply.tc1 // 1_000_000 == VehicleState(time_s=rig.t).time_boot_ms == round(rig.t * 1e6) // 1000


def test_time_boot_ms_is_simulated_time():
    rig = Rig()
    rig.run(7.0)
    last = rig.received("SYSTEM_TIME")[-1]
    assert 6000 <= last.time_boot_ms <= 7000


def _sys_status_bits(rig: Rig) -> tuple[int, int, int]:
    rig.clear()
    rig.run(1.0)
    msg = rig.received("SYS_STATUS")[-1]
    return msg.onboard_control_sensors_present, msg.onboard_control_sensors_enabled, msg.onboard_control_sensors_health


def test_sys_status_masks_are_ardusubs():
    """GCS::update_sensor_status_flags + GCS_Sub::update_vehicle_sensor_status_flags, for a sub with a depth
    sensor, no GPS, no compass, no fence: the geofence health bit is set (MAVProxy reports a breach otherwise)."""
    S = mavlink2
    always = (S.MAV_SYS_STATUS_AHRS | S.MAV_SYS_STATUS_SENSOR_3D_GYRO | S.MAV_SYS_STATUS_SENSOR_3D_ACCEL
              | S.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS | S.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
              | S.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION | S.MAV_SYS_STATUS_SENSOR_YAW_POSITION)
    checked = S.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE | S.MAV_SYS_STATUS_SENSOR_BATTERY | S.MAV_SYS_STATUS_PREARM_CHECK
    position = S.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL | S.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
    rig = Rig()
    present, enabled, health = _sys_status_bits(rig)
    assert present == always | checked | position
    assert not present & (S.MAV_SYS_STATUS_SENSOR_GPS | S.MAV_SYS_STATUS_SENSOR_3D_MAG | S.MAV_SYS_STATUS_GEOFENCE)
    assert (enabled, health) == (always | checked, always | checked | S.MAV_SYS_STATUS_GEOFENCE)

    assert rig.set_mode("ALT_HOLD") == ACCEPTED
    present, enabled, health = _sys_status_bits(rig)
    assert enabled == always | checked | position and health & position == position

    rig.depth_healthy = False
    present, enabled, health = _sys_status_bits(rig)
    assert enabled & checked == checked
    assert not health & (S.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE | S.MAV_SYS_STATUS_PREARM_CHECK)
    assert health & S.MAV_SYS_STATUS_GEOFENCE
