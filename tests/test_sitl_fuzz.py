"""Hostile datagrams while a dive runs: the vehicle keeps flying, counts what it dropped, still answers."""

import random
import socket

from tests.sitl_process import Gcs, mavlink2 as M, running


def hostile_datagrams(rng: random.Random, n: int):
    """Random bytes, and valid frames of assorted messages truncated, bit-flipped or with a wrong length."""
    mav = M.MAVLink(None, srcSystem=200, srcComponent=1)
    templates = [
        M.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3),
        M.MAVLink_command_long_message(1, 1, M.MAV_CMD_DO_REPOSITION, 0, -1, 0, 0, 0, 0, 0, float("nan")),
        M.MAVLink_param_set_message(1, 1, b"SMC_LAMBDA", float("inf"), 9),
        M.MAVLink_set_position_target_global_int_message(0, 1, 1, 6, 0xFFFF, 0, 0, 1e30, 0, 0, 0, 0, 0, 0, 0, 0),
    ]
    for i in range(n):
        kind = i % 4
        if kind == 0:
            yield rng.randbytes(rng.randint(1, 300))
            continue
        frame = bytearray(rng.choice(templates).pack(mav))
        if kind == 1:
            yield bytes(frame[:rng.randint(1, len(frame) - 1)])
        elif kind == 2:
            pos = rng.randrange(len(frame))
            frame[pos] ^= 1 << rng.randrange(8)
            yield bytes(frame)
        else:
            frame[1] = rng.randrange(256)
            yield bytes(frame)


def test_fuzz_during_a_dive_is_dropped_and_the_vehicle_still_answers(uvsitl_fleet):
    with running(speedup=10, fleet=uvsitl_fleet) as sitl, Gcs(sitl) as gcs:
        gcs.patient()
        gcs.arm()
        gcs.set_mode(4)
        gcs.goto_depth(5.0)
        host, port = sitl.ready["mavlink"].removeprefix("udp:").rsplit(":", 1)
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as fuzz:
            for datagram in hostile_datagrams(random.Random(7), 4000):
                fuzz.sendto(datagram, (host, int(port)))
        ack = gcs.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION, timeout=3.0, attempts=5)
        assert ack.result == M.MAV_RESULT_ACCEPTED
        gcs.wait("GLOBAL_POSITION_INT", lambda m: abs(m.relative_alt + 5000) < 20, timeout=30)
        gcs.wait_text(lambda text: "bad frames dropped" in text)
    assert any("bad frames dropped" in line and "dropped 0" not in line for line in sitl.output)
