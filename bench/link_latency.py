"""Link latency on loopback at --speedup 1: COMMAND_LONG -> COMMAND_ACK, a depth goal -> the first changed
POSITION_TARGET_GLOBAL_INT, and the delivered rate of a 50 Hz stream.

The POSITION_TARGET_GLOBAL_INT stream is first set to 50 Hz (its default is 2 Hz, which alone would
add up to 500 ms), so the figure is the vehicle's reaction plus at most one 20 ms stream period. Baseline,
measured in the same run: a raw UDP echo between two sockets of one Python process on 127.0.0.1.
"""

from __future__ import annotations

import socket
import threading
import time

import numpy as np

from bench.common import Figure, Result
from bench.sitl_support import Station, mavlink2, sitl

ACKS = 300
GOALS = 30
STREAM_HZ = 50.0
STREAM_S = 10.0
TARGET_ACK_P99_MS = 5.0
TARGET_RATE_ERROR = 0.02


def udp_echo_rtt_ms(samples: int) -> np.ndarray:
    """Round trips (ms) of a 40-byte datagram to an echo thread and back, on 127.0.0.1."""
    echo = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    echo.bind(("127.0.0.1", 0))
    client = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    client.bind(("127.0.0.1", 0))
    client.settimeout(2.0)

    def serve() -> None:
        for _ in range(samples):
            data, peer = echo.recvfrom(256)
            echo.sendto(data, peer)

    server = threading.Thread(target=serve, daemon=True)
    server.start()
    rtt = []
    for _ in range(samples):
        sent = time.monotonic()
        client.sendto(b"x" * 40, echo.getsockname())
        client.recvfrom(256)
        rtt.append(time.monotonic() - sent)
        time.sleep(0.002)
    server.join(2.0)
    echo.close()
    client.close()
    return np.asarray(rtt) * 1e3


def _pcts(ms: np.ndarray) -> dict[str, float]:
    return {"p50_ms": float(np.percentile(ms, 50)), "p99_ms": float(np.percentile(ms, 99)), "max_ms": float(ms.max())}


def run() -> Result:
    began = time.perf_counter()
    baseline = _pcts(udp_echo_rtt_ms(ACKS))
    proc = sitl("1")
    with proc:
        station = Station(proc.mavlink_url)
        try:
            station.arm_guided()
            acks = []
            for _ in range(ACKS):  # a harmless command that every vehicle acks: the 50 Hz ATTITUDE stream
                latency, _ = station.command(mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL,
                                             mavlink2.MAVLINK_MSG_ID_ATTITUDE, 1e6 / STREAM_HZ)
                acks.append(latency)
                time.sleep(0.01)
            station.command(mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL, mavlink2.MAVLINK_MSG_ID_POSITION_TARGET_GLOBAL_INT,
                            1e6 / STREAM_HZ)
            goals = []
            for i in range(GOALS):
                depth = 1.0 + 0.5 * (i % 2)
                station.drain()
                held = station.wait("POSITION_TARGET_GLOBAL_INT")[1].alt
                sent = station.dive_to(depth)
                at, _ = station.wait("POSITION_TARGET_GLOBAL_INT", lambda m, h=held: m.alt != h)
                goals.append(at - sent)
                time.sleep(0.2)
            station.drain()
            first, _ = station.wait("ATTITUDE")
            count, last = 0, first
            while last - first < STREAM_S:
                last, _ = station.wait("ATTITUDE")
                count += 1
            rate = count / (last - first)
        finally:
            station.close()
    ack, goal = _pcts(np.asarray(acks) * 1e3), _pcts(np.asarray(goals) * 1e3)
    rate_error = abs(rate - STREAM_HZ) / STREAM_HZ
    details = {"command_ack": ack, "goal_to_position_target": goal, "attitude_rate_hz": rate,
               "udp_echo_baseline": baseline, "acks": ACKS, "goals": GOALS}
    ref = f"raw UDP echo on 127.0.0.1: p50 {baseline['p50_ms']:.3f} ms, p99 {baseline['p99_ms']:.3f} ms"
    figures = [
        Figure("COMMAND_LONG -> COMMAND_ACK p50", ack["p50_ms"], "ms", ref, "report", None),
        Figure("COMMAND_LONG -> COMMAND_ACK p99", ack["p99_ms"], "ms", ref, f"< {TARGET_ACK_P99_MS:g} ms",
               ack["p99_ms"] < TARGET_ACK_P99_MS),
        Figure("ack p50 / raw UDP echo p50", ack["p50_ms"] / baseline["p50_ms"], "x", ref, "report", None),
        Figure("depth goal -> changed POSITION_TARGET p50", goal["p50_ms"], "ms", ref, "report", None),
        Figure("depth goal -> changed POSITION_TARGET p99", goal["p99_ms"], "ms", ref, "report", None),
        Figure("delivered rate of a 50 Hz stream", rate, "Hz", "50 Hz requested", f"within {TARGET_RATE_ERROR:.0%}",
               rate_error <= TARGET_RATE_ERROR),
    ]
    return Result("link_latency", figures, details, [], time.perf_counter() - began)
