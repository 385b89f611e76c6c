"""The parameter table and the PARAM_* protocol: complete, consistent, validated, persisted."""

import math

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from firmware_sim.vehicle.config import FirmwareConfig
from firmware_sim.model import ControllerConfig
from tests.support.firmware_rig import Rig

REAL32, INT32 = mavlink2.MAV_PARAM_TYPE_REAL32, mavlink2.MAV_PARAM_TYPE_INT32
REQUIRED = ("SYSID_THISMAV", "SMC_LAMBDA", "SMC_PHI", "SMC_ETA", "SMC_SWITCH", "EET_XI", "EET_U1", "EET_U2",
            "EET_CONT", "EET_PLANNER", "THR_MIN", "THR_MAX", "VEH_A", "VEH_C", "VEH_N", "VEH_DA", "VEH_DC",
            "VEH_DN", "VEH_D", "FS_GCS_ENABLE", "FS_GCS_TIMEOUT", "FS_DEPTH_MAX", "BATT_CAPACITY",
            "BATT_FS_LOW_ACT", "BATT_LOW_MAH", "SR0_POSITION", "SR0_EXTRA1", "SR0_EXTRA2", "SR0_EXTRA3",
            "SR0_EXT_STAT", "SR0_RAW_SENS", "SR0_RC_CHAN", "FS_PILOT_INPUT", "FS_LEAK_ENABLE")


def test_the_list_is_complete_and_its_count_and_indices_are_consistent_after_the_banner():
    """ArduSub's banner (GCS_MAVLINK_Sub::send_banner) to the asking station first: firmware, board id, frame."""
    rig = Rig()
    replies = rig.send(mavlink2.MAVLink_param_request_list_message(1, 1))
    banner, values = replies[:3], replies[3:]
    assert [m.get_type() for m in banner] == ["STATUSTEXT"] * 3 and banner[0].text.startswith("ArduSub V4.5.0")
    assert len(banner[1].text) == 32 and banner[2].text == "Frame: VECTORED"
    assert not rig.received("STATUSTEXT")             # to the asking link alone
    names = [v.param_id for v in values]
    assert set(REQUIRED) <= set(names)
    assert len(set(names)) == len(names) == values[0].param_count
    assert {v.param_count for v in values} == {len(values)}
    assert sorted(v.param_index for v in values) == list(range(len(values)))
    assert all(len(n) <= 16 for n in names)
    by_name = {v.param_id: v.param_value for v in values}
    assert by_name == pytest.approx(rig.ap.param_values())


def test_defaults_come_from_the_firmware_config():
    rig = Rig(FirmwareConfig(controller=ControllerConfig(lam=3.0), sysid=7))
    p = rig.ap.param_values()
    assert p["SMC_LAMBDA"] == 3.0 and p["SYSID_THISMAV"] == 7
    assert p["THR_MAX"] == rig.config.thrust.max_n and p["VEH_A"] == rig.config.vehicle.A
    assert p["FS_GCS_ENABLE"] == 2 and p["FS_GCS_TIMEOUT"] == 5.0
    assert p["SR0_EXTRA1"] == 10 and p["SR0_POSITION"] == 3


def test_read_by_name_and_by_index_agree():
    rig = Rig()
    by_name = rig.send(mavlink2.MAVLink_param_request_read_message(1, 1, b"SMC_PHI", -1))
    assert len(by_name) == 1 and by_name[0].param_id == "SMC_PHI"
    by_index = rig.send(mavlink2.MAVLink_param_request_read_message(1, 1, b"", by_name[0].param_index))
    assert by_index[0].param_id == "SMC_PHI" and by_index[0].param_value == by_name[0].param_value
    assert by_name[0].param_type == REAL32
    integer = rig.send(mavlink2.MAVLink_param_request_read_message(1, 1, b"FS_GCS_ENABLE", -1))
    assert integer[0].param_type == INT32


def test_set_is_echoed_applied_and_reported_for_persistence():
    rig = Rig()
    assert [m.param_value for m in rig.set_param("SMC_LAMBDA", 4.0)] == [4.0]
    assert rig.ap.param_values()["SMC_LAMBDA"] == 4.0
    assert rig.ap.controller.lam == 4.0
    assert rig.ap.drain_changed_params() == {"SMC_LAMBDA": 4.0}
    assert rig.ap.drain_changed_params() == {}


@pytest.mark.parametrize("name, value", [("SMC_LAMBDA", -1.0), ("SMC_PHI", math.nan), ("FS_GCS_ENABLE", 7),
                                         ("FS_GCS_ENABLE", 1.5), ("THR_MAX", 1e9), ("EET_U2", 2.0),
                                         ("SYSID_THISMAV", 9)])
def test_bad_values_are_refused_with_the_old_value_echoed(name, value):
    rig = Rig()
    old = rig.ap.param_values()[name]
    assert [m.param_value for m in rig.set_param(name, value)] == [pytest.approx(old)]
    assert rig.ap.param_values()[name] == old
    assert any(t.startswith(name) for t in rig.texts())
    assert rig.ap.drain_changed_params() == {}


def test_an_unknown_name_gets_no_reply_and_no_text_as_from_ardupilot():
    """ArduPilot answers neither a read nor a set of a name it has not (a ground station times out); the refusal
    is an event for the telemetry planes only, and nothing changes."""
    rig = Rig()
    before = rig.ap.param_values()
    assert rig.set_param("NO_SUCH_PARAM", 1.0) == [] and rig.send(mavlink2.MAVLink_param_set_message(
        1, 1, b"NO_SUCH_PARAM", 1.0, REAL32)) == []  # no reply at all
    assert rig.send(mavlink2.MAVLink_param_request_read_message(1, 1, b"NO_SUCH_PARAM", -1)) == []
    assert not rig.texts() and [e["text"] for e in rig.events_of("refusal")] == ["Unknown parameter NO_SUCH_PARAM"] * 3
    assert rig.ap.param_values() == before


def test_stored_values_are_restored_and_bad_ones_ignored_with_a_warning():
    rig = Rig(stored_params={"SMC_ETA": 0.01, "SR0_EXTRA1": 4, "NOPE": 1.0, "VEH_A": -5.0})
    p = rig.ap.param_values()
    assert p["SMC_ETA"] == 0.01 and p["SR0_EXTRA1"] == 4 and p["VEH_A"] == rig.config.vehicle.A
    assert len([t for t in rig.texts() if t.startswith("Param ignored")]) == 2
    rig.run(2.0)
    assert 7 <= len(rig.received("ATTITUDE")) <= 9      # 4 Hz instead of 10


def test_a_stream_rate_parameter_changes_the_stream():
    rig = Rig()
    rig.set_param("SR0_EXTRA2", 1, INT32)
    rig.clear()
    rig.run(4.0)
    assert 3 <= len(rig.received("VFR_HUD")) <= 5


def test_vehicle_parameters_take_effect_on_the_next_plan():
    rig = Rig()
    rig.arm()
    rig.set_mode("GUIDED")
    rig.set_param("EET_U2", 60.0)
    rig.goal_global(10.0)
    plan = rig.events_of("plan")[-1]["plan"]
    assert plan["segments"][0]["thrust_n"] == 60.0
