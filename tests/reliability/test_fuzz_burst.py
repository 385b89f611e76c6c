"""A burst of hostile datagrams, sent as fast as one socket can, while a dive runs: the vehicle keeps flying,
counts what it dropped, still answers."""

import random
import socket

from tests.support.ground_station import Gcs, mavlink2 as M
from tests.support.reliability_rig import hostile_datagrams, udp_address


def test_fuzz_during_a_dive_is_dropped_and_the_vehicle_still_answers(running):
    with running(speedup=10) as sitl, Gcs(sitl) as gcs:
        gcs.dive(5.0)
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as fuzz:
            for datagram in hostile_datagrams(random.Random(7), 4000, gcs.target):
                fuzz.sendto(datagram, udp_address(sitl.ready["mavlink"]))
        ack = gcs.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION, timeout=3.0, attempts=5)
        assert ack.result == M.MAV_RESULT_ACCEPTED
        gcs.wait("GLOBAL_POSITION_INT", lambda m: abs(m.relative_alt + 5000) < 20, timeout=30)
        gcs.wait_text(lambda text: "bad frames dropped" in text)
    assert any("bad frames dropped" in line and "dropped 0" not in line for line in sitl.output)
