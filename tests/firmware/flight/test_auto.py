"""AUTO: a mission uploaded over the MISSION_* protocol runs through the autopilot's planner and SMC."""

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from tests.support.firmware_rig import Rig

WP, RELATIVE = mavlink2.MAV_CMD_NAV_WAYPOINT, mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT


def item(seq: int, command: int, alt: float = 0.0, p1: float = 0.0, frame: int = RELATIVE):
    return mavlink2.MAVLink_mission_item_int_message(1, 1, seq, frame, command, 0, 1, p1, 0, 0, 0, 0, 0, alt)


def upload(rig: Rig, items: list) -> int:
    """Upload home + items the way a GCS does (answering each MISSION_REQUEST); the final MISSION_ACK type."""
    mission = [item(0, WP, frame=mavlink2.MAV_FRAME_GLOBAL)] + [item(i + 1, *it) for i, it in enumerate(items)]
    replies = rig.send(mavlink2.MAVLink_mission_count_message(1, 1, len(mission), 0))
    while True:
        requests = [r for r in replies if r.get_type() in ("MISSION_REQUEST", "MISSION_REQUEST_INT")]
        acks = [r for r in replies if r.get_type() == "MISSION_ACK"]
        if acks:
            return acks[0].type
        replies = rig.send(mission[requests[0].seq])


def test_three_depths_run_in_auto_with_mission_item_reached():
    rig = Rig()
    assert upload(rig, [(WP, -4.0, 1.0), (WP, -2.0, 0.0), (WP, -5.0, 0.0)]) == mavlink2.MAV_MISSION_ACCEPTED
    listing = rig.send(mavlink2.MAVLink_mission_request_list_message(1, 1, 0))
    assert listing[0].get_type() == "MISSION_COUNT" and listing[0].count == 4
    rig.arm()
    assert rig.ack(mavlink2.MAV_CMD_MISSION_START) == mavlink2.MAV_RESULT_ACCEPTED
    assert rig.ap.snapshot()["mode"] == "AUTO"
    assert rig.run_until(lambda r: len(r.received("MISSION_ITEM_REACHED")) >= 3, timeout_s=90.0)
    assert [m.seq for m in rig.received("MISSION_ITEM_REACHED")] == [1, 2, 3]
    goals = [e["target_depth_m"] for e in rig.events_of("plan") if e["source"] == "mission"]
    assert goals == [4.0, 2.0, 5.0]
    assert len(rig.events_of("arrival")) >= 3
    assert abs(rig.z - 5.0) < 0.05
    rig.run(1.0)
    assert rig.ap.snapshot()["mode"] == "ALT_HOLD"             # the mission is done: ArduSub holds depth
    current = rig.received("MISSION_CURRENT")[-1]
    assert current.total == 3
    assert [e for e in rig.events_of("mission") if e.get("seq") == 3]


def test_mission_persists_through_mission_items_and_stored_mission():
    rig = Rig()
    upload(rig, [(WP, -3.0), (mavlink2.MAV_CMD_NAV_LAND,)])
    stored = rig.ap.mission_items()
    again = Rig(stored_mission=stored)
    assert again.ap.mission_items() == stored
    again.arm()
    assert again.set_mode("AUTO") == mavlink2.MAV_RESULT_ACCEPTED


def test_a_waypoint_at_altitude_0_flies_from_the_surface_though_the_estimate_reads_a_hair_above_it():
    """An item at altitude 0 is "here" (MAVSDK's first waypoint where the vehicle floats): the depth to hold,
    the surface when the noisy estimate reads above it, not a goal above the surface refused."""
    rig = Rig(noise_pa=30.0)
    upload(rig, [(WP, 0.0, 1.0), (WP, -2.0, 0.0)])
    rig.arm()
    assert rig.run_until(lambda r: r.ap.state.depth_m < 0.0, timeout_s=5.0)
    assert rig.ack(mavlink2.MAV_CMD_MISSION_START) == mavlink2.MAV_RESULT_ACCEPTED
    assert rig.run_until(lambda r: len(r.received("MISSION_ITEM_REACHED")) >= 2, timeout_s=30.0)
    goals = [e["target_depth_m"] for e in rig.events_of("plan") if e["source"] == "mission"]
    assert goals == [0.0, 2.0]
    assert not [t for t in rig.texts() if "refused" in t]


def test_a_waypoint_above_the_surface_is_refused_at_run_time():
    rig = Rig()
    upload(rig, [(WP, 3.0), (WP, -2.0)])
    rig.arm()
    rig.ack(mavlink2.MAV_CMD_MISSION_START)
    rig.run(1.0)
    assert any(t.startswith("BAD NAV ALT") for t in rig.texts())
    goals = [e["target_depth_m"] for e in rig.events_of("plan") if e["source"] == "mission"]
    assert goals == [2.0]


def test_guided_goto_and_altitude_change_by_mission_item_current_2_and_3():
    """A guided goto (current 2) flies its location's depth where the vehicle is, and is refused elsewhere (lat/lon
    0,0: thousands of km away); an altitude change (current 3) its altitude alone."""
    rig = Rig()
    rig.arm()
    rig.set_mode("GUIDED")
    home = rig.config.position.home
    for current, depth, (lat, lon) in ((2, 3.0, (home.lat_e7, home.lon_e7)), (3, 4.0, (0, 0))):
        goto = mavlink2.MAVLink_mission_item_int_message(1, 1, 0, RELATIVE, WP, current, 1, 0, 0, 0, 0, lat, lon,
                                                         -depth)
        replies = rig.send(goto)
        assert replies[0].get_type() == "MISSION_ACK" and replies[0].type == mavlink2.MAV_MISSION_ACCEPTED
        assert rig.events_of("plan")[-1]["target_depth_m"] == depth
    far = mavlink2.MAVLink_mission_item_int_message(1, 1, 0, RELATIVE, WP, 2, 1, 0, 0, 0, 0, 0, 0, -6.0)
    assert rig.send(far)[0].type == mavlink2.MAV_MISSION_ERROR and rig.events_of("plan")[-1]["target_depth_m"] == 4.0
    assert rig.ap.mission_items() == []


def test_do_gripper_is_stored_and_its_release_is_an_event_as_the_next_waypoint_starts():
    gripper = mavlink2.MAV_CMD_DO_GRIPPER
    rig = Rig()
    bad = mavlink2.MAVLink_mission_item_int_message(1, 1, 2, RELATIVE, gripper, 0, 1, 1, 7, 0, 0, 0, 0, 0)
    rig.send(mavlink2.MAVLink_mission_count_message(1, 1, 3, 0))
    rig.send(item(0, WP, frame=mavlink2.MAV_FRAME_GLOBAL))
    rig.send(item(1, WP, -2.0, 1.0))
    assert [r.type for r in rig.send(bad) if r.get_type() == "MISSION_ACK"] == [mavlink2.MAV_MISSION_INVALID_PARAM2]
    release = mavlink2.MAVLink_mission_item_int_message(1, 1, 2, RELATIVE, gripper, 0, 1, 1,
                                                        mavlink2.GRIPPER_ACTION_RELEASE, 0, 0, 0, 0, 0)
    mission = [item(0, WP, frame=mavlink2.MAV_FRAME_GLOBAL), item(1, WP, -2.0, 1.0), release, item(3, WP, -2.0, 1.0)]
    replies = rig.send(mavlink2.MAVLink_mission_count_message(1, 1, len(mission), 0))
    while not [r for r in replies if r.get_type() == "MISSION_ACK"]:
        replies = rig.send(mission[[r for r in replies if r.get_type().startswith("MISSION_REQUEST")][0].seq])
    rig.arm()
    assert rig.ack(mavlink2.MAV_CMD_MISSION_START) == mavlink2.MAV_RESULT_ACCEPTED
    assert rig.run_until(lambda r: r.events_of("gripper"), timeout_s=30.0)
    reached = [m.seq for m in rig.received("MISSION_ITEM_REACHED")]
    assert reached == [1] and rig.events_of("gripper")[0]["action"] == "release"
    assert "Gripper load released" in rig.texts()
    assert rig.run_until(lambda r: len(r.received("MISSION_ITEM_REACHED")) >= 3, timeout_s=30.0)
    assert [m.seq for m in rig.received("MISSION_ITEM_REACHED")] == [1, 2, 3] and len(rig.events_of("gripper")) == 1
