"""The pytest plugin used the way a user's project would: tests that only name the fixtures."""

from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from gcs_tools import CommandRefused, Vehicle, VehicleError
from gcs_tools.client.mission_file import parse_mission, to_mission_items
from gcs_tools.client.mission_item import MISSION_FRAME, MissionItem


def test_my_dive(uvsitl_vehicle):
    uvsitl_vehicle.arm()
    uvsitl_vehicle.set_mode("GUIDED")
    uvsitl_vehicle.goto_depth(3.0)
    seen = []
    state = uvsitl_vehicle.wait_arrival(3.0, timeout_s=60, progress=seen.append)
    assert abs(state.depth_m - 3.0) <= 0.1
    assert seen and seen[0].depth_m < seen[-1].depth_m
    assert uvsitl_vehicle.mode == "GUIDED" and uvsitl_vehicle.armed
    assert any(t.text.startswith("Plan 3.00 m") for t in uvsitl_vehicle.statustexts)


def test_refusals_carry_the_vehicles_reason(uvsitl_vehicle):
    with pytest.raises(VehicleError, match="unknown mode 'hover'"):
        uvsitl_vehicle.set_mode("hover")
    with pytest.raises(CommandRefused) as refused:
        uvsitl_vehicle.start_mission()            # disarmed: ArduSub answers FAILED
    assert refused.value.result in ("FAILED", "DENIED")
    assert not uvsitl_vehicle.armed


def test_mission_upload_download_clear(uvsitl_vehicle):
    items = to_mission_items(parse_mission("- depth: 4\n  hold: 2\n- depth: 8\n- surface: true\n"))
    uvsitl_vehicle.upload_mission(items)
    back = uvsitl_vehicle.download_mission()
    assert [(i.command, i.z) for i in back] == [(i.command, i.z) for i in items]
    assert back[0].param1 == 2.0
    uvsitl_vehicle.clear_mission()
    assert uvsitl_vehicle.download_mission() == []


def test_an_item_the_vehicle_gets_twice_is_no_refusal(uvsitl_vehicle, monkeypatch):
    """Each item sent twice, as when the vehicle re-requests one whose copy was on the way: it answers the late
    copy INVALID_SEQUENCE and asks for the next; the upload goes on and completes."""
    connection, acks = uvsitl_vehicle.connection, []
    send = connection.send_to_vehicle
    connection.listeners.append(lambda msg: msg.get_type() == "MISSION_ACK" and acks.append(msg.type))

    def twice(method: str, *args) -> None:
        send(method, *args)
        if method == "mission_item_int_send":
            send(method, *args)

    monkeypatch.setattr(connection, "send_to_vehicle", twice)
    items = to_mission_items(parse_mission("- depth: 4\n- depth: 8\n- surface: true\n"))
    uvsitl_vehicle.upload_mission(items)
    monkeypatch.undo()
    assert [(i.command, i.z) for i in uvsitl_vehicle.download_mission()] == [(i.command, i.z) for i in items]
    assert {mavlink2.MAV_MISSION_INVALID_SEQUENCE, mavlink2.MAV_MISSION_ACCEPTED} <= set(acks), acks


def test_a_refused_mission_item(uvsitl_vehicle):
    above_water = MissionItem(mavlink2.MAV_CMD_NAV_WAYPOINT, MISSION_FRAME, z=5.0)   # alt > 0: ArduSub says BAD NAV ALT at run time
    deep = MissionItem(mavlink2.MAV_CMD_NAV_WAYPOINT, MISSION_FRAME, z=-5000.0)
    uvsitl_vehicle.upload_mission([above_water])
    with pytest.raises(VehicleError, match="mission upload refused"):
        uvsitl_vehicle.upload_mission([deep])


@pytest.mark.uvsitl(speedup=20)
def test_marker_options_reach_the_process(uvsitl_process, uvsitl_vehicle):
    assert uvsitl_process.ready["speedup"] == "20"
    assert uvsitl_vehicle.get_param("SYSID_THISMAV") == 1
    uvsitl_vehicle.set_message_interval("GLOBAL_POSITION_INT", 25)
    assert uvsitl_vehicle.wait_for("GLOBAL_POSITION_INT", 5.0) is not None


@pytest.mark.parametrize("uvsitl_process", [{"args": ["--sysid", "7"], "speedup": 5}], indirect=True)
def test_fixture_parameter(uvsitl_process, uvsitl_vehicle):
    assert uvsitl_process.ready["sysid"] == "7"
    assert uvsitl_vehicle.target_system == 7
    assert uvsitl_vehicle.set_param("FS_GCS_TIMEOUT", 8) == 8


def test_the_process_is_stopped_afterwards_and_leaves_its_figures(uvsitl_process, uvsitl_vehicle):
    uvsitl_vehicle.arm()
    assert uvsitl_process.figures is None              # written at exit
    assert uvsitl_process.stop() == 0                  # SIGINT: a clean exit
    assert uvsitl_process.stop() == 0                  # idempotent
    figures = uvsitl_process.figures
    assert figures["exit_code"] == 0 and figures["simulated_s"] > 0 and figures["speedup"] == 10.0
    assert figures["frames"]["received"] > 0 and figures["frames"]["bad_dropped"] == 0
    assert figures["lateness"]["ticks"] == sum(n for _, n in figures["lateness"]["histogram"])


def test_a_disarm_mid_dive_ends_the_wait_with_the_vehicles_words(uvsitl_process, uvsitl_vehicle):
    uvsitl_vehicle.arm()
    uvsitl_vehicle.set_mode("GUIDED")
    uvsitl_vehicle.goto_depth(20.0)
    uvsitl_vehicle.wait_for("GLOBAL_POSITION_INT", 10.0, lambda m: m.relative_alt < -500)   # below 0.5 m
    with Vehicle(uvsitl_process.mavlink_url, source_system=254) as second_gcs:           # a second ground station
        second_gcs.disarm(force=True)
    with pytest.raises(VehicleError, match="vehicle disarmed while waiting for arrival at 20 m") as err:
        uvsitl_vehicle.wait_arrival(20.0, timeout_s=60)
    assert "Disarming motors" in err.value.reason
