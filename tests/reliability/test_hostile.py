"""One bad input, on the real process: a JSON sample the decoder once died on, a 4 MB raw sample, a params
file with a 400-digit value, read-only or full of unknown names, a mission or configuration with a 400-digit
number or an alias bomb. Each is a counted drop or one line (exit 2 for the CLIs), and the vehicle goes on
(or runs on defaults)."""

from __future__ import annotations

import pytest

import json
import socket
import stat
import subprocess
import sys
import time

import zenoh

from gcs_tools.client import mavlink_json
from uvsitl.links.mavlink_frames import BAD_RUN_LIMIT
from gcs_tools.simulator.launcher import SitlProcess
from gcs_tools.client.zenoh_keys import MavlinkKeys
from tests.support.hostile_inputs import (
    HUGE,
    LONE_SURROGATE,
    PARAM_REQUEST,
    RAW_GARBAGE,
    REQUEST_VERSION,
    billion_laughs,
    json_sample,
)
from tests.support.ground_station import Gcs, running
from tests.support.reliability_rig import udp_address
from tests.support.waiting import WAIT_S, wait_until
from tests.support.zenoh_peers import free_endpoint, peer_session, subscribe

pytestmark = pytest.mark.sitl  # every test here starts `uvsitl run` or a CLI of its own

KEYS = MavlinkKeys()
MAX_DATAGRAM = 65_507  # bytes, the largest UDP datagram over IPv4
MAX_HEARTBEAT_GAP_S = 2.0  # wall s at speedup 1: the heartbeat's 1 s period, and as long again for a loaded machine


def zenoh_vehicle(speedup: float) -> SitlProcess:
    return SitlProcess(args=["--zenoh-listen", free_endpoint(), "--zenoh-mavlink"], speedup=speedup, zenoh=True)


def publisher(session: zenoh.Session, key: str) -> zenoh.Publisher:
    pub = session.declare_publisher(key, congestion_control=zenoh.CongestionControl.BLOCK)
    assert wait_until(lambda: pub.matching_status.matching)
    return pub


def heartbeat_gaps(gcs: Gcs, since_s: float, for_s: float) -> list[float]:
    """The wall-clock gaps (s) between the vehicle's heartbeats from since_s (monotonic s) for for_s."""
    beats = [since_s]
    while time.monotonic() - since_s < for_s:
        hb = gcs.conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.2)
        if hb is not None and hb.get_srcSystem() == gcs.target:
            beats.append(time.monotonic())
    beats.append(time.monotonic())
    return [b - a for a, b in zip(beats, beats[1:])]


def assert_paced_through(gcs: Gcs, send) -> None:
    """send() the hostile input once the vehicle beats; its heartbeat keeps its pace for 5 s after, and it still
    answers a parameter read."""
    gcs.wait("HEARTBEAT", lambda m: m.get_srcSystem() == gcs.target)
    sent_s = time.monotonic()
    send()
    gaps = heartbeat_gaps(gcs, sent_s, 5.0)
    assert max(gaps) < MAX_HEARTBEAT_GAP_S, gaps
    assert gcs.read_param("SMC_LAMBDA") > 0


def test_json_samples_the_decoder_once_died_on_are_counted_and_the_vehicle_answers():
    hostile = [json_sample(PARAM_REQUEST, param_id=LONE_SURROGATE), json_sample(REQUEST_VERSION, param1=HUGE),
               json_sample(REQUEST_VERSION, target_system=HUGE), json_sample(REQUEST_VERSION, param1=-HUGE)]
    proc = zenoh_vehicle(speedup=5.0).start()
    try:
        with peer_session(connect=[proc.ready["zenoh"]]) as session:
            out = subscribe(session, KEYS.json_out)
            json_in = publisher(session, KEYS.json_in)
            for sample in hostile * 5:
                json_in.put(sample)
            json_in.put(mavlink_json.encode(REQUEST_VERSION, 255, 190, 0))
            out.wait_for(lambda s: any(json.loads(p)["message"]["type"] == "AUTOPILOT_VERSION" for _, _, p, _ in s))
            with Gcs(proc) as gcs:
                assert gcs.read_param("SMC_LAMBDA") > 0
    finally:
        assert proc.stop() == 0, list(proc.output)[-5:]
    assert proc.figures["frames"]["dropped_by_reason"]["json"] == 5 * len(hostile)


def test_a_4_mb_raw_sample_is_dropped_unread_and_the_heartbeat_keeps_its_pace():
    proc = zenoh_vehicle(speedup=1.0).start()
    try:
        with peer_session(connect=[proc.ready["zenoh"]]) as session, Gcs(proc) as gcs:
            raw_in = publisher(session, KEYS.raw_in)
            assert_paced_through(gcs, lambda: raw_in.put(RAW_GARBAGE * (2 << 20)))
    finally:
        assert proc.stop() == 0, list(proc.output)[-5:]
    drops = proc.figures["frames"]["dropped_by_reason"]
    assert drops == {"oversize": 1}, drops  # not one byte of it parsed


def test_a_burst_of_64_largest_junk_datagrams_is_dropped_after_a_few_frames_each_and_the_heartbeat_keeps_its_pace():
    junk = RAW_GARBAGE * (MAX_DATAGRAM // len(RAW_GARBAGE))
    proc = SitlProcess(speedup=1.0).start()
    try:
        with Gcs(proc) as gcs, socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            def burst() -> None:
                for _ in range(64):
                    sock.sendto(junk, udp_address(proc.ready["mavlink"]))
            assert_paced_through(gcs, burst)
    finally:
        assert proc.stop() == 0, list(proc.output)[-5:]
    drops = proc.figures["frames"]["dropped_by_reason"]
    assert drops["garbage"] == 64 and drops["crc"] == 64 * BAD_RUN_LIMIT, drops


def params_file_text(**params: object) -> str:
    return json.dumps({"format": "uvsitl-params", "version": 1, "params": params, "mission": []})


def lines_about(output, path) -> list[str]:
    return [line for line in output if str(path) in line]


def test_a_params_file_with_a_400_digit_value_is_set_aside_in_one_line_and_the_vehicle_runs_on_defaults(tmp_path,
                                                                                                        config):
    path = tmp_path / "vehicle.params"
    path.write_text(params_file_text(SMC_LAMBDA=HUGE))
    with running("--params-file", str(path)) as sitl, Gcs(sitl) as gcs:
        assert gcs.read_param("SMC_LAMBDA") == config.controller().lam
    assert not any("Traceback" in line for line in sitl.output)
    told = lines_about(sitl.output, path)
    assert len(told) == 1 and "finite numbers" in told[0] and "vehicle.params.bad" in told[0], told
    assert (tmp_path / "vehicle.params.bad").read_text() == params_file_text(SMC_LAMBDA=HUGE)


def test_a_read_only_params_file_is_used_said_once_and_left_alone(tmp_path):
    path = tmp_path / "vehicle.params"
    path.write_text(params_file_text(SMC_LAMBDA=4.0))
    path.chmod(0o444)
    before = path.read_bytes()
    with running("--params-file", str(path)) as sitl, Gcs(sitl) as gcs:
        assert gcs.read_param("SMC_LAMBDA") == 4.0
        assert gcs.set_param("SMC_LAMBDA", 3.0) == 3.0
    told = lines_about(sitl.output, path)
    assert len(told) == 1 and "read-only" in told[0], told
    assert path.read_bytes() == before and stat.S_IMODE(path.stat().st_mode) == 0o444
    assert sorted(p.name for p in tmp_path.iterdir()) == ["vehicle.params"]


def test_unknown_names_in_a_params_file_are_one_line_and_a_huge_file_is_set_aside_unread(tmp_path):
    path = tmp_path / "vehicle.params"
    path.write_text(params_file_text(SMC_LAMBDA=4.0, **{f"NOPE_{i:05d}": 1.0 for i in range(20_000)}))
    with running("--params-file", str(path)) as sitl, Gcs(sitl) as gcs:
        assert gcs.read_param("SMC_LAMBDA") == 4.0
        gcs.wait_text(lambda text: text.startswith("Param ignored: 20000 unknown"))
    told = lines_about(sitl.output, path)
    assert len(told) == 1 and "20000 unknown parameters: NOPE_00000, NOPE_00001, NOPE_00002, ..." in told[0], told
    huge = params_file_text(**{f"NOPE_{i:07d}": 1.0 for i in range(1_400_000)})  # 29 MB
    path.write_text(huge)
    with running("--params-file", str(path)) as sitl, Gcs(sitl) as gcs:
        assert gcs.read_param("SMC_LAMBDA") > 0
    told = lines_about(sitl.output, path)
    assert len(told) == 1 and "larger than" in told[0], told
    assert (tmp_path / "vehicle.params.bad").stat().st_size == len(huge)


def cli(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", *argv], capture_output=True, text=True, timeout=WAIT_S * 6)


def test_a_mission_with_a_400_digit_depth_or_an_alias_bomb_is_exit_2_in_one_line(tmp_path):
    cases = {"huge.yaml": (f"- depth: {HUGE}\n", ":1: step 1, key 'depth': must be a number >= 0 m"),
             "laughs.yaml": (f"- depth: 5\n  hold: {billion_laughs()}\n", ":2: not valid YAML: anchors and aliases")}
    for name, (text, message) in cases.items():
        path = tmp_path / name
        path.write_text(text)
        started = time.monotonic()
        done = cli("gcs_tools.cli", "mission", str(path), "--wait", "1")
        assert done.returncode == 2 and done.stdout == ""
        assert done.stderr.startswith(f"uvgcs: error: {path}{message}") and done.stderr.count("\n") == 1, done.stderr
        assert time.monotonic() - started < WAIT_S * 3  # the bomb is refused, not expanded


def test_a_configuration_with_a_400_digit_value_or_an_alias_bomb_is_exit_2_in_one_line(tmp_path):
    huge, laughs = tmp_path / "huge.yaml", tmp_path / "laughs.yaml"
    huge.write_text(f"vehicle:\n  A: {HUGE}\n")
    laughs.write_text(f"vehicle:\n  A: {billion_laughs()}\n")
    cases = [(["--config", str(huge)], f"{huge}:2: 'vehicle.A' must be finite"),
             (["--config", str(laughs)], f"{laughs}:2: not valid YAML (anchors and aliases"),
             (["--set", f"vehicle.A={HUGE}"], "--set vehicle.A: 'vehicle.A' must be finite"),
             (["--set", f"vehicle.A={billion_laughs()}"], "--set vehicle.A: 'vehicle.A' must be float")]
    for args, message in cases:
        done = cli("uvsitl.cli", "run", "--no-zenoh", "--mavlink-listen", "udp:127.0.0.1:0", "--mavlink-out", "none",
                   "--duration", "1", *args)
        assert done.returncode == 2 and done.stdout == ""
        assert done.stderr.startswith(f"uvsitl: error: {message}") and done.stderr.count("\n") == 1, done.stderr
