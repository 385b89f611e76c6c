"""`uvsitl run --foxglove` and `--mcap` on the real process: a Foxglove protocol client (the `websockets`
package) sees the topics and the dive's depths; the MCAP of a run stopped by SIGTERM mid-dive reads back
with the `mcap` reader, every topic, every frame of the tlog and the same depths."""

from __future__ import annotations

import json
import os
import signal

import pytest
from mcap.reader import make_reader
from pymavlink import mavutil

from gcs_tools.logs.foxglove_topics import EVENTS, MAVLINK, PLAN, SCHEMAS, STATE, TOPICS
from gcs_tools.simulator.launcher import SitlProcess
from tests.support.foxglove_client import depth_errors_m, foxglove_client, tlog_frames, watch_dive
from tests.support.ground_station import Gcs

pytestmark = pytest.mark.sitl  # every test starts a `uvsitl run`

DEPTH_TOLERANCE_M = 0.003


def test_a_foxglove_client_sees_the_topics_and_the_depths_of_a_dive(running):
    with running("--foxglove", "0", speedup=10.0) as sitl:
        assert sitl.ready["foxglove"].startswith("ws://127.0.0.1:")
        with foxglove_client(sitl.ready["foxglove"]) as client:
            assert client.ws.subprotocol in ("foxglove.sdk.v1", "foxglove.websocket.v1")
            assert client.server_info["op"] == "serverInfo" and client.server_info["name"] == "uvsitl"
            assert set(client.channels) == set(TOPICS)  # the MAVLink frames are for the MCAP file only
            for topic, channel in client.channels.items():
                assert channel["encoding"] == "json" and channel["schemaEncoding"] == "jsonschema"
                assert json.loads(channel["schema"]) == SCHEMAS[topic]
            client.subscribe(STATE, EVENTS, PLAN)
            positions = watch_dive(client, Gcs(sitl), 3.0)
    states = client.messages(STATE)
    errors = depth_errors_m(states, positions)
    assert len(errors) >= 5 and max(errors) <= DEPTH_TOLERANCE_M, errors
    assert max(s["depth_m"] for s in states) > 0.2 and states[-1]["armed"] and states[-1]["mode"] == "GUIDED"
    assert states[-1]["thrust_max_n"] > 0 > states[-1]["thrust_min_n"] and states[-1]["phi_mps"] > 0
    assert {"arm", "mode"} <= {e["type"] for e in client.messages(EVENTS)}
    assert any(p["target_depth_m"] == 3.0 and p["plan"]["segments"] for p in client.messages(PLAN))


def test_the_mcap_of_a_run_stopped_by_sigterm_mid_dive_holds_every_topic_and_frame(tmp_path):
    mcap_path, tlog_path = tmp_path / "dive.mcap", tmp_path / "dive.tlog"
    sitl = SitlProcess(args=["--mcap", str(mcap_path)], speedup=10.0, tlog=tlog_path).start()
    try:
        gcs = Gcs(sitl)
        gcs.dive(8.0)
        gcs.wait("GLOBAL_POSITION_INT", lambda m: m.relative_alt < -1000, timeout=30.0)
        os.kill(sitl.pid, signal.SIGTERM)
        assert sitl._proc.wait(timeout=30.0) == 0
    finally:
        sitl.stop()
    with open(mcap_path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        channels = {c.topic: c for c in summary.channels.values()}
        assert set(channels) == {*TOPICS, MAVLINK}
        for topic in TOPICS:
            schema = summary.schemas[channels[topic].schema_id]
            assert schema.encoding == "jsonschema" and json.loads(schema.data) == SCHEMAS[topic]
        assert channels[MAVLINK].schema_id == 0 and channels[MAVLINK].message_encoding == "mavlink"
        by_topic: dict[str, list] = {}
        for _, channel, message in reader.iter_messages():
            by_topic.setdefault(channel.topic, []).append(message)
    frames = tlog_frames(tlog_path)
    assert [m.data for m in by_topic[MAVLINK]] == [f for _, f in frames]  # the same frames, in order
    states = [json.loads(m.data) for m in by_topic[STATE]]
    positions = [mavutil.mavlink.MAVLink(None).decode(bytearray(f)) for _, f in frames]
    positions = [p for p in positions if p.get_type() == "GLOBAL_POSITION_INT" and p.get_srcSystem() == 1]
    assert max(-p.relative_alt for p in positions) > 1000  # stopped mid-dive
    assert states[-1]["time_s"] >= positions[-1].time_boot_ms / 1000 - 0.05  # messages up to the stop
    errors = depth_errors_m(states, positions)
    assert len(errors) >= 5 and max(errors) <= DEPTH_TOLERANCE_M, errors
    assert 8.0 in [json.loads(m.data)["target_depth_m"] for m in by_topic[PLAN]]
    assert {"arm", "mode"} <= {json.loads(m.data)["type"] for m in by_topic[EVENTS]}
