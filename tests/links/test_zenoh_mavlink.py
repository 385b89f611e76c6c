"""MAVLink over Zenoh on a real `uvsitl run --zenoh-mavlink`: BlueOS mavlink-server's layout both ways, as one
more ground-station link with UDP's parsing, signing and drop counters."""

from __future__ import annotations

import hashlib
import json
import os
import queue

import pytest
import zenoh
from pymavlink.dialects.v20 import ardupilotmega as M

from gcs_tools.cli import main as uvgcs_main
from gcs_tools.client import mavlink_json
from gcs_tools.client.vehicle import Vehicle
from gcs_tools.client.zenoh_keys import MavlinkKeys
from gcs_tools.client.zenoh_link import open_zenoh_link
from gcs_tools.simulator.launcher import SitlProcess
from tests.support.waiting import WAIT_S, wait_until
from tests.support.zenoh_peers import free_endpoint, peer_session, subscribe
from uvsitl.cli import main as uvsitl_main
from uvsitl.links.exposure import exposure_warnings

NAMESPACE = "fleet/v1"
KEYS = MavlinkKeys(NAMESPACE)
PASSPHRASE = "zenoh-link-test-passphrase"
# COMMAND_LONG as mavlink2rest writes it (its README's arm example), asking for AUTOPILOT_VERSION
REQUEST = {"header": {"system_id": 255, "component_id": 240, "sequence": 0},
           "message": {"type": "COMMAND_LONG", "param1": 148.0, "param2": 0.0, "param3": 0.0, "param4": 0.0,
                       "param5": 0.0, "param6": 0.0, "param7": 0.0,
                       "command": {"type": "MAV_CMD_REQUEST_MESSAGE"},
                       "target_system": 1, "target_component": 1, "confirmation": 0}}


def zenoh_vehicle(*args: str, speedup: float = 20.0) -> SitlProcess:
    return SitlProcess(args=["--zenoh-listen", free_endpoint(), "--zenoh-mavlink",
                             "--zenoh-mavlink-prefix", NAMESPACE, *args], speedup=speedup, zenoh=True)


@pytest.fixture(scope="module")
def sitl_process() -> SitlProcess:
    """The shared `sitl`: a vehicle with MAVLink over Zenoh."""
    return zenoh_vehicle()


def test_every_message_round_trips_through_the_mavlink2rest_form():
    msgs = [M.MAVLink_heartbeat_message(M.MAV_TYPE_SUBMARINE, M.MAV_AUTOPILOT_ARDUPILOTMEGA, 0x81, 4, 4, 3),
            M.MAVLink_command_long_message(1, 1, 400, 0, 1, 21196, 0, 0, 0, 0, float("nan")),
            M.MAVLink_param_value_message(b"PILOT_SPEED_UP", 1.5, 9, 300, 12),
            M.MAVLink_statustext_message(6, b"hello", 0, 0),
            M.MAVLink_file_transfer_protocol_message(0, 1, 1, list(range(251))),
            M.MAVLink_command_ack_message(400, 0, 0, 0, 255, 190)]
    for msg in msgs:
        doc = mavlink_json.encode(msg, 1, 1, 7)
        back = M.MAVLink(None).parse_buffer(mavlink_json.frame(doc))[0]
        assert (back.get_type(), back.get_srcSystem(), back.get_srcComponent(), back.get_seq()) == \
            (msg.get_type(), 1, 1, 7)
        assert mavlink_json.encode(back, 1, 1, 7) == doc
    heartbeat = json.loads(mavlink_json.encode(msgs[0], 1, 1, 0))["message"]
    assert heartbeat["mavtype"] == {"type": "MAV_TYPE_SUBMARINE"} and heartbeat["base_mode"] == {"bits": 0x81}
    command = M.MAVLink(None).parse_buffer(mavlink_json.frame(json.dumps(REQUEST).encode()))[0]
    assert (command.command, command.param1, command.get_srcSystem()) == (M.MAV_CMD_REQUEST_MESSAGE, 148.0, 255)


def test_the_vehicle_publishes_raw_and_json_and_answers_a_json_command_on_mavlink_out(sitl, ground):
    assert sitl.ready["zenoh_mavlink"] == f"zenoh:{sitl.ready['zenoh']}?prefix={NAMESPACE}"
    out = subscribe(ground, KEYS.json_out)
    acks = subscribe(ground, KEYS.message(1, 1, "COMMAND_ACK"))
    vehicle_type = subscribe(ground, KEYS.message(1, 1, "HEARTBEAT") + "/mavtype")
    raw: queue.Queue = queue.Queue()
    ground.declare_subscriber(KEYS.raw_out, lambda s: raw.put(s.payload.to_bytes()))
    out.wait_for(lambda s: any(json.loads(p)["message"]["type"] == "HEARTBEAT" for _, _, p, _ in s))
    frame = raw.get(timeout=WAIT_S)
    assert frame[0] == M.PROTOCOL_MARKER_V2 and M.MAVLink(None).parse_buffer(frame)
    ground.put(KEYS.json_in, json.dumps(REQUEST), encoding=zenoh.Encoding.APPLICATION_JSON)

    def acked(samples) -> bool:
        return any(m["type"] == "COMMAND_ACK" and m["command"] == {"type": "MAV_CMD_REQUEST_MESSAGE"}
                   and m["result"] == {"type": "MAV_RESULT_ACCEPTED"} and m["target_system"] == 255
                   for m in (json.loads(p)["message"] for _, _, p, _ in samples))

    out.wait_for(acked)
    out.wait_for(lambda s: any(json.loads(p)["message"]["type"] == "AUTOPILOT_VERSION" for _, _, p, _ in s))
    assert acked(acks.wait_for(acked))
    assert json.loads(vehicle_type.wait_for(bool)[0][2]) == {"type": "MAV_TYPE_SUBMARINE"}


@pytest.mark.sitl  # a zenoh_vehicle of its own, whose exit figures count what its publisher dropped
def test_a_ground_station_flies_over_the_raw_link_and_no_frame_is_dropped():
    """A raw station is answered in raw frames alone, so the publisher keeps up at speedup 20 (answered in every
    form, each field on its key, it fell behind and its full queue dropped the station's acks)."""
    proc = zenoh_vehicle().start()
    try:
        with Vehicle(proc.ready["zenoh_mavlink"], heartbeat_timeout_s=WAIT_S) as vehicle:
            vehicle.set_mode("GUIDED")
            vehicle.arm()
            assert vehicle.armed and vehicle.mode == "GUIDED"
            vehicle.disarm()
            assert not vehicle.armed
    finally:
        assert proc.stop() == 0
    zenoh_frames = proc.figures["frames"]["zenoh"]
    assert zenoh_frames["publisher_dropped"] == 0 and zenoh_frames["received"] > 0, zenoh_frames


@pytest.mark.sitl  # a zenoh_vehicle of its own
def test_hostile_payloads_on_both_inputs_are_counted_and_change_nothing(tmp_path):
    good = mavlink_json.encode(M.MAVLink_command_long_message(1, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1,
                                                              21196, 0, 0, 0, 0, 0), 255, 190, 0)
    hostile_json = [b"", b"{", b"[" * 50_000, b"\xff\xfe\x00", json.dumps({"header": {}, "message": {}}).encode(),
                    good.replace(b'"target_system":1', b'"target_system":300'),
                    good.replace(b'{"type":"MAV_CMD_COMPONENT_ARM_DISARM"}', b'{"type":"MAV_CMD_NOPE"}'),
                    good.replace(b'"param1":1.0', b'"param1":"arm"')]
    frame = M.MAVLink_command_long_message(1, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 21196, 0, 0, 0, 0, 0).pack(
        M.MAVLink(None, 255, 190))
    corrupted = bytearray(frame)
    corrupted[-1] ^= 0xFF
    hostile_raw = [b"", os.urandom(300), bytes(corrupted), frame[:-4], b"\xfd" * 1000]
    proc = zenoh_vehicle(speedup=5.0).start()
    try:
        with peer_session(connect=[proc.ready["zenoh"]]) as session:
            for key, payloads in ((KEYS.json_in, hostile_json), (KEYS.raw_in, hostile_raw)):
                publisher = session.declare_publisher(key, congestion_control=zenoh.CongestionControl.BLOCK)
                assert wait_until(lambda: publisher.matching_status.matching)
                for payload in payloads * 3:
                    publisher.put(payload)
            with Vehicle(proc.ready["zenoh_mavlink"], heartbeat_timeout_s=WAIT_S) as vehicle:
                assert not vehicle.armed and vehicle.mode == "MANUAL"
    finally:
        assert proc.stop() == 0
    drops = proc.figures["frames"]["dropped_by_reason"]
    assert drops["json"] == 3 * len(hostile_json)
    assert drops["crc"] >= 3 and drops["framing"] >= 3 and drops["truncated"] >= 3, drops
    assert proc.figures["frames"]["zenoh"]["received"] > 0  # the ground station's frames, none of the hostile ones


@pytest.mark.sitl  # a zenoh_vehicle of its own
def test_a_signed_vehicle_refuses_unsigned_zenoh_frames_and_serves_signed_ones(tmp_path):
    key_file = tmp_path / "signing.key"
    key_file.write_text(PASSPHRASE + "\n")
    key_file.chmod(0o600)
    proc = zenoh_vehicle("--signing-key-file", str(key_file), speedup=5.0).start()
    try:
        with peer_session(connect=[proc.ready["zenoh"]]) as session:
            acks = subscribe(session, KEYS.message(1, 1, "COMMAND_ACK"))
            unsigned = open_zenoh_link(proc.ready["zenoh_mavlink"], 255, 190)
            try:
                unsigned.mav.command_long_send(1, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 21196, 0, 0, 0, 0, 0)
                session.put(KEYS.json_in, json.dumps(REQUEST))
            finally:
                unsigned.close()
            signed = open_zenoh_link(proc.ready["zenoh_mavlink"], 250, 190)
            try:
                signed.setup_signing(hashlib.sha256(PASSPHRASE.encode()).digest(), sign_outgoing=True)
                signed.mav.command_long_send(1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0, 148, 0, 0, 0, 0, 0, 0)
                acks.wait_for(lambda s: any(json.loads(p)["message"]["target_system"] == 250 for _, _, p, _ in s))
            finally:
                signed.close()
            assert all(json.loads(p)["message"]["target_system"] == 250 for _, _, p, _ in acks.samples)
    finally:
        assert proc.stop() == 0
    assert proc.figures["frames"]["dropped_by_reason"]["unsigned"] >= 2


@pytest.mark.parametrize("main, argv, message", [
    (uvsitl_main, ["run", "--no-zenoh", "--zenoh-mavlink"], "--zenoh-mavlink needs the Zenoh session"),
    (uvsitl_main, ["run", "--zenoh-mavlink", "--zenoh-mavlink-prefix", "a/*"], "wildcards"),
    (uvsitl_main, ["fleet", "--count", "0"], "--count 0"),
    (uvsitl_main, ["fleet", "--count", "2", "--zenoh-listen", "tcp/127.0.0.1:0"], "router's port"),
    (uvgcs_main, ["dive", "6", "--connect", "zenoh:tcp/127.0.0.1:7447?prefix=a/**"], "wildcards"),
    (uvgcs_main, ["dive", "6", "--connect", "zenoh:localhost"], "zenoh endpoint"),
    (uvgcs_main, ["bridge", "--zenoh", "tcp/127.0.0.1:7447?ns=x"], "unknown option 'ns'"),
    (uvgcs_main, ["bridge", "--zenoh", "tcp/127.0.0.1:7447", "--udp", "qgc:14550"], "--udp"),
])
def test_bad_options_are_one_line_errors(main, argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1, err


def test_zenoh_mavlink_endpoints_facing_other_hosts_are_warned_about():
    listening = exposure_warnings("Zenoh MAVLink", ["tcp/0.0.0.0:7447", "tcp/127.0.0.1:7447"])
    assert len(listening) == 1 and "can command this vehicle" in listening[0] and "mavlink/in" in listening[0]
    router = exposure_warnings("Zenoh MAVLink", ["tcp/192.168.2.1:7447"], signed=True, verb="connects to")
    assert router[0].startswith("Zenoh MAVLink connects to tcp/192.168.2.1:7447") and "signing key" in router[0]
