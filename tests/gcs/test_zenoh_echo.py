"""`uvgcs zenoh-echo` as a real subprocess against a ZenohTelemetry publishing synthetic telemetry."""

from __future__ import annotations

import json
import threading

import pytest

from gcs_tools.cli.zenoh_echo import VehicleTable
from tests.support.zenoh_peers import SYSID, free_endpoint, make, peer_session, snapshot


@pytest.fixture
def echo(uvgcs):
    """`uvgcs zenoh-echo ARGS`."""
    return lambda *args: uvgcs("zenoh-echo", *args, timeout_s=60)


@pytest.fixture
def publishing():
    """A vehicle publishing telemetry at 20 Hz of simulated time, 10x faster than the wall clock."""
    zt = make()
    stop = threading.Event()

    def loop() -> None:
        t = 0.0
        while not stop.wait(0.005):
            zt.publish_telemetry(snapshot(t))
            t += 0.05

    thread = threading.Thread(target=loop, daemon=True)
    thread.start()
    yield zt
    stop.set()
    thread.join()
    zt.close()


def test_count_prints_exactly_that_many_sample_lines_and_names_the_vehicle(echo, publishing):
    n = 5
    result = echo(f"uvsitl/{SYSID}/**", "--connect", publishing.endpoints()[0], "--count", str(n), "--duration", "30")
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert len(lines) == n
    for line in lines:
        key, payload = line.split(" ", 1)
        assert key == f"uvsitl/{SYSID}/telemetry"
        assert json.loads(payload)["sysid"] == SYSID
    assert f"vehicle up: uvsitl/{SYSID}" in result.stderr


def test_table_shows_a_live_row_per_vehicle(echo, publishing):
    result = echo("--connect", publishing.endpoints()[0], "--table", "--duration", "3")
    assert result.returncode == 0, result.stderr
    last_table = result.stdout.split("vehicle ")[-1]
    row = next(line for line in last_table.splitlines() if f"uvsitl/{SYSID}" in line)
    assert row.startswith("* ") and "GUIDED" in row


def test_too_few_samples_before_the_duration_is_exit_code_1(echo, publishing):
    result = echo("nothing/here", "--connect", publishing.endpoints()[0], "--count", "1", "--duration", "1")
    assert result.returncode == 1
    assert result.stdout == "" and "received 0 of 1" in result.stderr


@pytest.mark.parametrize("args, message", [(["--connect", "localhost"], "zenoh endpoint"),
                                           (["a//b"], "key expression"),
                                           (["--count", "0"], "--count"),
                                           (["--duration", "nan"], "--duration")])
def test_bad_endpoints_and_key_expressions_are_one_line_errors(echo, args, message):
    result = echo("--duration", "1", *args)
    assert result.returncode == 2
    assert message in result.stderr and len(result.stderr.strip().splitlines()) == 1


def test_vehicle_table_marks_live_vehicles_and_keeps_the_last_event():
    table = VehicleTable()
    table.alive.add("uvsitl/1")
    table.add_sample("uvsitl/1/telemetry", json.dumps({"version": 1, **snapshot(2.0)}))
    table.add_sample("uvsitl/1/event", json.dumps({"type": "arm", "text": "Arming motors"}))
    table.add_sample("uvsitl/2/telemetry", json.dumps(snapshot(4.0)))
    table.add_sample("uvsitl/2/telemetry", "not json")
    table.add_sample("uvsitl/2/mavlink/out", '{"header": {}, "message": {"type": "HEARTBEAT"}}')
    header, row1, row2 = table.render().splitlines()
    assert "?prefix=uvsitl/2" in row2 and "?prefix" not in row1
    assert header.split()[:3] == ["vehicle", "time_s", "depth_m"]
    assert row1.startswith("* uvsitl/1") and "Arming motors" in row1 and f"{snapshot(2.0)['depth_m']:.3f}" in row1
    assert row2.startswith("  uvsitl/2") and f"{snapshot(4.0)['depth_m']:.3f}" in row2


def test_binary_payloads_are_printed_not_a_traceback(echo):
    endpoint = free_endpoint()
    with peer_session(listen=[endpoint]) as session:
        stop = threading.Event()

        def loop() -> None:
            while not stop.wait(0.05):
                session.put("uvsitl/9/blob", b"\xff\x00binary")

        thread = threading.Thread(target=loop, daemon=True)
        thread.start()
        try:
            result = echo("uvsitl/9/blob", "--connect", endpoint, "--count", "1", "--duration", "30")
        finally:
            stop.set()
            thread.join()
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith("uvsitl/9/blob ") and "binary" in result.stdout
