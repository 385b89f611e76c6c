"""Bad input never breaks the firmware: any command with any parameters gets exactly one ack, nothing raises."""

import math

from hypothesis import given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from firmware_sim.vehicle.readings import SensorReading
from tests.support.firmware_rig import Rig

OURS = [mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, mavlink2.MAV_CMD_DO_SET_MODE, mavlink2.MAV_CMD_MISSION_START,
        mavlink2.MAV_CMD_DO_REPOSITION, mavlink2.MAV_CMD_NAV_LAND, mavlink2.MAV_CMD_NAV_RETURN_TO_LAUNCH,
        mavlink2.MAV_CMD_REQUEST_MESSAGE, mavlink2.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES,
        mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL, mavlink2.MAV_CMD_GET_MESSAGE_INTERVAL]
floats = st.one_of(st.floats(width=32), st.sampled_from([0.0, 1.0, -1.0, 21196.0, 4.0, 19.0, math.nan]))
RIG = Rig()
RIG.arm()


@settings(max_examples=300, deadline=None)
@given(command=st.one_of(st.sampled_from(OURS), st.integers(0, 65535)), params=st.lists(floats, min_size=7,
                                                                                         max_size=7),
       as_int=st.booleans(), frame=st.integers(0, 21))
def test_any_command_gets_exactly_one_ack(command, params, as_int, frame):
    if as_int:
        params[4] = float(int(params[4])) if math.isfinite(params[4]) and abs(params[4]) < 2**31 else 0.0
        params[5] = float(int(params[5])) if math.isfinite(params[5]) and abs(params[5]) < 2**31 else 0.0
    replies = RIG.command(command, *params, as_int=as_int, frame=frame)
    acks = [r for r in replies if r.get_type() == "COMMAND_ACK"]
    assert len(acks) == 1 and acks[0].command == command
    RIG.step()


@settings(max_examples=200, deadline=None)
@given(alt=floats, type_mask=st.integers(0, 65535), frame=st.integers(0, 21), z=floats,
       name=st.text(max_size=16), value=floats, manual_z=st.integers(-1000, 1000),
       stream=st.tuples(st.integers(0, 255), st.integers(0, 65535), st.integers(0, 255)))
def test_targets_params_and_sticks_with_any_values_never_raise(alt, type_mask, frame, z, name, value, manual_z,
                                                               stream):
    RIG.set_mode("GUIDED")
    RIG.send(mavlink2.MAVLink_request_data_stream_message(1, 1, *stream))
    assert all(0 <= v <= 400 for k, v in RIG.ap.param_values().items() if k.startswith("SR0_"))
    RIG.goal_global(-alt, type_mask=type_mask, frame=frame)
    RIG.send(mavlink2.MAVLink_set_position_target_local_ned_message(0, 1, 1, frame, type_mask, 0, 0, z,
                                                                    0, 0, 0, 0, 0, 0, 0, 0))
    RIG.send(mavlink2.MAVLink_param_set_message(1, 1, name.encode("utf-8")[:16], value,
                                                mavlink2.MAV_PARAM_TYPE_REAL32))
    RIG.send(mavlink2.MAVLink_manual_control_message(1, 0, 0, manual_z, 0, 0))
    RIG.step()
    snap = RIG.ap.snapshot()
    assert math.isfinite(snap["thrust_n"])
    assert RIG.config.thrust.min_n <= snap["thrust_n"] <= RIG.config.thrust.max_n
    assert math.isnan(snap["target_depth_m"]) or 0.0 <= snap["target_depth_m"] <= 100.0


def test_a_non_finite_sensor_reading_counts_as_a_sensor_dropout():
    rig = Rig()
    rig.arm()
    rig.set_mode("ALT_HOLD")
    rig.run(0.5)
    for k in range(100):
        rig.ap.tick(SensorReading(rig.t + k * 0.005, math.nan, 15.0, math.inf))
    snap = rig.ap.snapshot()
    assert "sensor" in snap["failsafe"] and snap["mode"] == "MANUAL"
    assert math.isfinite(snap["depth_m"]) and math.isfinite(snap["thrust_n"])
