"""The Foxglove server's error lines are rate-limited: slow clients that go away with messages queued make
foxglove-sdk log an error a message (thousands of lines); the real `uvsitl run --foxglove` prints a few and one
count of the rest. The limit itself, on real log records, with the clock given."""

from __future__ import annotations

import json
import logging
import math
import socket
import time
from contextlib import ExitStack

import pytest

from websockets.sync.client import connect

from gcs_tools.logs.foxglove_sinks import SDK_LOG_BURST, SDK_LOG_INTERVAL_S
from gcs_tools.log_lines import RateLimit
from gcs_tools.simulator.launcher import SitlProcess

SLOW_CLIENTS, HOLD_S = 10, 2.0


class Lines(logging.Handler):
    """The formatted lines a logger sends it."""

    def __init__(self) -> None:
        super().__init__()
        self.lines: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.lines.append(record.getMessage())


def limited_logger(name: str, limit: RateLimit) -> tuple[logging.Logger, Lines]:
    logger = logging.getLogger(f"reliability.test_foxglove_log.{name}")
    logger.propagate = False
    lines = Lines()
    lines.addFilter(limit)
    logger.addHandler(lines)
    return logger, lines


def test_a_burst_passes_the_first_lines_and_counts_the_rest():
    limit = RateLimit(burst=3, interval_s=10.0, clock=lambda: 5.0)
    logger, lines = limited_logger("burst", limit)
    for i in range(100):
        logger.error("client %d went away", i)
    assert lines.lines == ["client 0 went away", "client 1 went away", "client 2 went away"]
    assert limit.take_suppressed() == 97 and limit.take_suppressed() == 0
    assert limit.describe(97) == "97 lines suppressed (at most 3 every 10 s)"


def test_the_first_line_of_the_next_interval_says_how_many_were_suppressed():
    now = [0.0]
    limit = RateLimit(burst=2, interval_s=10.0, clock=lambda: now[0])
    logger, lines = limited_logger("interval", limit)
    for i in range(5):
        logger.error("error %d", i)
    now[0] = 9.9
    logger.error("still suppressed")
    now[0] = 10.0
    logger.error("error %d", 5)
    logger.error("error %d", 6)
    logger.error("error %d", 7)
    assert lines.lines == ["error 0", "error 1", "error 5 (after 4 lines suppressed)", "error 6"]
    assert limit.take_suppressed() == 1


def foxglove_lines(output) -> list[str]:
    return [line for line in output if ": foxglove: " in line]


@pytest.mark.sitl
def test_slow_clients_that_go_away_cost_a_few_lines_and_one_count():
    sitl = SitlProcess(args=["--foxglove", "0", "--set", "foxglove.rate_hz=1000"], speedup=10.0).start()
    began = time.monotonic()
    try:
        with ExitStack() as clients:
            sockets = []
            for _ in range(SLOW_CLIENTS):  # each subscribes to every topic, then never reads
                ws = clients.enter_context(connect(sitl.ready["foxglove"], subprotocols=["foxglove.sdk.v1"],
                                                   max_queue=1, open_timeout=10))
                ws.recv(timeout=10)  # serverInfo
                channels = json.loads(ws.recv(timeout=10))["channels"]
                ws.send(json.dumps({"op": "subscribe",
                                    "subscriptions": [{"id": i, "channelId": c["id"]} for i, c in enumerate(channels)]}))
                sockets.append(ws.socket)
            time.sleep(HOLD_S)
            for s in sockets:  # gone, without a closing handshake, their queues full
                s.shutdown(socket.SHUT_RDWR)
            time.sleep(HOLD_S)
    finally:
        code = sitl.stop()
    windows = math.ceil((time.monotonic() - began) / SDK_LOG_INTERVAL_S) + 1
    assert code == 0
    lines = foxglove_lines(sitl.output)
    counts = [line for line in lines if "lines suppressed (at most" in line]
    assert len(counts) == 1 and int(counts[0].split(": foxglove: ")[1].split()[0]) > 0, lines
    assert len(lines) <= SDK_LOG_BURST * windows + 1, lines
    assert all(line.startswith("uvsitl: ") for line in lines)
