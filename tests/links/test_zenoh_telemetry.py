"""ZenohTelemetry against real zenoh sessions on loopback, fed with synthetic snapshots and events."""

from __future__ import annotations

import argparse
import json
import logging
import math
import threading
import time

import numpy as np
import pytest
import zenoh
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from tests.support.waiting import WAIT_S, wait_until
from tests.support.zenoh_peers import (
    SYSID, free_endpoint, make, peer_session, query, snapshot, subscribe, subscribe_liveliness, wait_matched,
)
from uvsitl.config import ConfigError, load_config
from uvsitl.cli.run import add_arguments, zenoh_factory, zenoh_overrides
from uvsitl.links import handoff
from uvsitl.links.publishing import SimRate, to_json
from uvsitl.links.zenoh_settings import ZenohOverrides, offset_endpoint, resolve_settings
from uvsitl.links.zenoh_telemetry import (
    PAYLOAD_VERSION,
)


@pytest.fixture
def vehicle():
    zt = make()
    yield zt
    zt.close()


@pytest.fixture
def ground(vehicle):
    with peer_session(connect=vehicle.endpoints()) as session:
        yield session


# --- settings -------------------------------------------------------------------------------------

def test_defaults_listen_on_7447_plus_ten_per_instance_and_prefix_names_the_sysid(config):
    s0 = resolve_settings(config, None, 0, 1)
    s2 = resolve_settings(config, None, 2, 3)
    assert s0.listen == tuple(config["zenoh"]["listen"]) == ("tcp/127.0.0.1:7447",)
    assert s2.listen == ("tcp/127.0.0.1:7467",)
    assert (s0.prefix, s2.prefix) == ("uvsitl/1", "uvsitl/3")
    assert not s0.multicast and s0.mode == "peer"


def test_cli_options_override_the_config_and_cli_listen_is_taken_as_given(config):
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    args = parser.parse_args(["--zenoh-mode", "peer", "--zenoh-listen", "tcp/127.0.0.1:9000", "--zenoh-connect",
                              "tcp/127.0.0.1:9100", "--zenoh-prefix", "fleet/{instance}/auv{sysid}", "--zenoh-multicast"])
    s = resolve_settings(config, zenoh_overrides(args), 3, 4)
    assert s.listen == ("tcp/127.0.0.1:9000",)
    assert s.connect == ("tcp/127.0.0.1:9100",)
    assert s.prefix == "fleet/3/auv4"
    assert s.multicast


def test_no_zenoh_gives_none(config):
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    assert zenoh_factory(config, parser.parse_args(["--no-zenoh"]), 0)(1) is None


def test_client_mode_does_not_listen_and_needs_a_router(config):
    s = resolve_settings(config, ZenohOverrides(mode="client", connect=("tcp/127.0.0.1:9100",)), 0, 1)
    assert s.listen == () and s.connect == ("tcp/127.0.0.1:9100",)
    with pytest.raises(ConfigError, match="client mode needs a router"):
        resolve_settings(config, ZenohOverrides(mode="client"), 0, 1)


@pytest.mark.parametrize("endpoint", ["127.0.0.1:7447", "tcp/127.0.0.1", "tcp/127.0.0.1:99999", "tcp/:7447", "tcp"])
def test_malformed_endpoints_are_config_errors_naming_the_endpoint(config, endpoint):
    with pytest.raises(ConfigError, match="zenoh endpoint"):
        resolve_settings(config, ZenohOverrides(listen=(endpoint,)), 0, 1)


@pytest.mark.parametrize("prefix", ["uvsitl/*", "uvsitl/**", "a//b", "/a", "a/", "x/{nope}", "a?b"])
def test_bad_prefixes_are_config_errors(config, prefix):
    with pytest.raises(ConfigError, match="zenoh prefix"):
        resolve_settings(config, ZenohOverrides(prefix=prefix), 0, 1)


def test_bad_config_values_are_refused_by_the_schema():
    for override in ["zenoh.mode=router", "zenoh.rate_hz=0", "zenoh.listen=tcp/127.0.0.1:1", "zenoh.prefix=a/*"]:
        with pytest.raises(ConfigError, match="zenoh"):
            load_config(None, [override])


def test_offset_endpoint_keeps_port_zero_and_ipv6_hosts():
    assert offset_endpoint("tcp/127.0.0.1:0", 20) == "tcp/127.0.0.1:0"
    assert offset_endpoint("tcp/[::1]:7447", 10) == "tcp/[::1]:7457"
    assert offset_endpoint("udp/127.0.0.1:7447?rel=0", 10) == "udp/127.0.0.1:7457?rel=0"
    with pytest.raises(ConfigError, match="beyond 65535"):
        offset_endpoint("tcp/127.0.0.1:65530", 10)


# --- pure helpers ---------------------------------------------------------------------------------

@pytest.mark.parametrize("rate_hz, step_s", [(20.0, 0.001), (20.0, 0.004), (7.0, 0.01), (50.0, 0.02)])
def test_sim_rate_publishes_once_per_period_of_simulated_time(rate_hz, step_s):
    rate = SimRate(rate_hz)
    duration_s = 3.0
    times = np.arange(0.0, duration_s, step_s)
    due = [t for t in times if rate.due(float(t))]
    assert len(due) == math.ceil(duration_s * rate_hz - 1e-9)
    assert all(b - a == pytest.approx(1.0 / rate_hz, abs=step_s) for a, b in zip(due, due[1:]))


def test_sim_rate_restarts_when_the_clock_goes_back():
    rate = SimRate(10.0)
    assert rate.due(5.0) and not rate.due(5.05)
    assert rate.due(0.0)


def test_to_json_is_strict_json_with_numpy_bytes_and_non_finite_values():
    text = to_json({"a": np.float64(1.5), "b": np.int64(3), "c": np.bool_(True), "d": float("nan"),
                    "e": [float("inf"), np.array([1.0, 2.0])], "f": b"DEPTH\x00\x00"}).decode()
    assert json.loads(text) == {"a": 1.5, "b": 3, "c": True, "d": None, "e": [None, [1.0, 2.0]], "f": "DEPTH"}
    assert "NaN" not in text and "Infinity" not in text


# --- live sessions --------------------------------------------------------------------------------

def test_telemetry_arrives_as_json_at_the_simulated_time_rate(vehicle, ground):
    got = subscribe(ground, "uvsitl/**")
    wait_matched(vehicle)
    rate_hz = vehicle.settings.rate_hz
    step_s, duration_s = 0.002, 2.0
    for t in np.arange(0.0, duration_s, step_s):
        vehicle.publish_telemetry(snapshot(float(t)))
    expected = math.ceil(duration_s * rate_hz - 1e-9)
    got.wait_for(lambda s: len(s) >= expected)
    time.sleep(0.2)
    key = f"uvsitl/{SYSID}/telemetry"
    assert {k for k, *_ in got.samples} == {key}
    assert {enc for _, enc, *_ in got.samples} == {str(zenoh.Encoding.APPLICATION_JSON)}
    payloads = got.payloads(key)
    assert len(payloads) == expected
    for p in payloads:
        assert p["version"] == PAYLOAD_VERSION and p["sysid"] == SYSID
        assert p == {"version": PAYLOAD_VERSION, "sysid": SYSID, **snapshot(p["time_s"])}
    times = [p["time_s"] for p in payloads]
    assert times == sorted(times)
    assert np.diff(times) == pytest.approx(1.0 / rate_hz, abs=step_s)


def test_telemetry_is_put_only_while_a_subscriber_takes_it(monkeypatch, vehicle, ground):
    """No subscriber: the due snapshots are kept for the state queryable but not handed to the publisher thread;
    once one is matched, the next due snapshot goes out, on the same simulated-time grid."""
    queued = []
    real_put = vehicle._handoff.put
    monkeypatch.setattr(vehicle._handoff, "put",
                        lambda kind, item: (queued.append(item["time_s"]), real_put(kind, item)))
    for t in (0.0, 0.05, 0.1):
        vehicle.publish_telemetry(snapshot(t))
    assert queued == [] and query(ground, f"uvsitl/{SYSID}/state")[0]["time_s"] == 0.1
    got = subscribe(ground, f"uvsitl/{SYSID}/telemetry")
    wait_matched(vehicle)
    for t in (0.12, 0.15, 0.2):
        vehicle.publish_telemetry(snapshot(t))
    assert queued == [0.15, 0.2]
    got.wait_for(lambda s: len(s) >= 2)
    assert [p["time_s"] for p in got.payloads(f"uvsitl/{SYSID}/telemetry")] == [0.15, 0.2]


def test_plans_and_events_go_to_their_own_keys_in_order(vehicle, ground):
    got = subscribe(ground, "uvsitl/**")
    wait_matched(vehicle)
    plan = {"type": "plan", "time_s": 1.0, "text": "Plan I to 10.0 m", "severity": "INFO",
            "plan": {"planner": "eet", "plan": "I", "t_end": 30.0, "z_e_star": float("inf"),
                     "segments": [{"kind": "accel", "t_start_s": 1.0}]}, "energy_j": 1234.5}
    events = [{"type": "arm", "time_s": 0.5, "text": "Arming motors", "severity": "INFO"}, plan,
              {"type": "arrival", "time_s": 31.0, "text": "Arrived at 10.0 m", "severity": "INFO", "depth_m": 10.0}]
    vehicle.publish_events(events)
    got.wait_for(lambda s: len(s) >= 3)
    prefix = f"uvsitl/{SYSID}"
    assert [p["type"] for p in got.payloads(f"{prefix}/event")] == ["arm", "arrival"]
    (received_plan,) = got.payloads(f"{prefix}/plan")
    assert received_plan["plan"]["z_e_star"] is None  # inf has no JSON spelling
    assert received_plan["energy_j"] == plan["energy_j"] and received_plan["version"] == PAYLOAD_VERSION
    assert received_plan["plan"]["segments"] == plan["plan"]["segments"]


def test_the_liveliness_token_comes_and_goes_with_the_vehicle():
    zt = make()
    with peer_session(connect=zt.endpoints()) as ground:
        tokens = subscribe_liveliness(ground, "uvsitl/**")
        tokens.wait_for(lambda s: (f"uvsitl/{SYSID}", zenoh.SampleKind.PUT) in [(k, kind) for k, *_, kind in s])
        zt.close()
        tokens.wait_for(lambda s: s[-1][0] == f"uvsitl/{SYSID}" and s[-1][3] == zenoh.SampleKind.DELETE)


def test_queryables_answer_with_the_latest_state_and_all_parameters(vehicle, ground):
    prefix = f"uvsitl/{SYSID}"
    assert query(ground, f"{prefix}/state") == []  # no telemetry yet: an error reply, not a made-up state
    params = {"SURFACE_DEPTH": -10.0, "PILOT_SPEED_DN": 50.0, "SYSID_THISMAV": float(SYSID)}
    vehicle.set_params(params)
    for t in (0.0, 0.01, 0.02):  # the state is the latest snapshot, published or not
        vehicle.publish_telemetry(snapshot(t))
    assert query(ground, f"{prefix}/state") == [{"version": PAYLOAD_VERSION, "sysid": SYSID, **snapshot(0.02)}]
    assert query(ground, "uvsitl/*/params") == [{"version": PAYLOAD_VERSION, "sysid": SYSID, "params": params}]


def test_close_flushes_every_queued_sample_and_is_idempotent(vehicle, ground):
    got = subscribe(ground, f"uvsitl/{SYSID}/event")
    wait_matched(vehicle, "event")
    n = 2000
    vehicle.publish_events([{"type": "statustext", "time_s": i * 0.001, "text": f"n{i}"} for i in range(n)])
    vehicle.close()
    vehicle.close()
    vehicle.publish_telemetry(snapshot(5.0))  # after close: ignored, no error
    got.wait_for(lambda s: len(s) >= n)
    assert [p["text"] for p in got.payloads(f"uvsitl/{SYSID}/event")] == [f"n{i}" for i in range(n)]


def test_a_full_queue_drops_and_counts_instead_of_blocking_the_loop(monkeypatch, caplog, ground, vehicle):
    monkeypatch.setattr(handoff, "QUEUE_SIZE", 5)
    release = threading.Event()
    real_put = vehicle._put
    monkeypatch.setattr(vehicle._handoff, "_deliver", lambda kind, item: (release.wait(WAIT_S), real_put(kind, item)))
    got = subscribe(ground, f"uvsitl/{SYSID}/event")
    wait_matched(vehicle, "event")
    n = 20
    vehicle.publish_events([{"type": "statustext", "time_s": float(i), "text": f"n{i}"} for i in range(n)])
    assert 0 < vehicle.dropped < n
    release.set()
    with caplog.at_level(logging.WARNING, logger="uvsitl.zenoh"):
        vehicle.close()
    assert f"{vehicle.dropped} samples dropped" in caplog.text
    got.wait_for(lambda s: len(s) >= n - vehicle.dropped)
    texts = [p["text"] for p in got.payloads(f"uvsitl/{SYSID}/event")]
    assert len(texts) == n - vehicle.dropped and texts == sorted(texts, key=lambda x: int(x[1:]))


def test_mavlink_mirror_publishes_each_message_under_its_name_only_when_enabled(ground, vehicle):
    mirror = make("zenoh.mavlink_mirror=true", f"zenoh.connect=[{vehicle.endpoints()[0]}]",
                  "zenoh.prefix=mirror/{sysid}")
    try:
        got = subscribe(ground, "**")  # also telemetry, so the mirror's publishers see the subscriber
        wait_matched(mirror)
        hb = mavlink2.MAVLink_heartbeat_message(mavlink2.MAV_TYPE_SUBMARINE, mavlink2.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                                 mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4, 4, 3)
        depth = mavlink2.MAVLink_named_value_float_message(1234, b"DEPTH", 3.5)
        for zt in (vehicle, mirror):
            zt.publish_mavlink(hb)
            zt.publish_mavlink(depth)
        got.wait_for(lambda s: len(s) >= 2)
        time.sleep(0.3)
        assert sorted(k for k, *_ in got.samples if "/mavlink/" in k) == [f"mirror/{SYSID}/mavlink/HEARTBEAT",
                                                       f"mirror/{SYSID}/mavlink/NAMED_VALUE_FLOAT"]
        (received_hb,) = got.payloads(f"mirror/{SYSID}/mavlink/HEARTBEAT")
        assert received_hb == json.loads(to_json(hb.to_dict()))
        assert received_hb["custom_mode"] == 4 and received_hb["type"] == mavlink2.MAV_TYPE_SUBMARINE
        assert got.payloads(f"mirror/{SYSID}/mavlink/NAMED_VALUE_FLOAT")[0]["name"] == "DEPTH"
    finally:
        mirror.close()


def test_port_zero_listens_on_a_free_port_that_endpoints_names():
    zt = make("zenoh.listen=[tcp/127.0.0.1:0]")
    try:
        (endpoint,) = zt.endpoints()
        assert endpoint.startswith("tcp/127.0.0.1:") and not endpoint.endswith(":0")
        zt.publish_telemetry(snapshot(0.0))
        with peer_session(connect=[endpoint]) as ground:
            assert query(ground, f"uvsitl/{SYSID}/state")[0]["time_s"] == 0.0
    finally:
        zt.close()


def test_a_port_in_use_or_an_unreachable_router_is_a_config_error_at_start(vehicle):
    t0 = time.monotonic()
    with pytest.raises(ConfigError, match="cannot open a peer session.*Address already in use"):
        make(f"zenoh.listen=[{vehicle.endpoints()[0]}]")
    with pytest.raises(ConfigError, match="cannot open a client session"):
        make("zenoh.mode=client", f"zenoh.connect=[{free_endpoint()}]", "zenoh.connect_timeout_s=0.5")
    assert time.monotonic() - t0 < 30  # no hang: both fail within their timeouts


def test_a_peer_whose_connect_endpoint_is_down_starts_with_a_warning(caplog):
    caplog.set_level(logging.WARNING, logger="uvsitl.zenoh")
    down = free_endpoint()
    zt = make(f"zenoh.connect=[{down}]")
    try:
        assert f"none of ['{down}'] reachable yet" in caplog.text
        zt.publish_events([{"type": "statustext", "time_s": 0.0, "text": "nobody listens"}])
    finally:
        zt.close()


@pytest.mark.parametrize("mode, router_mode", [("client", "peer"), ("peer", "router")])
def test_losing_the_router_is_a_warning_and_publishing_resumes_when_it_is_back(caplog, mode, router_mode):
    caplog.set_level(logging.WARNING, logger="uvsitl.zenoh")
    router_ep = free_endpoint()
    with peer_session(listen=[router_ep], mode=router_mode):
        zt = make(f"zenoh.mode={mode}", f"zenoh.connect=[{router_ep}]")
    try:
        assert wait_until(lambda: "lost the router" in caplog.text)
        with peer_session(listen=[router_ep], mode=router_mode) as router:
            got = subscribe(router, "uvsitl/**")
            assert wait_until(lambda: "reconnected" in caplog.text, timeout_s=30)
            t = 0.0
            while not got.samples and t < 100:  # zenoh re-declares the routes after reconnecting
                zt.publish_telemetry(snapshot(t))
                t += 0.05
                time.sleep(0.05)
            assert got.payloads(f"uvsitl/{SYSID}/telemetry")
    finally:
        zt.close()


def test_a_zenoh_config_file_is_applied_under_the_uvsitl_endpoints(tmp_path, ground, vehicle):
    zid = "a1b2c3d4e5f60718"
    path = tmp_path / "zenoh.json5"
    path.write_text(f'{{ id: "{zid}", /* JSON5 comments allowed */ mode: "client" }}\n')
    zt = make(f"zenoh.config_file={path}", f"zenoh.connect=[{vehicle.endpoints()[0]}]", "zenoh.prefix=other/{sysid}")
    try:
        zt.publish_telemetry(snapshot(1.0))
        repliers: list[str] = []

        def answered() -> bool:  # the client's queryable reaches the ground through the vehicle a moment later
            replies = ground.get(f"other/{SYSID}/state", timeout=2)
            repliers[:] = [str(r.replier_id.zid) for r in replies if r.ok is not None]
            return bool(repliers)

        assert wait_until(answered)
        assert repliers == [zid]
    finally:
        zt.close()
    path.write_text("{ mode: ")
    with pytest.raises(ConfigError, match="zenoh.config_file"):
        make(f"zenoh.config_file={path}")
