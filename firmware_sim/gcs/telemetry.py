"""Telemetry messages built from the vehicle state, with ArduSub's signs and units.

Depth z is positive down: altitudes relative to home are -z (GLOBAL_POSITION_INT's relative_alt mm), those
above mean sea level home's less z (its alt, VFR_HUD's, GPS_RAW_INT's), NED z is +z
(docs/sitl.md, Looking like ArduSub). Without a position source the vehicle knows no lat/lon and no home, as
ArduSub without a GPS.
Each builder returns a tuple of pymavlink messages; BUILDERS maps a message id to its builder.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from firmware_sim.vehicle import position
from firmware_sim.vehicle.modes import DEPTH_CONTROLLED, base_mode
from firmware_sim.vehicle.state import VehicleState
from firmware_sim.estimation.rangefinder import ROTATION_PITCH_270
from firmware_sim.control.thrusters import FIRST_VERTICAL_SERVO, motor_pwm_us

UINT16_MAX = 65535
SIGNAL_UNKNOWN = 0   # DISTANCE_SENSOR signal_quality of a backend without one, as the MAVLink backend's here
RF_TARGET_NONE_M = -0.01   # RFTarget without a SURFTRAK target: ArduSub's INVALID_TARGET, -1 cm
NEUTRAL_OUTPUT = 0.5       # a servo function's NAMED_VALUE_FLOAT (CamTilt, Lights1, ...) at its neutral output
GRAVITY_MPS2 = 9.80665     # ArduPilot's GRAVITY_MSS, the IMU's 1000 mG
INT16_MAX = 32767
PWM_NEUTRAL = 1500
# SYS_STATUS bits as ArduPilot sets them (GCS::update_sensor_status_flags, GCS_Sub::update_vehicle_sensor_status_flags):
# always present, enabled and healthy (the IMU, AHRS, motor outputs and attitude loops this vehicle simulates)...
_ALWAYS_OK = (mavlink2.MAV_SYS_STATUS_AHRS | mavlink2.MAV_SYS_STATUS_SENSOR_3D_GYRO
              | mavlink2.MAV_SYS_STATUS_SENSOR_3D_ACCEL | mavlink2.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
              | mavlink2.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
              | mavlink2.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION | mavlink2.MAV_SYS_STATUS_SENSOR_YAW_POSITION)
# ...present and enabled, healthy when they are: the depth sensor, the battery monitor, the pre-arm checks...
_CHECKED = (mavlink2.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE | mavlink2.MAV_SYS_STATUS_SENSOR_BATTERY
            | mavlink2.MAV_SYS_STATUS_PREARM_CHECK)
# ...present always, enabled and healthy in the modes that control position (ALT_HOLD, AUTO, GUIDED, SURFACE, ...)
_POSITION_CONTROL = mavlink2.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL | mavlink2.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
SYS_STATUS_PRESENT = _ALWAYS_OK | _CHECKED | _POSITION_CONTROL
# Position targets carry z, vz, az only: ignore x, y, vx, vy, ax, ay, yaw, yaw rate.
TARGET_TYPE_MASK = (mavlink2.POSITION_TARGET_TYPEMASK_X_IGNORE | mavlink2.POSITION_TARGET_TYPEMASK_Y_IGNORE
                    | mavlink2.POSITION_TARGET_TYPEMASK_VX_IGNORE | mavlink2.POSITION_TARGET_TYPEMASK_VY_IGNORE
                    | mavlink2.POSITION_TARGET_TYPEMASK_AX_IGNORE | mavlink2.POSITION_TARGET_TYPEMASK_AY_IGNORE
                    | mavlink2.POSITION_TARGET_TYPEMASK_YAW_IGNORE | mavlink2.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE)


def thrust_fraction(st: VehicleState) -> float:
    """Thrust as a fraction of its bound in its direction, -1 (full up) .. +1 (full down)."""
    u = st.thrust_n
    if u >= 0.0:
        return u / st.thrust_max_n if st.thrust_max_n > 0.0 else 0.0
    return -u / st.thrust_min_n if st.thrust_min_n < 0.0 else 0.0


def thrust_pwm(st: VehicleState) -> int:
    """The vertical thrusters' PWM (us): firmware_sim.control.thrusters.motor_pwm_us of the thrust fraction (positive
    pushes down), stepping over the ESC's dead band of st.motor_dead_band_us."""
    return int(round(motor_pwm_us(thrust_fraction(st), st.motor_dead_band_us)))


def _ref_depth(st: VehicleState) -> float:
    return st.depth_m if math.isnan(st.z_d_m) else st.z_d_m


def heartbeat(st: VehicleState) -> tuple:
    return (mavlink2.MAVLink_heartbeat_message(mavlink2.MAV_TYPE_SUBMARINE, mavlink2.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                               base_mode(st.mode, st.armed), int(st.mode), st.system_status, 3),)


def sensor_status(st: VehicleState) -> tuple[int, int, int]:
    """SYS_STATUS (present, enabled, health) as ArduSub computes them. The geofence is not present, so its
    health bit is set (ArduPilot: healthy unless breached; without it MAVProxy reports a fence breach)."""
    enabled = _ALWAYS_OK | (_CHECKED if st.prearm_enabled else _CHECKED & ~mavlink2.MAV_SYS_STATUS_PREARM_CHECK)
    health = _ALWAYS_OK | mavlink2.MAV_SYS_STATUS_GEOFENCE
    if st.depth_healthy:
        health |= mavlink2.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
    if not st.battery_failsafe:
        health |= mavlink2.MAV_SYS_STATUS_SENSOR_BATTERY
    if st.prearm_enabled and (st.armed or st.prearm_ok):
        health |= mavlink2.MAV_SYS_STATUS_PREARM_CHECK
    if st.mode in DEPTH_CONTROLLED:
        enabled |= _POSITION_CONTROL
        health |= _POSITION_CONTROL
    present = SYS_STATUS_PRESENT
    if st.rangefinder:   # GCS_Sub: present and enabled when configured, healthy once it has data (in range or not)
        present |= mavlink2.MAV_SYS_STATUS_SENSOR_LASER_POSITION
        enabled |= mavlink2.MAV_SYS_STATUS_SENSOR_LASER_POSITION
        if st.range_m is not None:
            health |= mavlink2.MAV_SYS_STATUS_SENSOR_LASER_POSITION
    return present, enabled, health


def sys_status(st: VehicleState) -> tuple:
    present, enabled, health = sensor_status(st)
    return (mavlink2.MAVLink_sys_status_message(present, enabled, health, 0, int(st.voltage_v * 1000.0),
                                                int(st.current_a * 100.0), int(st.remaining_pct),
                                                0, 0, 0, 0, 0, 0),)


def battery_status(st: VehicleState) -> tuple:
    voltages = (min(int(st.voltage_v * 1000.0), UINT16_MAX - 1),) + (UINT16_MAX,) * 9
    return (mavlink2.MAVLink_battery_status_message(
        0, mavlink2.MAV_BATTERY_FUNCTION_ALL, mavlink2.MAV_BATTERY_TYPE_LION, INT16_MAX, voltages,
        int(st.current_a * 100.0), int(st.consumed_mah), int(st.energy_j / 100.0), int(st.remaining_pct)),)


def system_time(st: VehicleState) -> tuple:
    return (mavlink2.MAVLink_system_time_message(0, st.time_boot_ms),)


def heading_cdeg(st: VehicleState) -> int:
    """The heading in centidegrees, 0..35999."""
    return round(math.degrees(st.yaw_rad) * 100.0) % 36000


def global_position_int(st: VehicleState) -> tuple:
    """GCS_MAVLINK_Sub's: alt above mean sea level (0 without a position: no origin), relative_alt -depth (mm)."""
    alt_mm = round(st.alt_msl_m * 1000.0) if st.has_position else 0
    return (mavlink2.MAVLink_global_position_int_message(st.time_boot_ms, st.lat_e7, st.lon_e7, alt_mm,
                                                         round(-st.depth_m * 1000.0), 0, 0,
                                                         round(st.velocity_mps * 100.0), heading_cdeg(st)),)


def home_position(st: VehicleState) -> tuple:
    """Home on the water surface above the vehicle (local origin), as ArduPilot's send_home_position; none
    without a position source (home is never set)."""
    if not st.has_position:
        return ()
    return (mavlink2.MAVLink_home_position_message(st.lat_e7, st.lon_e7, round(st.home_alt_m * 1000.0), 0.0, 0.0,
                                                   0.0, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, st.time_boot_us),)


def gps_global_origin(st: VehicleState) -> tuple:
    """The EKF origin: the same point as home (ArduPilot's send_gps_global_origin); none without a position."""
    if not st.has_position:
        return ()
    return (mavlink2.MAVLink_gps_global_origin_message(st.lat_e7, st.lon_e7, round(st.home_alt_m * 1000.0),
                                                       st.time_boot_us),)


def gps_raw_int(st: VehicleState) -> tuple:
    """GPS_RAW_INT as AP_GPS sends it: the simulated receiver's fix (firmware_sim.vehicle.position, altitude above
    mean sea level); without a receiver fix_type NO_GPS, lat/lon/alt 0, DOPs unknown (65535), as ArduSub with
    GPS1_TYPE 0 still streams it."""
    if not st.has_position:
        return (mavlink2.MAVLink_gps_raw_int_message(st.time_boot_us, mavlink2.GPS_FIX_TYPE_NO_GPS, 0, 0, 0,
                                                     UINT16_MAX, UINT16_MAX, 0, 0, 0),)
    alt_mm = round(st.alt_msl_m * 1000.0)
    return (mavlink2.MAVLink_gps_raw_int_message(
        st.time_boot_us, mavlink2.GPS_FIX_TYPE_RTK_FIXED, st.lat_e7, st.lon_e7, alt_mm, position.GPS_EPH,
        position.GPS_EPV, 0, 0, position.GPS_SATELLITES, 0, position.GPS_ACCURACY_MM, position.GPS_ACCURACY_MM),)


def ekf_status_report(st: VehicleState) -> tuple:
    """The estimator's flags and test ratios (firmware_sim.estimation.ekf_status)."""
    e = st.ekf
    return (mavlink2.MAVLink_ekf_status_report_message(e.flags, e.velocity, e.pos_horiz, e.pos_vert, e.compass,
                                                       0.0, 0.0),)


def local_position_ned(st: VehicleState) -> tuple:
    return (mavlink2.MAVLink_local_position_ned_message(st.time_boot_ms, 0.0, 0.0, st.depth_m, 0.0, 0.0,
                                                        st.velocity_mps),)


def vfr_hud(st: VehicleState) -> tuple:
    """Throttle 50 % neutral (above climbs, ArduSub's), the heading, alt above mean sea level (get_alt_msl)."""
    throttle = int(round(50.0 - 50.0 * thrust_fraction(st)))
    return (mavlink2.MAVLink_vfr_hud_message(0.0, 0.0, heading_cdeg(st) // 100, throttle, st.alt_msl_m,
                                             -st.velocity_mps),)


def attitude(st: VehicleState) -> tuple:
    """Level, heading home's yaw, no rates: the plant has no attitude."""
    return (mavlink2.MAVLink_attitude_message(st.time_boot_ms, 0.0, 0.0, st.yaw_rad, 0.0, 0.0, 0.0),)


def ahrs2(st: VehicleState) -> tuple:
    return (mavlink2.MAVLink_ahrs2_message(0.0, 0.0, st.yaw_rad, st.alt_msl_m, st.lat_e7, st.lon_e7),)


def scaled_pressure(st: VehicleState) -> tuple:
    """The autopilot board's barometer inside the dry enclosure, which FS_PRESS_* and FS_TEMP_* watch (ArduSub's
    barometer 0 on a BlueROV2)."""
    return (mavlink2.MAVLink_scaled_pressure_message(st.time_boot_ms, st.enclosure_pa / 100.0, 0.0,
                                                     round(st.enclosure_c * 100.0)),)


def _imu(st: VehicleState) -> tuple[int, int, int, int]:
    """x, y, z acceleration (mG, the specific force in the body frame: -1000 on z level at rest), the vertical one
    the accelerometer's as the estimator corrects it (its bias estimate removed), and the IMU's temperature
    (cdegC, the enclosure's): the plant moves only vertically and is always level."""
    return 0, 0, round((st.accel_mps2 - GRAVITY_MPS2) / GRAVITY_MPS2 * 1000.0), round(st.enclosure_c * 100.0)


def raw_imu(st: VehicleState) -> tuple:
    """The first IMU as GCS_MAVLINK::send_raw_imu scales it; no rotation (the plant has no attitude), no compass."""
    x, y, z, temperature = _imu(st)
    return (mavlink2.MAVLink_raw_imu_message(st.time_boot_us, x, y, z, 0, 0, 0, 0, 0, 0, 0, temperature),)


def scaled_imu2(st: VehicleState) -> tuple:
    """The second IMU: the same simulated accelerometer (one vertical accelerometer is simulated)."""
    x, y, z, temperature = _imu(st)
    return (mavlink2.MAVLink_scaled_imu2_message(st.time_boot_ms, x, y, z, 0, 0, 0, 0, 0, 0, temperature),)


def flight_information(st: VehicleState) -> tuple:
    """FLIGHT_INFORMATION: the boot time only (no real-time clock: the UTC times and the flight's UUID unknown, 0)."""
    return (mavlink2.MAVLink_flight_information_message(st.time_boot_ms, 0, 0, 0),)


def scaled_pressure2(st: VehicleState) -> tuple:
    return (mavlink2.MAVLink_scaled_pressure2_message(st.time_boot_ms, st.pressure_pa / 100.0, 0.0,
                                                      int(round(st.temperature_c * 100.0))),)


def servo_output_raw(st: VehicleState) -> tuple:
    servos = [PWM_NEUTRAL] * 16
    pwm = thrust_pwm(st) if st.armed else PWM_NEUTRAL
    for i in range(FIRST_VERTICAL_SERVO - 1, min(FIRST_VERTICAL_SERVO - 1 + st.thrusters, 16)):
        servos[i] = pwm
    return (mavlink2.MAVLink_servo_output_raw_message(st.time_boot_us & 0xFFFFFFFF, 0, *servos),)


def rc_channels(st: VehicleState) -> tuple:
    chans = [PWM_NEUTRAL] * 8 + [UINT16_MAX] * 10     # unused channels: UINT16_MAX
    chans[2] = PWM_NEUTRAL + int(round((st.pilot_z - 500) * 0.8))   # ArduSub: z 0..1000 -> throttle 1100..1900
    return (mavlink2.MAVLink_rc_channels_message(st.time_boot_ms, 8, *chans, 255),)


def position_target_global_int(st: VehicleState) -> tuple:
    """The depth reference flown (the plan's, or the pilot's); none without one, as ArduSub's Sub sends none."""
    if math.isnan(st.z_d_m):
        return ()
    return (mavlink2.MAVLink_position_target_global_int_message(
        st.time_boot_ms, mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, TARGET_TYPE_MASK, 0, 0, -_ref_depth(st),
        0.0, 0.0, st.v_d_mps, 0.0, 0.0, st.a_d_mps2, 0.0, 0.0),)


def position_target_local_ned(st: VehicleState) -> tuple:
    """As position_target_global_int, in LOCAL_NED (z the depth)."""
    if math.isnan(st.z_d_m):
        return ()
    return (mavlink2.MAVLink_position_target_local_ned_message(
        st.time_boot_ms, mavlink2.MAV_FRAME_LOCAL_NED, TARGET_TYPE_MASK, 0.0, 0.0, _ref_depth(st),
        0.0, 0.0, st.v_d_mps, 0.0, 0.0, st.a_d_mps2, 0.0, 0.0),)


def nav_controller_output(st: VehicleState) -> tuple:
    """alt_error = altitude target - altitude = depth - reference depth (m); wp_dist to the goal depth."""
    goal = st.depth_m if math.isnan(st.target_depth_m) else st.target_depth_m
    wp_dist = min(int(round(abs(goal - st.depth_m))), UINT16_MAX)
    return (mavlink2.MAVLink_nav_controller_output_message(0.0, 0.0, 0, 0, wp_dist, st.depth_m - _ref_depth(st),
                                                           0.0, 0.0),)


def named_value_float(st: VehicleState) -> tuple:
    """ArduSub's nine (GCS_MAVLINK_Sub::send_info, QGC's Sub instrument panel): the camera mount's tilt and pan and
    the lights at their neutral 0.5 (this vehicle has none: their outputs stay neutral), the tether's turns 0 (it
    never turns), the pilot's gain, input hold and roll-pitch mode 0 (firmware_sim.flight.joystick), SURFTRAK's
    range target (m; -0.01, ArduSub's -1 cm, without one); then uvsitl's own, which ArduSub has not and QGC
    ignores: the sliding variable s (m/s), the thrust U (N) and the energy used (J)."""
    t = st.time_boot_ms
    rf_target = RF_TARGET_NONE_M if st.range_target_m is None else st.range_target_m
    values = (("CamTilt", NEUTRAL_OUTPUT), ("CamPan", NEUTRAL_OUTPUT), ("TetherTrn", 0.0),
              ("Lights1", NEUTRAL_OUTPUT), ("Lights2", NEUTRAL_OUTPUT), ("PilotGain", st.pilot_gain),
              ("InputHold", 0.0), ("RollPitch", 0.0), ("RFTarget", rf_target),
              ("SMC_S", st.s_mps), ("THRUST_N", st.thrust_n), ("ENERGY_J", st.energy_j))
    return tuple(mavlink2.MAVLink_named_value_float_message(t, name.encode(), value) for name, value in values)


def _range_report_m(st: VehicleState) -> float:
    """The rangefinder's distance as reported (m): the reading, or just past the maximum when there is no echo."""
    return st.range_m if math.isfinite(st.range_m) else st.range_max_m + 0.01


def distance_sensor(st: VehicleState) -> tuple:
    """The downward rangefinder as GCS_MAVLINK::send_distance_sensor: only once it has data; limits and distance
    in cm (no echo reads one cm past the maximum); signal_quality the backend's, which the MAVLink backend
    takes from its companion's DISTANCE_SENSOR, and the simulated BlueOS sends none: 0, unknown."""
    if not st.rangefinder or st.range_m is None:
        return ()
    current_cm = min(int(round(_range_report_m(st) * 100.0)), UINT16_MAX - 1)
    return (mavlink2.MAVLink_distance_sensor_message(
        st.time_boot_ms, int(round(st.range_min_m * 100.0)), int(round(st.range_max_m * 100.0)), current_cm,
        mavlink2.MAV_DISTANCE_SENSOR_ULTRASOUND, 0, ROTATION_PITCH_270, 0, 0.0, 0.0, [0.0] * 4, SIGNAL_UNKNOWN),)


def rangefinder(st: VehicleState) -> tuple:
    """RANGEFINDER as GCS_MAVLINK::send_rangefinder: whenever a downward rangefinder is configured, data or not
    (0 m before its first reading, as AP_RangeFinder's state starts), and the sensor's voltage, 0 for one that
    reports over a bus (only analog rangefinders have one)."""
    if not st.rangefinder:
        return ()
    return (mavlink2.MAVLink_rangefinder_message(0.0 if st.range_m is None else _range_report_m(st), 0.0),)


def extended_sys_state(st: VehicleState) -> tuple:
    """VTOL and landed state both UNDEFINED: ArduSub overrides neither of GCS_MAVLINK's defaults."""
    return (mavlink2.MAVLink_extended_sys_state_message(mavlink2.MAV_VTOL_STATE_UNDEFINED,
                                                        mavlink2.MAV_LANDED_STATE_UNDEFINED),)


def mission_current(st: VehicleState) -> tuple:
    return (mavlink2.MAVLink_mission_current_message(st.mission_seq, st.mission_total, st.mission_state),)


BUILDERS: dict[int, Callable[[VehicleState], tuple]] = {
    mavlink2.MAVLINK_MSG_ID_HEARTBEAT: heartbeat,
    mavlink2.MAVLINK_MSG_ID_SYS_STATUS: sys_status,
    mavlink2.MAVLINK_MSG_ID_BATTERY_STATUS: battery_status,
    mavlink2.MAVLINK_MSG_ID_SYSTEM_TIME: system_time,
    mavlink2.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: global_position_int,
    mavlink2.MAVLINK_MSG_ID_LOCAL_POSITION_NED: local_position_ned,
    mavlink2.MAVLINK_MSG_ID_VFR_HUD: vfr_hud,
    mavlink2.MAVLINK_MSG_ID_ATTITUDE: attitude,
    mavlink2.MAVLINK_MSG_ID_AHRS2: ahrs2,
    mavlink2.MAVLINK_MSG_ID_SCALED_PRESSURE: scaled_pressure,
    mavlink2.MAVLINK_MSG_ID_SCALED_PRESSURE2: scaled_pressure2,
    mavlink2.MAVLINK_MSG_ID_RAW_IMU: raw_imu,
    mavlink2.MAVLINK_MSG_ID_SCALED_IMU2: scaled_imu2,
    mavlink2.MAVLINK_MSG_ID_FLIGHT_INFORMATION: flight_information,
    mavlink2.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW: servo_output_raw,
    mavlink2.MAVLINK_MSG_ID_RC_CHANNELS: rc_channels,
    mavlink2.MAVLINK_MSG_ID_POSITION_TARGET_GLOBAL_INT: position_target_global_int,
    mavlink2.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED: position_target_local_ned,
    mavlink2.MAVLINK_MSG_ID_NAV_CONTROLLER_OUTPUT: nav_controller_output,
    mavlink2.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT: named_value_float,
    mavlink2.MAVLINK_MSG_ID_MISSION_CURRENT: mission_current,
    mavlink2.MAVLINK_MSG_ID_HOME_POSITION: home_position,
    mavlink2.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN: gps_global_origin,
    mavlink2.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: extended_sys_state,
    mavlink2.MAVLINK_MSG_ID_DISTANCE_SENSOR: distance_sensor,
    mavlink2.MAVLINK_MSG_ID_RANGEFINDER: rangefinder,
    mavlink2.MAVLINK_MSG_ID_GPS_RAW_INT: gps_raw_int,
    mavlink2.MAVLINK_MSG_ID_EKF_STATUS_REPORT: ekf_status_report,
}
