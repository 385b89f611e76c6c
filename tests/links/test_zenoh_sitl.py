"""The Zenoh plane of a real `uvsitl run`: subscribers on loopback see what a MAVLink ground station sees."""

from __future__ import annotations

import json
import os
import signal
import sys
import time
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
import zenoh

from gcs_tools.simulator.fleet import FleetProcess, FleetVehicle
from gcs_tools.simulator.launcher import SitlProcess
from tests.support.ground_station import Gcs, mavlink2
from tests.support.waiting import WAIT_S
from tests.support.zenoh_peers import (
    Collector, documented_fields, free_endpoint, peer_session, query, subscribe, subscribe_liveliness,
)

pytestmark = pytest.mark.sitl  # every test talks to a `uvsitl run`, some start several

SPEEDUP = 20.0
DIVE_M = 4.0
RATE_HZ = 10.0  # not the default 20, so the test shows the configured rate is the one used


def zenoh_sitl_process(*args: str, speedup: float = SPEEDUP, listen: bool = True) -> SitlProcess:
    """A `uvsitl run` with Zenoh on (on a free loopback port unless listen is False or args choose), not started."""
    return SitlProcess(args=[*(["--zenoh-listen", "tcp/127.0.0.1:0"] if listen else []), *args], speedup=speedup,
                       zenoh=True)


def zenoh_vehicle(fleet: FleetProcess, *args: str, speedup: float = SPEEDUP, listen: bool = True) -> FleetVehicle:
    """A vehicle of fleet (the plugin's uvsitl_fleet) with Zenoh on, as zenoh_sitl_process's, started."""
    return fleet.add([*(["--zenoh-listen", "tcp/127.0.0.1:0"] if listen else []), *args], speedup=speedup, zenoh=True)


def start_all(*procs: SitlProcess) -> list[SitlProcess]:
    """Start the processes side by side (each waits for its ready line); all stopped if one fails."""
    with ThreadPoolExecutor(len(procs)) as pool:
        futures = [pool.submit(p.start) for p in procs]
    errors = [f.exception() for f in futures if f.exception() is not None]
    if errors:
        for p in procs:
            p.stop()
        raise errors[0]
    return list(procs)


def wait_telemetry(got: Collector, key: str, predicate=lambda p: True, timeout: float = WAIT_S) -> dict:
    """The first telemetry payload on key for which predicate holds."""
    samples = got.wait_for(lambda s: any(k == key and predicate(json.loads(p)) for k, _, p, _ in s), timeout)
    return next(json.loads(p) for k, _, p, _ in samples if k == key and predicate(json.loads(p)))


def is_arrival_at(event: dict, depth_m: float) -> bool:
    return event["type"] == "arrival" and event["target_depth_m"] == pytest.approx(depth_m)


@pytest.fixture(scope="module")
def sitl(uvsitl_fleet: FleetProcess) -> Iterator[FleetVehicle]:
    """The shared vehicle, from the session's fleet: Zenoh on, at RATE_HZ, with the MAVLink mirror; a clean stop
    asserted."""
    with zenoh_vehicle(uvsitl_fleet, "--set", "zenoh.mavlink_mirror=true", "--set", f"zenoh.rate_hz={RATE_HZ}") as proc:
        yield proc
    assert proc.exit_code == 0, list(proc.output)[-5:]


def test_a_dive_publishes_telemetry_at_the_rate_plan_events_and_matches_mavlink_depth(sitl, ground, config):
    got = subscribe(ground, "uvsitl/1/**")
    telemetry_key = "uvsitl/1/telemetry"
    wait_telemetry(got, telemetry_key)
    depths_by_ms: dict[int, float] = {}
    with Gcs(sitl) as gcs:
        gcs.dive(DIVE_M, position_hz=50.0)
        deadline = time.monotonic() + 60
        while not [e for e in got.payloads("uvsitl/1/event") if is_arrival_at(e, DIVE_M)]:
            assert time.monotonic() < deadline, "no arrival event"
            m = gcs.wait("GLOBAL_POSITION_INT")
            depths_by_ms[m.time_boot_ms] = -m.relative_alt / 1000.0

    plans = got.payloads("uvsitl/1/plan")
    assert all(p["version"] == 1 and p["type"] == "plan" for p in plans)
    (plan,) = [p for p in plans if p["target_depth_m"] == pytest.approx(DIVE_M)]
    assert plan["plan"]["segments"] and plan["energy_j"] > 0 and plan["arrival_s"] > plan["time_s"]
    events = got.payloads("uvsitl/1/event")
    types = [e["type"] for e in events]
    (arrival,) = [e for e in events if is_arrival_at(e, DIVE_M)]
    assert "arm" in types and events[types.index("arm")]["time_s"] <= plan["time_s"] < arrival["time_s"]
    assert arrival["depth_m"] == pytest.approx(DIVE_M, abs=config["simulate"]["arrival_tolerance"] + 0.05)
    assert any(e["type"] == "mode" and e["mode"] == "GUIDED" for e in events)

    telemetry = [p for p in got.payloads(telemetry_key) if p["time_s"] <= arrival["time_s"]]
    period = 1.0 / RATE_HZ
    times = [p["time_s"] for p in telemetry]
    steps = [round((b - a) / period) for a, b in zip(times, times[1:])]
    assert set(steps) == {1}, "one sample per period of simulated time, none missing, none doubled"
    diving = [p for p in telemetry if p["armed"] and p["mode"] == "GUIDED" and p["time_s"] >= plan["time_s"]]
    assert max(p["depth_m"] for p in diving) == pytest.approx(DIVE_M, abs=0.1)
    mav_t = np.array(sorted(depths_by_ms)) / 1000.0
    mav_z = np.array([depths_by_ms[ms] for ms in sorted(depths_by_ms)])
    inside = [p for p in diving if mav_t[0] <= p["time_s"] <= mav_t[-1]]
    assert len(inside) >= 5
    # GLOBAL_POSITION_INT (50 Hz, mm resolution) interpolated to each telemetry time: the same depth
    expected = np.interp([p["time_s"] for p in inside], mav_t, mav_z)
    assert [p["depth_m"] for p in inside] == pytest.approx(expected, abs=0.003)
    assert set(telemetry[-1]) <= documented_fields()


def test_queryables_answer_a_late_joiner(sitl, ground):
    (state,) = query(ground, "uvsitl/1/state")
    assert state["version"] == 1 and state["sysid"] == 1 and state["time_s"] > 0
    (params,) = query(ground, "uvsitl/*/params")
    assert params["params"]["SYSID_THISMAV"] == 1
    with Gcs(sitl) as gcs:
        gcs.send(mavlink2.MAVLink_param_request_read_message(1, 1, b"SYSID_THISMAV", -1))
        reported = gcs.wait("PARAM_VALUE", lambda m: m.param_id == "SYSID_THISMAV")
    assert len(params["params"]) >= reported.param_count


def test_two_instances_publish_under_their_own_prefixes_and_their_tokens_go_with_them():
    base = int(free_endpoint().rpartition(":")[2])
    listen = f"zenoh.listen=[tcp/127.0.0.1:{base}]"  # the configured port: instance 1 gets +10
    one, two = start_all(zenoh_sitl_process("--instance", "0", "--set", listen, listen=False),
                         zenoh_sitl_process("--instance", "1", "--set", listen, listen=False))
    try:
        assert (one.ready["zenoh"], two.ready["zenoh"]) == (f"tcp/127.0.0.1:{base}", f"tcp/127.0.0.1:{base + 10}")
        with peer_session(connect=[one.ready["zenoh"], two.ready["zenoh"]]) as session:
            tokens = subscribe_liveliness(session, "uvsitl/**")
            got = subscribe(session, "uvsitl/*/telemetry")
            got.wait_for(lambda s: {"uvsitl/1/telemetry", "uvsitl/2/telemetry"} <= {k for k, *_ in s})
            assert {p["sysid"] for p in got.payloads("uvsitl/1/telemetry")} == {1}
            assert {p["sysid"] for p in got.payloads("uvsitl/2/telemetry")} == {2}
            tokens.wait_for(lambda s: {k for k, *_, kind in s if kind == zenoh.SampleKind.PUT}
                            == {"uvsitl/1", "uvsitl/2"})
            assert one.stop() == 0  # SIGINT: a clean stop withdraws the token
            tokens.wait_for(lambda s: ("uvsitl/1", zenoh.SampleKind.DELETE) in [(k, kind) for k, *_, kind in s])
            os.kill(two.pid, signal.SIGKILL)  # a dead process loses it with its connection
            tokens.wait_for(lambda s: ("uvsitl/2", zenoh.SampleKind.DELETE) in [(k, kind) for k, *_, kind in s])
    finally:
        one.stop()
        two.stop()


@pytest.mark.parametrize("hub_mode", ["router", "peer"])
def test_subscribers_reach_vehicles_through_a_third_session_in_peer_and_client_mode(hub_mode, uvsitl_fleet):
    hub_ep = free_endpoint()
    with peer_session(listen=[hub_ep], mode=hub_mode):
        peer = zenoh_vehicle(uvsitl_fleet, "--instance", "0", "--zenoh-mode", "peer", "--zenoh-connect", hub_ep)
        client = zenoh_vehicle(uvsitl_fleet, "--instance", "1", "--zenoh-mode", "client", "--zenoh-connect", hub_ep,
                               listen=False)
        try:
            assert client.ready["zenoh"] == hub_ep  # a client listens nowhere: it is reached through the hub
            with peer_session(connect=[hub_ep]) as session:
                got = subscribe(session, "uvsitl/*/telemetry")
                got.wait_for(lambda s: {"uvsitl/1/telemetry", "uvsitl/2/telemetry"} <= {k for k, *_ in s})
                assert [r["sysid"] for r in query(session, "uvsitl/2/state")] == [2]
        finally:
            assert peer.stop() == 0
            assert client.stop() == 0


def test_the_mavlink_mirror_carries_the_heartbeat_when_enabled(ground):
    got = subscribe(ground, "uvsitl/1/mavlink/**")
    got.wait_for(lambda s: "uvsitl/1/mavlink/HEARTBEAT" in {k for k, *_ in s})
    hb = got.payloads("uvsitl/1/mavlink/HEARTBEAT")[0]
    assert hb["mavpackettype"] == "HEARTBEAT" and hb["type"] == mavlink2.MAV_TYPE_SUBMARINE


def test_zenoh_echo_prints_count_lines_from_the_real_process(uvgcs, sitl):
    n = 100  # 0.25 s of telemetry at speedup 20, for the liveliness reply to come within; 4 (10 ms) lost that race
    result = uvgcs("zenoh-echo", "uvsitl/1/telemetry", "--connect", sitl.ready["zenoh"], "--count", n,
                   "--duration", "60", timeout_s=90)
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert len(lines) == n and all(line.startswith("uvsitl/1/telemetry {") for line in lines)
    assert "vehicle up: uvsitl/1" in result.stderr


def test_bad_zenoh_settings_stop_the_process_at_start_with_one_line(spawn):
    cases = [(["--zenoh-listen", "localhost:7447"], "zenoh endpoint"),
             (["--zenoh-mode", "client", "--zenoh-connect", free_endpoint(), "--set", "zenoh.connect_timeout_s=0.5"],
              "cannot open a client session"),
             (["--zenoh-prefix", "uvsitl/*"], "zenoh prefix")]
    base = [sys.executable, "-m", "uvsitl.cli", "run", "--mavlink-listen", "udp:127.0.0.1:0", "--mavlink-out", "none",
            "--duration", "1"]
    procs = [spawn([*base, *args]) for args, _ in cases]
    for proc, (_, message) in zip(procs, cases):
        out, err = proc.communicate(timeout=90)
        assert proc.returncode == 2, err
        assert message in err and len(err.strip().splitlines()) == 1
        assert "uvsitl ready" not in out
