"""Bad input at the transport: garbage from ever-new addresses takes no ground station's place, and a
well-formed frame, even one refused for its signature, still makes its sender a link (it gets the streams)."""

import random
import socket
import time

from tests.support.ground_station import mavlink2 as M
from tests.support.reliability_rig import hostile_datagrams
from uvsitl.links import signing
from uvsitl.links.mavlink_udp import MavlinkUdp


def station():
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    return sock, M.MAVLink(None, srcSystem=255, srcComponent=190)


def heartbeat(mav) -> bytes:
    return M.MAVLink_heartbeat_message(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 4, 3).pack(mav)


def drain(t: MavlinkUdp, seconds: float = 0.3) -> list:
    got, deadline = [], time.monotonic() + seconds
    while time.monotonic() < deadline:
        t.wait(0.05)
        got += t.poll()
    return got


def test_garbage_from_many_addresses_does_not_evict_a_ground_station():
    t = MavlinkUdp(("127.0.0.1", 0), [], sysid=1, max_peers=2)
    gcs, mav = station()
    strangers = [station()[0] for _ in range(20)]
    try:
        gcs.sendto(heartbeat(mav), t.address)
        assert [r.msg.get_type() for r in drain(t)] == ["HEARTBEAT"]
        # random bytes, truncated and bit-flipped frames (hostile_datagrams' kinds 0-2)
        garbage = [d for i, d in enumerate(hostile_datagrams(random.Random(5), 1400)) if i % 7 < 3]
        for i, datagram in enumerate(garbage):
            strangers[i % len(strangers)].sendto(datagram, t.address)
        drain(t)
        assert [lk.address for lk in t.links.values()] == [gcs.getsockname()]
        assert t.dropped["framing"] > 0
    finally:
        t.close(), gcs.close(), [s.close() for s in strangers]


def test_a_station_refused_for_its_signature_is_still_a_link():
    t = MavlinkUdp(("127.0.0.1", 0), [], sysid=1, signing=signing.signing_state(b"k" * 32))
    gcs, mav = station()
    try:
        gcs.sendto(heartbeat(mav), t.address)
        assert drain(t) == []
        assert t.dropped["unsigned"] == 1 and [lk.address for lk in t.links.values()] == [gcs.getsockname()]
    finally:
        t.close(), gcs.close()
