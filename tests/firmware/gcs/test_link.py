"""What a ground station sees and can ask: HEARTBEAT and modes, streams and their rates, commands and acks."""

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from tests.support.firmware_rig import SUB_MODE_NUMBERS, Rig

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


def test_set_mode_message_is_acked_like_do_set_mode():
    rig = Rig()
    replies = rig.send(mavlink2.MAVLink_set_mode_message(1, mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 2))
    assert [(r.get_type(), r.command, r.result) for r in replies] == [("COMMAND_ACK", mavlink2.MAV_CMD_DO_SET_MODE,
                                                                        ACCEPTED)]
    assert rig.ap.snapshot()["mode"] == "ALT_HOLD"


@pytest.mark.parametrize("base, custom, result", [(1, 16, FAILED), (1, 5, FAILED), (0, 4, DENIED)])
def test_modes_it_cannot_fly_are_refused(base, custom, result):
    rig = Rig()
    assert rig.ack(mavlink2.MAV_CMD_DO_SET_MODE, base, custom) == result
    assert rig.ap.snapshot()["mode"] == "MANUAL"
    assert rig.events_of("refusal")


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
    counts = {t: len(rig.received(t)) for t in (
        "HEARTBEAT", "GLOBAL_POSITION_INT", "LOCAL_POSITION_NED", "VFR_HUD", "ATTITUDE", "AHRS2",
        "SCALED_PRESSURE2", "SYS_STATUS", "BATTERY_STATUS", "SYSTEM_TIME", "SERVO_OUTPUT_RAW", "RC_CHANNELS",
        "POSITION_TARGET_GLOBAL_INT", "POSITION_TARGET_LOCAL_NED", "NAV_CONTROLLER_OUTPUT", "MISSION_CURRENT")}
    expected = {"HEARTBEAT": 1, "GLOBAL_POSITION_INT": 3, "LOCAL_POSITION_NED": 3, "VFR_HUD": 10, "ATTITUDE": 10,
                "AHRS2": 10, "SCALED_PRESSURE2": 2, "SYS_STATUS": 2, "BATTERY_STATUS": 3, "SYSTEM_TIME": 3,
                "SERVO_OUTPUT_RAW": 2, "RC_CHANNELS": 2, "POSITION_TARGET_GLOBAL_INT": 2,
                "POSITION_TARGET_LOCAL_NED": 3, "NAV_CONTROLLER_OUTPUT": 2, "MISSION_CURRENT": 2}
    for name, hz in expected.items():
        assert abs(counts[name] - 10 * hz) <= 1, name
    names = {m.name for m in rig.received("NAMED_VALUE_FLOAT")}
    assert names == {"SMC_S", "THRUST_N", "ENERGY_J", "RFTarget"}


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
                mavlink2.MAV_PROTOCOL_CAPABILITY_COMMAND_INT,
                mavlink2.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT,
                mavlink2.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED):
        assert caps & bit
    replies = rig.command(mavlink2.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1)
    assert [r.get_type() for r in replies] == ["COMMAND_ACK", "AUTOPILOT_VERSION"]
    assert rig.ack(mavlink2.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 0) == FAILED
    replies = rig.command(mavlink2.MAV_CMD_REQUEST_MESSAGE, mavlink2.MAVLINK_MSG_ID_BATTERY_STATUS)
    assert [r.get_type() for r in replies] == ["COMMAND_ACK", "BATTERY_STATUS"]
    assert rig.ack(mavlink2.MAV_CMD_REQUEST_MESSAGE, mavlink2.MAVLINK_MSG_ID_GIMBAL_MANAGER_INFORMATION) == FAILED
    assert not rig.events_of("refusal")          # a message the vehicle does not have is not a bad request


def test_home_and_origin_at_the_surface_are_sent_at_boot_and_on_request():
    """MAVSDK asks REQUEST_MESSAGE(HOME_POSITION) at connect; ArduSub sends home and the EKF origin once set."""
    rig = Rig()
    assert len(rig.received("HOME_POSITION")) == len(rig.received("GPS_GLOBAL_ORIGIN")) == 1
    for msg_id, name in ((mavlink2.MAVLINK_MSG_ID_HOME_POSITION, "HOME_POSITION"),
                         (mavlink2.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN, "GPS_GLOBAL_ORIGIN")):
        replies = rig.command(mavlink2.MAV_CMD_REQUEST_MESSAGE, msg_id)
        assert [(r.get_type(), getattr(r, "result", None)) for r in replies] == [("COMMAND_ACK", ACCEPTED),
                                                                                  (name, None)]
        assert (replies[1].latitude, replies[1].longitude, replies[1].altitude) == (0, 0, 0)
    replies = rig.command(mavlink2.MAV_CMD_GET_HOME_POSITION)
    assert [r.get_type() for r in replies] == ["COMMAND_ACK", "HOME_POSITION"] and replies[0].result == ACCEPTED
    assert replies[1].q == pytest.approx([1.0, 0.0, 0.0, 0.0])


def test_timesync_is_answered_with_simulated_time():
    rig = Rig()
    rig.run(1.5)
    replies = rig.send(mavlink2.MAVLink_timesync_message(0, 123456789))
    assert len(replies) == 1 and replies[0].ts1 == 123456789
    assert replies[0].tc1 == pytest.approx(rig.t * 1e9, rel=1e-6)
    assert rig.send(mavlink2.MAVLink_timesync_message(5, 6)) == []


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
