"""The UDP transport: peers as links with their own parsers, bad frames counted, streams to targets; garbage from
ever-new addresses takes no ground station's place, and a well-formed frame, even one refused for its signature,
still makes its sender a link (it gets the streams)."""

import random
import socket
import time

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from tests.support.loopback import free_port
from tests.support.reliability_rig import hostile_datagrams
from uvsitl.links import signing
from uvsitl.links.exposure import faces_other_hosts
from uvsitl.links.mavlink_udp import EndpointError, MavlinkUdp, parse_endpoint


def gcs(sysid=255):
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(2.0)
    return sock, mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=190)


def heartbeat(mav):
    msg = mavlink2.MAVLink_heartbeat_message(mavlink2.MAV_TYPE_GCS, mavlink2.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3)
    return msg.pack(mav)


def poll_until(transport, count, timeout=2.0):
    got = []
    deadline = time.monotonic() + timeout
    while len(got) < count and time.monotonic() < deadline:
        transport.wait(0.05)
        got += transport.poll()
    return got


def drain(t: MavlinkUdp, seconds: float = 0.3) -> list:
    """Everything the transport receives during the next seconds (wall s)."""
    got, deadline = [], time.monotonic() + seconds
    while time.monotonic() < deadline:
        t.wait(0.05)
        got += t.poll()
    return got


@pytest.fixture
def transport():
    t = MavlinkUdp(("127.0.0.1", 0), [], sysid=7, max_peers=3)
    yield t
    t.close()


def test_endpoints_are_checked():
    assert parse_endpoint("udp:127.0.0.1:14551") == ("127.0.0.1", 14551)
    for bad in ("tcp:127.0.0.1:1", "udp:localhost:1", "udp:127.0.0.1:99999", "udp:127.0.0.1", "127.0.0.1:5"):
        with pytest.raises(EndpointError):
            parse_endpoint(bad)


def test_loopback_is_told_apart_from_addresses_other_hosts_reach():
    assert not faces_other_hosts("127.0.0.1") and not faces_other_hosts("127.5.0.1")
    assert faces_other_hosts("0.0.0.0") and faces_other_hosts("192.168.2.2")


def test_a_taken_port_is_a_clear_error(transport):
    with pytest.raises(EndpointError, match="cannot listen"):
        MavlinkUdp(transport.address, [], sysid=1)


def test_each_peer_is_a_link_and_replies_go_to_that_peer(transport):
    (a, mav_a), (b, mav_b) = gcs(255), gcs(254)
    a.sendto(heartbeat(mav_a), transport.address)
    b.sendto(heartbeat(mav_b), transport.address)
    got = poll_until(transport, 2)
    assert sorted(r.msg.get_srcSystem() for r in got) == [254, 255]
    link_of = {r.msg.get_srcSystem(): r.link for r in got}
    assert link_of[254] != link_of[255]
    transport.send(mavlink2.MAVLink_statustext_message(6, b"to b"), link_of[254])
    transport.send(mavlink2.MAVLink_statustext_message(6, b"to all"), None)
    parser = mavlink2.MAVLink(None)
    texts_b = [parser.parse_char(b.recv(512)).text for _ in range(2)]
    assert texts_b == ["to b", "to all"]
    msg = parser.parse_char(a.recv(512))
    assert msg.text == "to all" and msg.get_srcSystem() == 7 and msg.get_srcComponent() == 1
    a.close(), b.close()


def test_garbage_and_truncated_frames_are_counted_and_do_not_spoil_the_next_frame(transport):
    sock, mav = gcs()
    frame = heartbeat(mav)
    sock.sendto(b"\x00\x01garbage", transport.address)
    sock.sendto(frame[:7], transport.address)          # truncated
    corrupt = bytearray(heartbeat(mav))
    corrupt[-1] ^= 0xFF                                 # bad checksum
    sock.sendto(bytes(corrupt), transport.address)
    sock.sendto(heartbeat(mav), transport.address)
    got = poll_until(transport, 1)
    time.sleep(0.05)
    got += transport.poll()
    assert [r.msg.get_type() for r in got] == ["HEARTBEAT"]
    assert transport.rx_bad >= 3
    assert bytes(got[0].raw)[0] == 0xFD
    sock.close()


def test_out_targets_get_broadcasts_and_a_station_on_a_target_keeps_its_link():
    listener, mav = gcs()
    t = MavlinkUdp(("127.0.0.1", 0), [listener.getsockname()], sysid=1)
    try:
        t.send(mavlink2.MAVLink_statustext_message(6, b"hello"), None)
        assert mavlink2.MAVLink(None).parse_char(listener.recv(512)).text == "hello"
        listener.sendto(heartbeat(mav), t.address)
        got = poll_until(t, 1)
        assert got[0].link == 0 and len(t.links) == 1
    finally:
        t.close(), listener.close()


def test_a_flood_of_peers_is_bounded_and_forgets_the_longest_silent(transport):
    socks = [gcs() for _ in range(5)]
    for i, (sock, mav) in enumerate(socks):
        sock.sendto(heartbeat(mav), transport.address)
        poll_until(transport, 1)
    assert len(transport.links) == 3
    kept = {lk.address for lk in transport.links.values()}
    assert kept == {s.getsockname() for s, _ in socks[2:]}
    for sock, _ in socks:
        sock.close()


def test_silent_peers_are_forgotten_but_out_targets_are_not():
    listener, mav = gcs()
    t = MavlinkUdp(("127.0.0.1", 0), [listener.getsockname()], sysid=1)
    peer, peer_mav = gcs()
    try:
        peer.sendto(heartbeat(peer_mav), t.address)
        assert poll_until(t, 1) and len(t.links) == 2
        assert t.forget_silent_peers(60.0) == []
        time.sleep(0.05)
        assert t.forget_silent_peers(0.01) == [peer.getsockname()]
        assert [lk.address for lk in t.links.values()] == [listener.getsockname()]
    finally:
        t.close(), listener.close(), peer.close()


def test_sequence_numbers_advance_per_frame(transport):
    frames = [transport.pack(mavlink2.MAVLink_statustext_message(6, b"x")) for _ in range(3)]
    assert [f[4] for f in frames] == [0, 1, 2]


def test_frames_sent_together_share_datagrams_that_pymavlink_reads_back_in_order(transport):
    from uvsitl.links.mavlink_udp import MAX_DATAGRAM_BYTES

    (a, mav_a), (b, mav_b) = gcs(255), gcs(254)
    for sock, mav in ((a, mav_a), (b, mav_b)):
        sock.sendto(heartbeat(mav), transport.address)
    assert len(poll_until(transport, 2)) == 2
    link_a = next(lk.link_id for lk in transport.links.values() if lk.address == a.getsockname())
    texts = [f"frame {i:02d} of a burst bigger than one datagram".encode() for i in range(60)]
    recorded = []
    transport.send_all([(mavlink2.MAVLink_statustext_message(6, t), None) for t in texts]
                       + [(mavlink2.MAVLink_statustext_message(6, b"only a"), link_a)], recorded.append)
    assert len(recorded) == len(texts) + 1  # the tlog sees every frame once
    for sock, expected in ((a, texts + [b"only a"]), (b, texts)):
        reader = mavlink2.MAVLink(None)
        datagrams, got = 0, []
        while len(got) < len(expected):
            data = sock.recv(65535)
            datagrams += 1
            assert len(data) <= MAX_DATAGRAM_BYTES
            got += [m.text.encode() for m in reader.parse_buffer(data) or []]
        assert got == expected
        assert 1 < datagrams < len(expected)  # batched, and split where a datagram would grow too large


@pytest.mark.skipif(not hasattr(socket, "MSG_ERRQUEUE"), reason="the kernel's refusals are read on Linux only")
def test_a_station_that_is_not_there_is_sent_nothing_but_a_probe_until_it_listens(monkeypatch):
    import uvsitl.links.mavlink_udp as udp
    monkeypatch.setattr(udp, "ABSENT_PROBE_S", 0.3)
    absent = ("127.0.0.1", free_port(socket.SOCK_DGRAM))  # a port nobody listens on
    t = MavlinkUdp(("127.0.0.1", 0), [absent], sysid=7)
    hb = mavlink2.MAVLink_heartbeat_message(mavlink2.MAV_TYPE_SUBMARINE, mavlink2.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                            0, 0, 0, 3)
    try:
        t.send(hb, None)  # the first goes out and is refused by the kernel
        for _ in range(50):
            t.send(hb, None)
        assert t.tx_datagrams == 1 and t.tx_withheld == 50 and t.os_errors == 0
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as station:
            station.bind(absent)
            station.settimeout(2.0)
            deadline = time.monotonic() + 2.0
            while t.tx_datagrams == 1 and time.monotonic() < deadline:
                t.send(hb, None)
                time.sleep(0.02)
            frame = mavlink2.MAVLink(None).parse_char(station.recv(2048))
            assert frame.get_type() == "HEARTBEAT"
            withheld = t.tx_withheld
            for _ in range(5):
                t.send(hb, None)
            assert t.tx_withheld == withheld  # listening again: every frame goes out
    finally:
        t.close()


def test_garbage_from_many_addresses_does_not_evict_a_ground_station():
    t = MavlinkUdp(("127.0.0.1", 0), [], sysid=1, max_peers=2)
    station, mav = gcs()
    strangers = [gcs()[0] for _ in range(20)]
    try:
        station.sendto(heartbeat(mav), t.address)
        assert [r.msg.get_type() for r in drain(t)] == ["HEARTBEAT"]
        # random bytes, truncated and bit-flipped frames (hostile_datagrams' kinds 0-2)
        garbage = [d for i, d in enumerate(hostile_datagrams(random.Random(5), 1400)) if i % 7 < 3]
        for i, datagram in enumerate(garbage):
            strangers[i % len(strangers)].sendto(datagram, t.address)
        drain(t)
        assert [lk.address for lk in t.links.values()] == [station.getsockname()]
        assert t.dropped["framing"] > 0
    finally:
        t.close(), station.close(), [s.close() for s in strangers]


def test_a_station_refused_for_its_signature_is_still_a_link():
    t = MavlinkUdp(("127.0.0.1", 0), [], sysid=1, signing=signing.signing_state(b"k" * 32))
    station, mav = gcs()
    try:
        station.sendto(heartbeat(mav), t.address)
        assert drain(t) == []
        assert t.dropped["unsigned"] == 1 and [lk.address for lk in t.links.values()] == [station.getsockname()]
    finally:
        t.close(), station.close()
