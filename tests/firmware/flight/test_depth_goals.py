"""Depth goals: planned by the EET planner from the current state, tracked by the SMC, refused when unsafe."""

import math

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from firmware_sim.vehicle.config import FirmwareConfig
from firmware_sim.model import PlannerConfig
from firmware_sim.control.planner import plan
from tests.support.firmware_rig import Rig

ACCEPTED, DENIED = mavlink2.MAV_RESULT_ACCEPTED, mavlink2.MAV_RESULT_DENIED
REPOSITION = mavlink2.MAV_CMD_DO_REPOSITION


def here(rig: Rig) -> tuple[float, float]:
    """The vehicle's own latitude and longitude (degrees), home's: where a DO_REPOSITION ArduSub flies goes."""
    home = rig.config.position.home
    return home.lat_deg, home.lon_deg


def reposition(rig: Rig, depth_m: float, flags: int = 0) -> int:
    """DO_REPOSITION as COMMAND_LONG to depth_m (m) where the vehicle is (relative altitude -depth)."""
    return rig.ack(REPOSITION, -1, flags, 0, 0, *here(rig), -depth_m)


def guided_rig(**kw) -> Rig:
    rig = Rig(**kw)
    assert rig.arm() == ACCEPTED
    assert rig.set_mode("GUIDED") == ACCEPTED
    rig.run(0.5)
    rig.clear()
    return rig


def test_a_12_m_goal_arrives_within_the_planned_time_and_holds():
    rig = guided_rig()
    rig.goal_global(12.0)
    plans = [e for e in rig.events_of("plan") if e["target_depth_m"] == 12.0]
    assert len(plans) == 1
    arrival = plans[0]["arrival_s"]
    expected = plan(0.0, 0.0, 12.0, rig.config.vehicle, rig.config.thrust, rig.config.planner, 0.0)
    assert plans[0]["plan"]["plan"] == expected.plan == "I"
    assert plans[0]["energy_j"] > 0.0
    assert any(t.startswith("Plan 12.00 m: arrive in") for t in rig.texts())
    assert rig.run_until(lambda r: r.events_of("arrival"), timeout_s=arrival - rig.t + 1.0)
    assert rig.t <= arrival + 1.0
    rig.run(2.0)
    assert abs(rig.z - 12.0) < 0.01
    snap = rig.ap.snapshot()
    assert snap["mode"] == "GUIDED" and snap["armed"] and snap["target_depth_m"] == 12.0
    assert abs(snap["thrust_n"] - rig.config.vehicle.N) < 0.5     # holding needs the net buoyancy only


def test_a_new_goal_mid_dive_replans_from_the_reference_seamlessly():
    rig = guided_rig()
    rig.goal_global(12.0)
    rig.run(4.0)
    before = rig.ap.snapshot()
    rig.goal_global(6.0)
    replan = rig.events_of("plan")[-1]
    assert replan["target_depth_m"] == 6.0
    assert replan["plan"]["z_start_m"] == pytest.approx(before["z_d_m"], abs=0.01)
    assert replan["plan"]["segments"][0]["v_start_mps"] == pytest.approx(before["v_d_mps"], abs=0.01)
    rig.step()
    after = rig.ap.snapshot()
    assert after["z_d_m"] == pytest.approx(before["z_d_m"], abs=0.01)
    assert after["v_d_mps"] == pytest.approx(before["v_d_mps"], abs=0.01)
    assert rig.run_until(lambda r: r.events_of("arrival"), timeout_s=30.0)
    rig.run(2.0)
    assert abs(rig.z - 6.0) < 0.02


def test_an_ascent_goal_by_reposition_and_local_ned():
    rig = guided_rig()
    assert reposition(rig, 3.0) == ACCEPTED
    assert rig.run_until(lambda r: r.events_of("arrival"), timeout_s=20.0)
    rig.clear()
    rig.send(mavlink2.MAVLink_set_position_target_local_ned_message(
        0, 1, 1, mavlink2.MAV_FRAME_LOCAL_NED, 0b110111111000, 0, 0, 1.0, 0, 0, 0, 0, 0, 0, 0, 0))
    assert rig.events_of("plan")[-1]["target_depth_m"] == 1.0
    assert rig.run_until(lambda r: r.events_of("arrival"), timeout_s=20.0)
    assert abs(rig.z - 1.0) < 0.05


def test_local_ned_offset_frame_is_relative_to_the_current_depth():
    rig = guided_rig()
    reposition(rig, 2.0)
    rig.run_until(lambda r: r.events_of("arrival"), timeout_s=20.0)
    rig.send(mavlink2.MAVLink_set_position_target_local_ned_message(
        0, 1, 1, mavlink2.MAV_FRAME_LOCAL_OFFSET_NED, 0b110111111000, 0, 0, 1.5, 0, 0, 0, 0, 0, 0, 0, 0))
    assert rig.events_of("plan")[-1]["target_depth_m"] == pytest.approx(rig.z + 1.5, abs=0.01)


def test_alt_hold_holds_the_entry_depth_and_takes_a_new_depth_from_global_int():
    rig = guided_rig()
    rig.goal_global(3.0)
    rig.run_until(lambda r: r.events_of("arrival"), timeout_s=20.0)
    rig.clear()
    assert rig.set_mode("ALT_HOLD") == ACCEPTED
    hold = rig.events_of("plan")[-1]
    assert hold["target_depth_m"] == pytest.approx(rig.z, abs=0.01)
    rig.goal_global(5.0)
    assert rig.events_of("plan")[-1]["target_depth_m"] == 5.0
    assert rig.run_until(lambda r: abs(r.z - 5.0) < 0.02 and r.events_of("arrival"), timeout_s=20.0)


def test_position_ignored_in_type_mask_is_not_a_depth_goal():
    rig = guided_rig()
    rig.clear()
    z_ignore = 0b110111111000 | mavlink2.POSITION_TARGET_TYPEMASK_Z_IGNORE
    rig.goal_global(8.0, type_mask=z_ignore)
    rig.send(mavlink2.MAVLink_set_position_target_local_ned_message(
        0, 1, 1, mavlink2.MAV_FRAME_LOCAL_NED, z_ignore, 0, 0, 8.0, 0, 0, 0, 0, 0, 0, 0, 0))
    assert rig.events_of("plan") == []
    assert rig.ap.snapshot()["target_depth_m"] != 8.0


@pytest.mark.parametrize("depth", [150.0, -2.0, math.nan, math.inf])
def test_unsafe_goals_are_denied_with_a_statustext_and_change_nothing(depth):
    rig = guided_rig()
    rig.goal_global(2.0)
    rig.run(1.0)
    before = rig.ap.snapshot()
    rig.clear()
    assert reposition(rig, depth) == DENIED
    rig.goal_global(depth)
    refusals = rig.events_of("refusal")
    assert len(refusals) == 2
    assert len([t for t in rig.texts() if t.startswith("Depth goal refused")]) == 2
    assert rig.events_of("plan") == []
    assert rig.ap.snapshot()["target_depth_m"] == before["target_depth_m"] == 2.0


def test_goals_are_not_flown_while_disarmed_and_the_thrust_stays_zero():
    """DO_REPOSITION disarmed is ACCEPTED, as ArduSub takes it (its GUIDED drops a disarmed destination), a
    SET_POSITION_TARGET refused saying why; nothing is planned, no thrust, and arming holds where the vehicle is."""
    rig = Rig()
    assert rig.set_mode("GUIDED") == ACCEPTED
    assert reposition(rig, 5.0) == ACCEPTED
    rig.goal_global(5.0)
    assert any("disarmed" in t for t in rig.texts()) and not rig.events_of("plan")
    rig.run(2.0)
    assert {thrust for _, _, _, thrust in rig.trace} == {0.0}
    assert rig.ap.snapshot()["armed"] is False
    assert rig.arm() == ACCEPTED and rig.events_of("plan")[-1]["target_depth_m"] == 0.0


def test_reposition_outside_guided_needs_the_change_mode_flag():
    rig = Rig()
    rig.arm()
    assert reposition(rig, 2.0) == DENIED
    assert rig.ap.snapshot()["mode"] == "MANUAL"
    assert reposition(rig, 2.0, mavlink2.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE) == ACCEPTED
    assert rig.ap.snapshot()["mode"] == "GUIDED"
    assert rig.events_of("plan")[-1]["target_depth_m"] == 2.0


def test_reposition_as_command_int_in_relative_and_absolute_frames():
    """COMMAND_INT's x/y are degE7; above mean sea level the depth is home's altitude (the surface) less alt."""
    rig = guided_rig()
    home = rig.config.position.home
    assert rig.ack(REPOSITION, -1, 0, 0, 0, home.lat_e7, home.lon_e7, -4.0, as_int=True,
                   frame=mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT) == ACCEPTED
    assert rig.events_of("plan")[-1]["target_depth_m"] == 4.0
    assert rig.ack(REPOSITION, -1, 0, 0, 0, home.lat_e7, home.lon_e7, home.alt_m - 3.0, as_int=True,
                   frame=mavlink2.MAV_FRAME_GLOBAL_INT) == ACCEPTED
    assert rig.events_of("plan")[-1]["target_depth_m"] == 3.0


def test_reposition_where_arducopter_would_fill_in_here_or_travel_is_refused():
    """ArduSub's sanitize fills lat/lon 0,0 and a relative altitude 0 with the vehicle's own (DENIED); a place
    farther than WPNAV_RADIUS would need travel this vehicle cannot do (FAILED, saying so)."""
    rig = guided_rig()
    home = rig.config.position.home
    for x, y, z, frame in ((0, 0, -4.0, mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT),
                           (home.lat_e7, home.lon_e7, 0.0, mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT),
                           (home.lat_e7, home.lon_e7, -4.0, mavlink2.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT)):
        assert rig.ack(REPOSITION, -1, 0, 0, 0, x, y, z, as_int=True, frame=frame) == DENIED
    north = home.lat_e7 + 1000     # 11 m north: beyond WPNAV_RADIUS (2 m)
    assert rig.ack(REPOSITION, -1, 0, 0, 0, north, home.lon_e7, -4.0, as_int=True,
                   frame=mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT) == mavlink2.MAV_RESULT_FAILED
    assert any(t.startswith("Guided: target 11 m away") for t in rig.texts())
    assert not [e for e in rig.events_of("plan") if e["target_depth_m"] == 4.0]


def test_a_depth_limit_parameter_lowers_the_deepest_goal():
    rig = guided_rig()
    rig.set_param("FS_DEPTH_MAX", 10.0)
    assert reposition(rig, 12.0) == DENIED
    assert reposition(rig, 10.0) == ACCEPTED
    assert rig.run_until(lambda r: r.events_of("arrival"), timeout_s=25.0)
    rig.run(1.0)
    assert rig.events_of("failsafe") == [] and rig.ap.snapshot()["mode"] == "GUIDED"   # on the limit is fine


def test_surface_mode_ascends_then_holds_at_the_surface_in_alt_hold():
    rig = guided_rig()
    rig.goal_global(2.0)
    rig.run_until(lambda r: r.events_of("arrival"), timeout_s=20.0)
    rig.clear()
    assert rig.ack(mavlink2.MAV_CMD_NAV_LAND) == ACCEPTED
    assert rig.ap.snapshot()["mode"] == "SURFACE"
    assert rig.events_of("plan")[-1]["target_depth_m"] == 0.0
    assert rig.run_until(lambda r: r.ap.snapshot()["mode"] == "ALT_HOLD", timeout_s=30.0)
    assert rig.z < 0.1
    assert rig.ap.snapshot()["armed"]


def test_manual_control_z_drives_thrust_over_the_bounds_through_the_pilot_gain_as_ardusub():
    """transform_manual_control_to_rc_override: the throttle's swing is 0.8 us * gain * JS_THR_GAIN a unit of z, so
    at JS_GAIN_DEFAULT 0.5 full stick is half the thrust; the gain buttons (BTN11 up, BTN12 down) step it by
    (JS_GAIN_MAX - JS_GAIN_MIN) / (JS_GAIN_STEPS - 1), saying "#Gain is NN%", and PilotGain streams it."""
    rig = Rig()
    rig.arm()
    thrust = rig.config.thrust
    for z, expected in ((500, 0.0), (1000, thrust.min_n / 2), (0, thrust.max_n / 2), (750, thrust.min_n / 4)):
        rig.send(mavlink2.MAVLink_manual_control_message(1, 0, 0, z, 0, 0))
        rig.step()
        assert rig.thrust == pytest.approx(expected)
    assert rig.set_mode("STABILIZE") == ACCEPTED
    rig.step()
    assert rig.thrust == pytest.approx(thrust.min_n / 4)
    for buttons in (1 << 11, 0, 1 << 11, 1 << 11):        # pressed, released, pressed and held: two steps
        rig.send(mavlink2.MAVLink_manual_control_message(1, 0, 0, 1000, 0, buttons))
    assert [t for t in rig.texts() if t.startswith("#Gain")] == ["#Gain is 75%", "#Gain is 100%"]
    rig.step()
    assert rig.thrust == pytest.approx(thrust.min_n)
    rig.send(mavlink2.MAVLink_manual_control_message(1, 0, 0, 1000, 0, 1 << 12))
    rig.run(1.0)
    assert rig.texts()[-1] == "#Gain is 75%" and rig.thrust == pytest.approx(thrust.min_n * 0.75, abs=0.5)
    assert rig.received("NAMED_VALUE_FLOAT") and \
        [m.value for m in rig.received("NAMED_VALUE_FLOAT") if m.name == "PilotGain"][-1] == 0.75


def test_time_optimal_planner_selected_by_parameter_plans_faster():
    rig = guided_rig(config=FirmwareConfig(planner=PlannerConfig()))
    rig.goal_global(5.0)
    eet = rig.events_of("plan")[-1]["plan"]
    rig.set_param("EET_PLANNER", 1, mavlink2.MAV_PARAM_TYPE_INT32)
    rig.goal_global(5.1)
    fast = rig.events_of("plan")[-1]["plan"]
    assert fast["planner"] == "time-optimal" and eet["planner"] == "eet"
    assert fast["t_end"] < eet["t_end"]


def test_a_repeated_target_is_not_a_new_plan():
    rig = guided_rig()
    for _ in range(5):
        rig.goal_global(4.0)
        rig.run(0.5)
    assert len(rig.events_of("plan")) == 1


def test_noisy_sensor_uses_the_firmware_filter_and_still_arrives():
    rig = guided_rig(noise_pa=50.0)
    rig.goal_global(3.0)
    assert rig.run_until(lambda r: r.events_of("arrival"), timeout_s=30.0)
    rig.run(3.0)
    assert abs(rig.z - 3.0) < 0.05


FULL_GAIN = {"JS_GAIN_DEFAULT": 1.0}   # the stick's full swing (the default gain of 0.5 halves it)


def hold_stick(rig: Rig, z: int, seconds: float) -> None:
    """MANUAL_CONTROL at 10 Hz for `seconds`, as a joystick sends it (FS_PILOT_TIMEOUT would centre it)."""
    for _ in range(round(seconds * 10)):
        rig.send(mavlink2.MAVLink_manual_control_message(1, 0, 0, z, 0, 0))
        rig.run(0.1)


def test_in_alt_hold_the_pilot_stick_asks_a_climb_rate_and_letting_go_holds_the_depth():
    """mode_althold.cpp: beyond THR_DZ the stick asks a rate up to PILOT_SPEED_DN / PILOT_SPEED_UP, reached at
    PILOT_ACCEL_Z; let go, the reference stops at PILOT_ACCEL_Z and that depth is held (the stick kept at neutral,
    as a joystick sends it: stopping MANUAL_CONTROL disarms, FS_PILOT_INPUT 2)."""
    rig = guided_rig(stored_params=FULL_GAIN)
    assert rig.set_mode("ALT_HOLD") == ACCEPTED
    for name, value in (("PILOT_SPEED_DN", 40), ("PILOT_SPEED_UP", 30), ("PILOT_ACCEL_Z", 200)):
        rig.set_param(name, value, mavlink2.MAV_PARAM_TYPE_INT32)
    hold_stick(rig, 550, 1.0)                                                  # inside THR_DZ: still holding
    assert abs(rig.z) < 0.01
    hold_stick(rig, 0, 4.0)                                                    # full down: 0.4 m/s
    snap = rig.ap.snapshot()
    assert snap["v_d_mps"] == pytest.approx(0.4) and abs(rig.v - 0.4) < 0.02
    assert rig.z == pytest.approx(0.4 * 4.0 - 0.4 ** 2 / (2 * 2.0), abs=0.05)  # 0.2 s of ramp at 2 m/s^2
    hold_stick(rig, 1000, 2.0)                                                 # full up: -0.3 m/s
    assert rig.ap.snapshot()["v_d_mps"] == pytest.approx(-0.3) and abs(rig.v + 0.3) < 0.02
    hold_stick(rig, 500, 1.0)                                                  # let go
    held = rig.events_of("plan")[-1]
    assert held["source"] == "hold" and 0.5 < held["target_depth_m"] < rig.z + 0.05
    hold_stick(rig, 500, 5.0)
    assert abs(rig.z - held["target_depth_m"]) < 0.02 and rig.ap.snapshot()["mode"] == "ALT_HOLD"


def test_the_pilot_never_asks_more_than_the_thrust_bounds_can_hold_against_the_drag():
    rig = guided_rig(stored_params=FULL_GAIN)
    assert rig.set_mode("ALT_HOLD") == ACCEPTED
    hold_stick(rig, 0, 8.0)                                                    # full down, PILOT_SPEED_UP 5 m/s
    veh, thr = rig.ap.vehicle, rig.ap.thrust
    reach = (thr.max_n - veh.N) / veh.C
    assert rig.ap.snapshot()["v_d_mps"] == pytest.approx(0.9 * reach ** 0.5)
    assert abs(rig.v - rig.ap.snapshot()["v_d_mps"]) < 0.05 and rig.thrust < thr.max_n
