"""MissionStore over real pymavlink messages (packed and parsed) and MissionExecutor on a fake clock."""

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from firmware_sim.errors import UvsitlError
from firmware_sim.gcs.mission import MissionCommand, MissionItem, MissionStore

GCS = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)
OTHER_GCS = mavlink2.MAVLink(None, srcSystem=254, srcComponent=190)
VEHICLE = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
PARSER = mavlink2.MAVLink(None)

MAX_DEPTH_M = 100.0
HOME_LAT_E7, HOME_LON_E7 = 473977420, 85455940
HOME = MissionItem(mavlink2.MAV_CMD_NAV_WAYPOINT, mavlink2.MAV_FRAME_GLOBAL, x=HOME_LAT_E7, y=HOME_LON_E7)
REL = mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT
WP, LOITER, LAND, RTL = (mavlink2.MAV_CMD_NAV_WAYPOINT, mavlink2.MAV_CMD_NAV_LOITER_TIME,
                         mavlink2.MAV_CMD_NAV_LAND, mavlink2.MAV_CMD_NAV_RETURN_TO_LAUNCH)
NAV_DELAY, COND_DELAY = mavlink2.MAV_CMD_NAV_DELAY, mavlink2.MAV_CMD_CONDITION_DELAY


def waypoint(depth_m: float, hold_s: float = 0.0) -> MissionItem:
    return MissionItem(WP, REL, param1=hold_s, z=-depth_m)


THREE_DEPTHS = [HOME, waypoint(5.0, 2.0), waypoint(12.0, 3.0), waypoint(8.0, 1.0)]


def received(msg, sender=GCS):
    """The message as the vehicle parses it off the wire from ``sender``."""
    return PARSER.decode(bytearray(msg.pack(sender)))


def on_wire(replies):
    """The vehicle's replies as a ground station parses them (proves they pack)."""
    return [received(m, VEHICLE) for m in replies]


def item_msg(seq: int, item: MissionItem, current: int = 0, mission_type: int = 0):
    return mavlink2.MAVLink_mission_item_int_message(
        1, 1, seq, item.frame, item.command, current, 1, item.param1, item.param2, item.param3,
        item.param4, item.x, item.y, item.z, mission_type)


def send(store, msg, now_s=0.0, link=0, sender=GCS):
    replies = store.handle(received(msg, sender), link, now_s)
    return None if replies is None else on_wire(replies)


def upload(store, items, now_s=0.0):
    """Answer every MISSION_REQUEST like a GCS; return (requested seqs, the final replies)."""
    replies = send(store, mavlink2.MAVLink_mission_count_message(1, 1, len(items)), now_s)
    requested = []
    while replies and replies[-1].get_type() == "MISSION_REQUEST":
        seq = replies[-1].seq
        requested.append(seq)
        replies = send(store, item_msg(seq, items[seq]), now_s)
    return requested, replies


def download(store):
    (count,) = send(store, mavlink2.MAVLink_mission_request_list_message(1, 1))
    assert (count.get_type(), count.target_system, count.target_component) == ("MISSION_COUNT", 255, 190)
    msgs = [send(store, mavlink2.MAVLink_mission_request_int_message(1, 1, seq))[0]
            for seq in range(count.count)]
    assert all(m.get_type() == "MISSION_ITEM_INT" and m.seq == i for i, m in enumerate(msgs))
    return [MissionItem(m.command, m.frame, m.param1, m.param2, m.param3, m.param4, m.x, m.y, m.z)
            for m in msgs]


def kinds(replies):
    return [m.get_type() for m in replies]


def texts(replies):
    return [m.text for m in replies if m.get_type() == "STATUSTEXT"]


def ack_of(replies):
    (ack,) = [m for m in replies if m.get_type() == "MISSION_ACK"]
    return ack


@pytest.fixture
def store():
    return MissionStore(MAX_DEPTH_M, home_lat_e7=HOME_LAT_E7, home_lon_e7=HOME_LON_E7)


def test_upload_of_three_waypoints_is_requested_in_order_and_accepted(store):
    requested, replies = upload(store, THREE_DEPTHS)
    assert requested == list(range(len(THREE_DEPTHS)))
    assert texts(replies) == ["Flight plan received"]
    ack = ack_of(replies)
    assert (ack.type, ack.mission_type, ack.target_system, ack.target_component) == (
        mavlink2.MAV_MISSION_ACCEPTED, mavlink2.MAV_MISSION_TYPE_MISSION, 255, 190)
    assert store.items == THREE_DEPTHS
    assert (store.total, store.mission_state) == (3, mavlink2.MISSION_STATE_NOT_STARTED)


def test_upload_requests_are_mission_request_addressed_to_the_uploader(store):
    (request,) = send(store, mavlink2.MAVLink_mission_count_message(1, 1, 2))
    assert (request.get_type(), request.seq, request.target_system, request.target_component,
            request.mission_type) == ("MISSION_REQUEST", 0, 255, 190, mavlink2.MAV_MISSION_TYPE_MISSION)


def test_download_round_trip_equals_upload_and_seq_0_is_home(store):
    upload(store, [MissionItem(WP, mavlink2.MAV_FRAME_GLOBAL, x=1, y=2, z=488.0)] + THREE_DEPTHS[1:])
    assert download(store) == THREE_DEPTHS


def test_download_of_an_empty_mission_still_answers_home(store):
    assert download(store) == []
    (home,) = send(store, mavlink2.MAVLink_mission_request_int_message(1, 1, 0))
    assert (home.seq, home.command, home.x, home.y) == (0, WP, HOME_LAT_E7, HOME_LON_E7)


def test_request_beyond_the_end_tells_the_count_then_refuses(store):
    upload(store, THREE_DEPTHS)
    replies = send(store, mavlink2.MAVLink_mission_request_int_message(1, 1, len(THREE_DEPTHS)))
    assert kinds(replies) == ["MISSION_COUNT", "MISSION_ACK"]
    assert (replies[0].count, replies[1].type) == (len(THREE_DEPTHS), mavlink2.MAV_MISSION_INVALID_SEQUENCE)


def test_old_gcs_mission_request_gets_mission_item_in_degrees_and_one_warning(store):
    upload(store, THREE_DEPTHS[:1] + [MissionItem(WP, REL, x=473977420, y=85455940, z=-5.0)])
    first = send(store, mavlink2.MAVLink_mission_request_message(1, 1, 1))
    second = send(store, mavlink2.MAVLink_mission_request_message(1, 1, 1))
    assert kinds(first) == ["MISSION_ITEM", "STATUSTEXT"] and kinds(second) == ["MISSION_ITEM"]
    assert texts(first) == ["got MISSION_REQUEST; use MISSION_REQUEST_INT!"]
    assert first[0].x == pytest.approx(47.397742, abs=1e-5) and first[0].z == -5.0


def test_old_gcs_mission_item_upload_is_converted_from_degrees(store):
    send(store, mavlink2.MAVLink_mission_count_message(1, 1, 2))
    send(store, item_msg(0, HOME))
    replies = send(store, mavlink2.MAVLink_mission_item_message(1, 1, 1, REL, WP, 0, 1, 0, 0, 0, 0,
                                                                47.397742, 8.545594, -7.0))
    assert texts(replies) == ["got MISSION_ITEM; GCS should send MISSION_ITEM_INT", "Flight plan received"]
    assert store.items[1].z == -7.0 and store.items[1].x == pytest.approx(473977420, abs=64)


def test_partial_upload_is_re_requested_then_times_out_leaving_items_received_in_place(store):
    upload(store, THREE_DEPTHS)
    send(store, mavlink2.MAVLink_mission_count_message(1, 1, 3), now_s=10.0)
    send(store, item_msg(0, HOME), now_s=10.0)
    send(store, item_msg(1, waypoint(30.0)), now_s=10.0)
    assert store.tick(11.0) == []
    ((again, link),) = store.tick(11.1)
    assert (again.get_type(), again.seq, link) == ("MISSION_REQUEST", 2, 0)
    assert store.tick(12.1) == []
    assert [m.seq for m, _ in store.tick(12.2)] == [2]
    timeout = store.tick(18.1)
    assert [link for _, link in timeout] == [0, 0]
    replies = on_wire([m for m, _ in timeout])
    assert texts(replies) == ["Mission upload timeout"]
    assert ack_of(replies).type == mavlink2.MAV_MISSION_OPERATION_CANCELLED
    assert store.tick(30.0) == []
    assert ack_of(send(store, item_msg(2, waypoint(9.0)), now_s=30.0)).type == mavlink2.MAV_MISSION_ERROR
    assert store.items == [HOME, waypoint(30.0), THREE_DEPTHS[2]]


@pytest.mark.parametrize("bad, result", [
    (MissionItem(mavlink2.MAV_CMD_DO_SET_SERVO, param1=5, param2=1500), mavlink2.MAV_MISSION_UNSUPPORTED),
    (MissionItem(31000), mavlink2.MAV_MISSION_UNSUPPORTED),
    (MissionItem(WP, mavlink2.MAV_FRAME_LOCAL_NED, z=-5.0), mavlink2.MAV_MISSION_UNSUPPORTED_FRAME),
    (MissionItem(WP, mavlink2.MAV_FRAME_BODY_FRD, z=-5.0), mavlink2.MAV_MISSION_UNSUPPORTED_FRAME),
    (MissionItem(WP, REL, param1=math.nan, z=-5.0), mavlink2.MAV_MISSION_INVALID_PARAM1),
    (MissionItem(LOITER, REL, param3=math.inf, z=-5.0), mavlink2.MAV_MISSION_INVALID_PARAM3),
    (MissionItem(COND_DELAY, param4=math.nan), mavlink2.MAV_MISSION_INVALID_PARAM4),
    (MissionItem(WP, REL, z=math.inf), mavlink2.MAV_MISSION_INVALID_PARAM7),
    (MissionItem(WP, REL, z=math.nan), mavlink2.MAV_MISSION_INVALID_PARAM7),
    (MissionItem(WP, REL, x=910_000_000, z=-5.0), mavlink2.MAV_MISSION_INVALID_PARAM5_X),
    (MissionItem(WP, REL, z=-(MAX_DEPTH_M + 1.0)), mavlink2.MAV_MISSION_INVALID_PARAM7),
])
def test_bad_item_is_refused_with_ardupilots_result_and_ends_the_upload(store, bad, result):
    requested, replies = upload(store, [HOME, bad, waypoint(5.0)])
    assert requested == [0, 1]
    assert ack_of(replies).type == result
    assert store.tick(1.5) == []
    assert ack_of(send(store, item_msg(2, waypoint(5.0)))).type == mavlink2.MAV_MISSION_ERROR


def test_too_deep_item_says_why(store):
    _, replies = upload(store, [HOME, waypoint(MAX_DEPTH_M + 1.0)])
    assert any("deeper than" in text for text in texts(replies))


def test_item_out_of_sequence_is_refused_but_the_upload_goes_on(store):
    send(store, mavlink2.MAVLink_mission_count_message(1, 1, 2))
    assert ack_of(send(store, item_msg(1, waypoint(5.0)))).type == mavlink2.MAV_MISSION_INVALID_SEQUENCE
    assert kinds(send(store, item_msg(0, HOME))) == ["MISSION_REQUEST"]


def test_second_gcs_is_denied_while_the_first_uploads(store):
    send(store, mavlink2.MAVLink_mission_count_message(1, 1, 2))
    for msg in (mavlink2.MAVLink_mission_count_message(1, 1, 5), item_msg(0, HOME),
                mavlink2.MAVLink_mission_request_list_message(1, 1)):
        replies = send(store, msg, link=1, sender=OTHER_GCS)
        assert (ack_of(replies).type, ack_of(replies).target_system) == (mavlink2.MAV_MISSION_DENIED, 254)
    assert kinds(send(store, item_msg(0, HOME))) == ["MISSION_REQUEST"]


@pytest.mark.parametrize("mission_type", [mavlink2.MAV_MISSION_TYPE_FENCE, mavlink2.MAV_MISSION_TYPE_RALLY])
def test_fence_and_rally_are_unsupported_as_ardupilot_answers_them(store, mission_type):
    upload(store, THREE_DEPTHS)
    for msg in (mavlink2.MAVLink_mission_count_message(1, 1, 3, mission_type),
                mavlink2.MAVLink_mission_request_list_message(1, 1, mission_type),
                mavlink2.MAVLink_mission_clear_all_message(1, 1, mission_type),
                item_msg(0, HOME, mission_type=mission_type)):
        ack = ack_of(send(store, msg))
        assert (ack.type, ack.mission_type) == (mavlink2.MAV_MISSION_UNSUPPORTED, mission_type)
    assert send(store, mavlink2.MAVLink_mission_request_int_message(1, 1, 0, mission_type)) == []
    assert store.items == THREE_DEPTHS


def test_clear_all_empties_the_mission(store):
    upload(store, THREE_DEPTHS)
    replies = send(store, mavlink2.MAVLink_mission_clear_all_message(1, 1))
    assert ack_of(replies).type == mavlink2.MAV_MISSION_ACCEPTED
    assert texts(replies) == []           # ArduSub says nothing on a clear (no "Flight plan received")
    assert store.items == [] and download(store) == []
    assert store.mission_state == mavlink2.MISSION_STATE_NO_MISSION
    all_types = mavlink2.MAVLink_mission_clear_all_message(1, 1, mavlink2.MAV_MISSION_TYPE_ALL)
    assert ack_of(send(store, all_types)).type == mavlink2.MAV_MISSION_UNSUPPORTED


def test_clear_all_is_refused_while_the_mission_runs(store):
    upload(store, THREE_DEPTHS)
    store.executor.start(0.0)
    replies = send(store, mavlink2.MAVLink_mission_clear_all_message(1, 1))
    assert ack_of(replies).type == mavlink2.MAV_MISSION_ERROR
    assert store.items == THREE_DEPTHS


def test_messages_that_are_not_mission_uploads_return_none(store):
    assert send(store, mavlink2.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3)) is None
    assert send(store, item_msg(0, waypoint(4.0), current=2)) is None


def test_persisted_mission_loads_back_and_bad_data_changes_nothing(store):
    upload(store, THREE_DEPTHS)
    restarted = MissionStore(MAX_DEPTH_M, home_lat_e7=HOME_LAT_E7, home_lon_e7=HOME_LON_E7)
    restarted.load_items(store.to_dicts())
    assert restarted.items == THREE_DEPTHS
    for bad in ([{"command": 16, "colour": 3}], [{"command": 16}, {"command": 16, "param1": math.nan}],
                [{"command": 16, "x": 1.5}], [{"command": 16}, {"command": 93, "param1": 1e300}]):
        with pytest.raises(UvsitlError):
            restarted.load_items(bad)
        assert restarted.items == THREE_DEPTHS


class FakeVehicle:
    """Each goal's planned trajectory takes 0.5 s per metre; the executor is ticked at 10 Hz."""

    def __init__(self):
        self.depth_m, self.goal_m, self.arrive_s = 0.0, 0.0, 0.0

    def follow(self, command: MissionCommand, now_s: float) -> None:
        if command.kind in ("goto", "hold", "surface"):
            self.arrive_s = now_s + abs(command.depth_m - self.depth_m) * 0.5
            self.goal_m = command.depth_m

    def at(self, now_s: float) -> tuple[float, bool]:
        if now_s >= self.arrive_s:
            self.depth_m = self.goal_m
        return self.depth_m, now_s >= self.arrive_s


def run(store, until_s: float, jumps=None):
    """Run AUTO on a fake clock; return (commands with times, reached seqs with times, texts)."""
    vehicle, commands, reached, said = FakeVehicle(), [], [], []
    store.executor.start(0.0)
    for tick in range(round(until_s * 10)):
        now_s = tick / 10.0
        if jumps and tick in jumps:
            said += texts(send(store, mavlink2.MAVLink_mission_set_current_message(1, 1, jumps[tick]), now_s))
        depth_m, arrived = vehicle.at(now_s)
        command = store.executor.update(now_s, depth_m, arrived)
        if command is not None:
            commands.append((now_s, command))
            vehicle.follow(command, now_s)
        for msg in on_wire(store.executor.drain_messages()):
            if msg.get_type() == "MISSION_ITEM_REACHED":
                reached.append((now_s, msg.seq))
            else:
                said.append(msg.text)
        if command is not None and command.kind == "done":
            break
    return commands, reached, said


def test_three_depth_mission_runs_with_holds_counted_from_arrival(store):
    upload(store, THREE_DEPTHS)
    commands, reached, said = run(store, 60.0)
    goals = [c for _, c in commands]
    assert goals == [MissionCommand("goto", -i.z, i.param1) for i in THREE_DEPTHS[1:]] + [
        MissionCommand("done", 0.0, 0.0)]
    assert [seq for _, seq in reached] == [1, 2, 3]
    assert said == [f"Reached command #{seq}" for seq in (1, 2, 3)]
    previous_depth = 0.0
    for (t_goal, goal), (t_reached, _) in zip(commands, reached):
        arrival_s = t_goal + abs(goal.depth_m - previous_depth) * 0.5
        assert arrival_s + goal.hold_s <= t_reached <= arrival_s + goal.hold_s + 0.1 + 1e-9
        previous_depth = goal.depth_m
    assert store.executor.state == "complete" and store.mission_state == mavlink2.MISSION_STATE_COMPLETE


def test_mission_set_current_jumps_while_running_and_echoes_the_seq(store):
    upload(store, THREE_DEPTHS)
    store.executor.start(0.0)
    assert store.executor.update(0.0, 0.0, False) == MissionCommand("goto", 5.0, 2.0)
    (current,) = send(store, mavlink2.MAVLink_mission_set_current_message(1, 1, 3), 0.5)
    assert (current.get_type(), current.seq, current.total, current.mission_state) == (
        "MISSION_CURRENT", 3, 3, mavlink2.MISSION_STATE_ACTIVE)
    assert store.executor.update(0.6, 1.0, False) == MissionCommand("goto", 8.0, 1.0)
    assert store.current_seq == 3 and store.executor.drain_messages() == []
    assert send(store, mavlink2.MAVLink_mission_set_current_message(1, 1, 9), 0.7) == []


def test_above_surface_waypoint_is_accepted_then_skipped_at_run_time(store):
    _, replies = upload(store, [HOME, MissionItem(WP, REL, z=5.0),
                                MissionItem(WP, mavlink2.MAV_FRAME_GLOBAL, z=-3.0), waypoint(4.0)])
    assert ack_of(replies).type == mavlink2.MAV_MISSION_ACCEPTED
    commands, reached, said = run(store, 30.0)
    assert said[:2] == ["BAD NAV ALT 500.00", "BAD NAV AltFrame 0"]
    assert commands[0][1] == MissionCommand("goto", 4.0, 0.0) and [s for _, s in reached] == [3]


def test_delays_surface_and_current_depth_items(store):
    upload(store, [HOME, waypoint(6.0), MissionItem(NAV_DELAY, param1=4.0, param2=-1, param3=-1, param4=-1),
                   MissionItem(COND_DELAY, param1=1.0), waypoint(10.0),
                   MissionItem(LOITER, REL, param1=1.0, z=0.0), MissionItem(LAND, REL), MissionItem(RTL)])
    commands, reached, said = run(store, 80.0)
    goals = [c for _, c in commands]
    assert goals == [MissionCommand("goto", 6.0, 0.0), MissionCommand("hold", 6.0, 4.0),
                     MissionCommand("goto", 10.0, 0.0), MissionCommand("goto", 10.0, 1.0),
                     MissionCommand("surface", 0.0, 0.0), MissionCommand("surface", 0.0, 0.0),
                     MissionCommand("done", 0.0, 0.0)]
    assert "Delaying 4 sec" in said
    order = [seq for _, seq in reached]
    assert order == [1, 2, 3, 4, 5, 6, 7]
    times = dict((seq, t) for t, seq in reached)
    t_delay = next(t for t, c in commands if c.kind == "hold")
    assert times[2] - t_delay > 4.0
    t_second_goal = commands[2][0]
    assert 1.0 < times[3] - t_second_goal and times[3] < times[4]


def test_leaving_auto_then_resuming_restarts_the_current_item(store):
    upload(store, THREE_DEPTHS)
    executor = store.executor
    executor.start(0.0)
    executor.update(0.0, 0.0, False)
    executor.update(3.0, 5.0, True)
    executor.update(4.0, 5.0, True)
    assert [m.seq for m in executor.drain_messages() if m.get_type() == "MISSION_ITEM_REACHED"] == []
    executor.stop()
    assert store.mission_state == mavlink2.MISSION_STATE_NOT_STARTED
    executor.resume(10.0)
    assert executor.update(10.0, 5.0, False) == MissionCommand("goto", 5.0, 2.0)


PARAM = st.floats(-1e4, 1e4, width=32)
ITEMS = st.builds(
    MissionItem,
    command=st.sampled_from([WP, LOITER, LAND, RTL, NAV_DELAY, COND_DELAY]),
    frame=st.sampled_from([mavlink2.MAV_FRAME_GLOBAL, mavlink2.MAV_FRAME_MISSION, REL]),
    param1=PARAM, param2=PARAM, param3=PARAM, param4=PARAM,
    x=st.integers(-900_000_000, 900_000_000), y=st.integers(-1_800_000_000, 1_800_000_000),
    z=st.floats(-MAX_DEPTH_M, 50.0, width=32))


@settings(max_examples=60, deadline=None)
@given(st.lists(ITEMS, max_size=12))
def test_random_missions_round_trip_through_upload_download_and_persistence(items):
    store = MissionStore(MAX_DEPTH_M, home_lat_e7=HOME_LAT_E7, home_lon_e7=HOME_LON_E7)
    _, replies = upload(store, [HOME] + items)
    assert ack_of(replies).type == mavlink2.MAV_MISSION_ACCEPTED
    downloaded = download(store)
    assert downloaded == store.items and len(downloaded) == len(items) + 1
    upload(store, downloaded)
    assert download(store) == downloaded
    restarted = MissionStore(MAX_DEPTH_M, home_lat_e7=HOME_LAT_E7, home_lon_e7=HOME_LON_E7)
    restarted.load_items(store.to_dicts())
    assert restarted.items == downloaded


@pytest.mark.parametrize("frame, stored", [
    (mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT, REL), (mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, REL),
    (mavlink2.MAV_FRAME_GLOBAL, mavlink2.MAV_FRAME_GLOBAL), (mavlink2.MAV_FRAME_GLOBAL_INT, mavlink2.MAV_FRAME_GLOBAL),
    (mavlink2.MAV_FRAME_GLOBAL_TERRAIN_ALT, mavlink2.MAV_FRAME_GLOBAL_TERRAIN_ALT),
    (mavlink2.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT, mavlink2.MAV_FRAME_GLOBAL_TERRAIN_ALT)])
def test_every_global_frame_is_taken_and_downloaded_as_ardusub_stores_it(frame, stored):
    """AP_Mission keeps a Location absolute, above home or above terrain, and sends 0, 3 or 10 back: MAVSDK's
    Mission plugin uploads in the _INT frames; seq 0 comes back as home (its lat/lon and altitude, frame 0)."""
    store = MissionStore(MAX_DEPTH_M, home_lat_e7=HOME_LAT_E7, home_lon_e7=HOME_LON_E7, home_alt_m=12.5)
    items = [MissionItem(WP, frame), MissionItem(WP, frame, x=HOME_LAT_E7 + 100, y=HOME_LON_E7, z=-2.0),
             MissionItem(WP, frame, x=HOME_LAT_E7 + 200, y=HOME_LON_E7, z=-4.0)]
    requested, replies = upload(store, items)
    assert requested == [0, 1, 2] and ack_of(replies).type == mavlink2.MAV_MISSION_ACCEPTED
    assert texts(replies) == ["Flight plan received"]
    assert download(store) == [MissionItem(WP, mavlink2.MAV_FRAME_GLOBAL, x=HOME_LAT_E7, y=HOME_LON_E7, z=12.5),
                               MissionItem(WP, stored, x=HOME_LAT_E7 + 100, y=HOME_LON_E7, z=-2.0),
                               MissionItem(WP, stored, x=HOME_LAT_E7 + 200, y=HOME_LON_E7, z=-4.0)]


def test_only_waypoints_relative_to_home_are_flown_as_sub_start_command_does(store):
    """ArduSub flies AltFrame::ABOVE_HOME only (home is the surface): an absolute or terrain waypoint is skipped
    with "BAD NAV AltFrame N", Location::AltFrame's number (0 absolute, 3 above terrain)."""
    upload(store, [HOME, MissionItem(WP, mavlink2.MAV_FRAME_GLOBAL_INT, z=-3.0),
                   MissionItem(WP, mavlink2.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT, z=-3.0), waypoint(2.0)])
    store.executor.start(0.0)
    command = store.executor.update(0.0, 0.0, arrived=False)
    assert command == MissionCommand("goto", 2.0, 0.0)
    assert texts(store.executor.drain_messages()) == ["BAD NAV AltFrame 0", "BAD NAV AltFrame 3"]
