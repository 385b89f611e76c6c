"""`uvgcs log --mcap`, `uvgcs log FILE.mcap` and `uvgcs monitor --foxglove` on a real SITL's MAVLink: the
topics built from MAVLink alone, checked with the `mcap` reader and a Foxglove protocol client."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest
from mcap.reader import make_reader

from gcs_tools.cli import main as uvgcs
from gcs_tools.logs.foxglove_topics import EVENTS, MAVLINK, PLAN, STATE, TOPICS
from tests.support.foxglove_client import depth_errors_m, foxglove_client, tlog_frames, watch_dive
from tests.support.ground_station import Gcs


@pytest.fixture(scope="module")
def dive_tlog(running, tmp_path_factory):
    """A tlog of a short dive to 2 m, the SITL stopped cleanly."""
    path = tmp_path_factory.mktemp("dive") / "dive.tlog"
    with running(speedup=10.0, tlog=path) as sitl:
        gcs = Gcs(sitl)
        gcs.dive(2.0)
        gcs.wait("GLOBAL_POSITION_INT", lambda m: m.relative_alt < -1000, timeout=30.0)
    return path


def read_mcap(path) -> dict[str, list]:
    with open(path, "rb") as f:
        return {t: list(ms) for t, ms in _by_topic(make_reader(f))}


def _by_topic(reader):
    out: dict[str, list] = {}
    for _, channel, message in reader.iter_messages(log_time_order=False):
        out.setdefault(channel.topic, []).append(message)
    return out.items()


def test_a_tlog_converted_to_mcap_holds_the_same_frames_and_the_topics(dive_tlog, tmp_path, capsys):
    out = tmp_path / "dive.mcap"
    assert uvgcs(["log", str(dive_tlog), "--mcap", str(out)]) == 0
    frames = tlog_frames(dive_tlog)
    assert f"mcap: {out} ({len(frames)} frames)" in capsys.readouterr().out
    topics = read_mcap(out)
    assert set(topics) == {*TOPICS, MAVLINK}
    assert [m.data for m in topics[MAVLINK]] == [f for _, f in frames]
    assert [m.log_time for m in topics[MAVLINK]] == [round(t * 1e9) for t, _ in frames]
    states = [json.loads(m.data) for m in topics[STATE]]
    assert max(s["depth_m"] for s in states) > 1.0 and states[-1]["mode"] == "GUIDED" and states[-1]["armed"]
    assert all(s["thrust_n"] is not None and s["s_mps"] is not None for s in states[-10:])
    assert 2.0 in [json.loads(m.data)["target_depth_m"] for m in topics[PLAN]]
    assert {"arm", "mode", "statustext"} <= {json.loads(m.data)["type"] for m in topics[EVENTS]}


def test_uvgcs_log_reads_an_mcap_as_it_reads_the_tlog(dive_tlog, tmp_path, capsys):
    out = tmp_path / "dive.mcap"
    assert uvgcs(["log", str(dive_tlog), "--mcap", str(out)]) == 0
    capsys.readouterr()
    assert uvgcs(["log", str(dive_tlog), "--json"]) == 0
    from_tlog = json.loads(capsys.readouterr().out)
    assert uvgcs(["log", str(out), "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == from_tlog and from_tlog["max_depth_m"] > 1.0


def test_uvgcs_log_mcap_to_an_unwritable_place_is_one_line(dive_tlog, tmp_path, capsys):
    assert uvgcs(["log", str(dive_tlog), "--mcap", str(tmp_path / "no" / "such" / "x.mcap")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("uvgcs: error: ") and "cannot write the MCAP file" in err and "\n" not in err


def test_uvgcs_monitor_serves_the_vehicle_to_foxglove(running, spawn):
    with running(speedup=10.0) as sitl:
        monitor = spawn([sys.executable, "-m", "gcs_tools.cli", "monitor", "--connect", sitl.mavlink_url, "--foxglove",
                         "0", "--interval", "1"], stdout=subprocess.DEVNULL,
                        env={**os.environ, "PYTHONUNBUFFERED": "1"})
        try:
            line = monitor.stderr.readline()
            assert line.startswith("uvgcs: Foxglove server on ws://127.0.0.1:"), line
            with foxglove_client(line.split(" on ", 1)[1].strip()) as client:
                assert set(client.channels) == set(TOPICS)
                client.subscribe(STATE, EVENTS)
                positions = watch_dive(client, Gcs(sitl), 3.0)
        finally:
            monitor.terminate()
            monitor.wait(10.0)
    states = client.messages(STATE)
    errors = depth_errors_m(states, positions)
    assert len(errors) >= 5 and max(errors) <= 0.003, errors
    assert {"arm", "mode"} <= {e["type"] for e in client.messages(EVENTS)}
