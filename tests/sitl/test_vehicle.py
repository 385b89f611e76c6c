"""`uvsitl run` as a ground station sees it: real loopback UDP, raw pymavlink; the vehicle from the session's fleet
(fleet_running, the same vehicle without a process each) where the test is not about the process (its signals, exit
code, stdout)."""

from __future__ import annotations

import json
import math
import re
import signal
import socket
import time
from collections.abc import Iterator

import numpy as np
import pytest
from pymavlink import mavutil

from firmware_sim.control.planner import plan
from gcs_tools.simulator.fleet import FleetVehicle
from tests.support.ground_station import ALT_HOLD, AUTO, GUIDED, SURFACE, Gcs, mavlink2, waypoints
from uvsitl.cli import main
from uvsitl.config import load_config

M = mavlink2


@pytest.fixture(scope="module")
def sitl(fleet_running) -> Iterator[FleetVehicle]:
    """The module's shared vehicle, for the tests that leave it disarmed at the surface; a clean stop asserted."""
    with fleet_running(speedup=10) as process:
        yield process


@pytest.fixture
def gcs(sitl):
    """A ground station on the module's shared `sitl`; the tests that take it leave the vehicle disarmed at the
    surface."""
    with Gcs(sitl) as g:
        yield g


def planned_dive_s(config, depth_m: float) -> float:
    return plan(0.0, 0.0, depth_m, config.vehicle(), config.thrust(), config.planner()).t_end


def test_ready_line_names_the_endpoints(sitl):
    assert sitl.ready["sysid"] == "1"
    assert sitl.ready["mavlink"].startswith("udp:127.0.0.1:") and not sitl.ready["mavlink"].endswith(":0")
    assert sitl.ready["out"] == "none" and sitl.ready["zenoh"] == "off" and sitl.ready["speedup"] == "10"


def test_heartbeat_is_ardusubs_and_mode_names_show(gcs):
    hb = gcs.hb
    assert hb.type == M.MAV_TYPE_SUBMARINE and hb.autopilot == M.MAV_AUTOPILOT_ARDUPILOTMEGA
    assert hb.base_mode & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert not hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
    assert hb.system_status == M.MAV_STATE_STANDBY
    assert hb.get_srcSystem() == 1 and hb.get_srcComponent() == 1
    for mode, name in ((ALT_HOLD, "ALT_HOLD"), (GUIDED, "GUIDED")):
        gcs.set_mode(mode)
        gcs.wait("HEARTBEAT", lambda m: m.custom_mode == mode)
        assert gcs.conn.flightmode == name


def test_parameter_list_is_complete_and_consistent(gcs):
    gcs.send(M.MAVLink_param_request_list_message(1, 1))
    first = gcs.wait("PARAM_VALUE")
    count = first.param_count
    seen = {first.param_index: first}
    deadline = time.monotonic() + 10
    while len(seen) < count and time.monotonic() < deadline:
        for msg in gcs.collect(0.2, ["PARAM_VALUE"]):
            assert msg.param_count == count
            seen[msg.param_index] = msg
    assert sorted(seen) == list(range(count))
    names = {m.param_id for m in seen.values()}
    assert len(names) == count
    assert {"SYSID_THISMAV", "FS_GCS_ENABLE", "FS_GCS_TIMEOUT", "SMC_LAMBDA", "EET_U2", "THR_MAX"} <= names
    assert any(n.startswith("SR0_") for n in names)
    by_index = {m.param_index: m for m in seen.values()}
    probe = by_index[count // 2]
    gcs.send(M.MAVLink_param_request_read_message(1, 1, b"", probe.param_index))
    assert gcs.wait("PARAM_VALUE", lambda m: m.param_index == probe.param_index).param_id == probe.param_id
    gcs.send(M.MAVLink_param_request_read_message(1, 1, probe.param_id.encode(), -1))
    got = gcs.wait("PARAM_VALUE", lambda m: m.param_id == probe.param_id)
    assert got.param_index == probe.param_index and got.param_value == probe.param_value


def test_refusals_change_nothing(gcs):
    """Refused goals say why and change nothing: disarmed, at lat/lon 0,0 (ArduSub's "here", which it refuses),
    NaN, deeper than FS_DEPTH_MAX; an unknown command is UNSUPPORTED."""
    gcs.set_mode(GUIDED)
    gcs.goto_depth(5.0)  # disarmed
    gcs.wait_text(lambda text: text == "Depth goal refused: disarmed")
    ack = gcs.command(M.MAV_CMD_DO_REPOSITION, -1, 0, 0, 0, 0, 0, -5.0)
    assert ack.result == M.MAV_RESULT_DENIED
    here = gcs.wait("GLOBAL_POSITION_INT")
    gcs.arm()
    for depth in (math.nan, 5000.0):
        ack = gcs.command(M.MAV_CMD_DO_REPOSITION, -1, 0, 0, 0, here.lat / 1e7, here.lon / 1e7, -depth)
        assert ack.result == M.MAV_RESULT_DENIED
    gcs.goto_depth(math.nan)
    gcs.goto_depth(5000.0)
    gcs.wait_text(lambda text: text == "Depth goal refused: not a finite depth")
    gcs.wait_text(lambda text: text.startswith("Depth goal refused: 5000 m is deeper than"))
    ack = gcs.command(M.MAV_CMD_NAV_TAKEOFF)
    assert ack.result == M.MAV_RESULT_UNSUPPORTED
    assert gcs.depth_m() < 0.05
    target = gcs.wait("POSITION_TARGET_GLOBAL_INT")
    assert -target.alt < 0.05
    ack = gcs.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 0)
    assert ack.result == M.MAV_RESULT_ACCEPTED


def test_two_ground_stations_are_both_answered_and_streamed(sitl):
    with Gcs(sitl, sysid=255) as a, Gcs(sitl, sysid=254) as b:
        for g in (a, b):
            g.wait("GLOBAL_POSITION_INT")
            g.send(M.MAVLink_command_long_message(1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0,
                                                  M.MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0, 0, 0, 0, 0, 0))
        for g in (a, b):
            assert g.wait("COMMAND_ACK", lambda m: m.command == M.MAV_CMD_REQUEST_MESSAGE).result == M.MAV_RESULT_ACCEPTED
            g.wait("AUTOPILOT_VERSION")


def test_a_station_listening_on_the_out_target_gets_streams_and_answers_there(uvsitl_fleet):
    """QGroundControl's way: listen on 14550-style port, reply from it; one link, no duplicates."""
    listener = mavutil.mavlink_connection("udpin:127.0.0.1:0", source_system=255, source_component=190,
                                          dialect="ardupilotmega")
    port = listener.port.getsockname()[1]
    with uvsitl_fleet.add(["--mavlink-out", f"udp:127.0.0.1:{port}"], speedup=10) as process:
        assert process.ready["out"] == f"udp:127.0.0.1:{port}"
        hb = listener.recv_match(type="HEARTBEAT", blocking=True, timeout=10)
        assert hb is not None and hb.get_srcSystem() == 1
        with Gcs(listener) as gcs:
            ack = gcs.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
            assert ack.result == M.MAV_RESULT_ACCEPTED
            frames = gcs.collect(1.0)
            assert any(m.get_type() == "HEARTBEAT" for m in frames)
            seqs = [m.get_seq() for m in frames if m.get_srcSystem() == 1]
            assert seqs and all(a != b for a, b in zip(seqs, seqs[1:]))  # each frame once: target and station are one link


def test_param_set_is_checked_and_survives_a_restart(fleet_running, tmp_path):
    path = tmp_path / "vehicle.params"
    with fleet_running("--params-file", str(path)) as sitl, Gcs(sitl) as gcs:  # stopped by SIGINT, which saves
        assert gcs.set_param("SMC_LAMBDA", 4.0) == 4.0
        assert gcs.set_param("SMC_LAMBDA", math.nan) == 4.0
    with fleet_running("--params-file", str(path)) as sitl, Gcs(sitl) as gcs:
        assert gcs.read_param("SMC_LAMBDA") == 4.0


def test_failsafe_streams_and_autopilot_settings_reach_the_firmware(fleet_running):
    overrides = {"failsafe.gcs_enable": ("FS_GCS_ENABLE", 3), "failsafe.gcs_timeout": ("FS_GCS_TIMEOUT", 42.0),
                 "streams.extra1": ("SR0_EXTRA1", 7), "autopilot.surface_depth": ("SURFACE_DEPTH", -30.0)}
    values = {"autopilot.surface_depth": 0.3}  # m in the config, cm (negative) in the parameter
    args = [arg for key, (_, value) in overrides.items() for arg in ("--set", f"{key}={values.get(key, value):g}")]
    with fleet_running(*args) as sitl, Gcs(sitl) as gcs:
        for name, value in overrides.values():
            assert gcs.read_param(name) == pytest.approx(value)


def test_a_corrupt_params_file_is_kept_aside(fleet_running, tmp_path):
    path = tmp_path / "vehicle.params"
    path.write_text("{ this is not json")
    with fleet_running("--params-file", str(path)) as sitl, Gcs(sitl) as gcs:
        gcs.read_param("SMC_LAMBDA")
        assert any("kept as vehicle.params.bad" in line for line in sitl.output)
    assert (tmp_path / "vehicle.params.bad").read_text() == "{ this is not json"


def test_a_12_m_dive_at_speedup_20_arrives_on_plan_holds_and_takes_a_fraction_of_the_wall_time(fleet_running, config):
    """On the ideal thrusters, whose hold is exact (with the T200s' dead band it is off by ~2 cm:
    tests/world/test_propulsion.py)."""
    planned = planned_dive_s(config, 12.0)
    with fleet_running("--set", "thrusters.ideal=true", speedup=20) as sitl, Gcs(sitl) as gcs:
        gcs.dive(12.0, position_hz=50.0)
        began = time.monotonic()
        arrival = None
        while arrival is None:
            m = gcs.wait("GLOBAL_POSITION_INT")
            if abs(-m.relative_alt / 1000.0 - 12.0) < 0.02:
                arrival = m.time_boot_ms / 1000.0
            assert time.monotonic() - began < planned, "no arrival within the planned time in wall seconds"
        wall = time.monotonic() - began
        # the plan's start from the vehicle's own words, not the last surface sample read: a host that stalls the
        # ground station between arming and the goal lets the vehicle leave the surface before any is read
        plans = [p for p in (re.fullmatch(r"Plan 12\.00 m: arrive in ([\d.]+) s at t=([\d.]+)", text)
                             for text in gcs.texts) if p]
        assert plans, gcs.texts
        duration_s, end_s = (float(x) for x in plans[-1].groups())
        assert planned - 1.0 < duration_s < planned + 1.0
        assert planned - 1.0 < arrival - (end_s - duration_s) < planned + 1.0
        assert wall < planned / 3
        hold = [-m.relative_alt / 1000.0 for m in gcs.collect(0.5, ["GLOBAL_POSITION_INT"])]
        assert len(hold) > 50 and max(abs(d - 12.0) for d in hold) < 0.02


def test_a_new_goal_mid_dive_replans(fleet_running):
    with fleet_running(speedup=20) as sitl, Gcs(sitl) as gcs:
        gcs.dive(12.0, position_hz=50.0)
        gcs.wait("GLOBAL_POSITION_INT", lambda m: m.relative_alt < -2500, timeout=30)
        gcs.goto_depth(8.0)
        gcs.wait("POSITION_TARGET_GLOBAL_INT", lambda m: abs(m.alt + 8.0) < 0.5, timeout=10)
        depths = []
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and not (len(depths) > 50 and all(abs(d - 8.0) < 0.02 for d in depths[-50:])):
            depths.append(-gcs.wait("GLOBAL_POSITION_INT").relative_alt / 1000.0)
        assert all(abs(d - 8.0) < 0.02 for d in depths[-50:])
        assert max(depths) < 8.1
        gcs.wait_text(lambda text: "8.0" in text)  # the replan's, among every STATUSTEXT since connecting


def test_gcs_loss_triggers_the_configured_failsafe(fleet_running):
    with fleet_running(speedup=20) as sitl, Gcs(sitl) as gcs:
        assert gcs.set_param("FS_GCS_ENABLE", 4) == 4
        gcs.dive(3.0, position_hz=50.0, patient=False)
        gcs.wait("GLOBAL_POSITION_INT", lambda m: m.relative_alt < -1000, timeout=30)
        gcs.heartbeats.clear()
        hb = gcs.wait("HEARTBEAT", lambda m: m.custom_mode == SURFACE, timeout=10)
        assert hb.system_status == M.MAV_STATE_CRITICAL
        gcs.wait("GLOBAL_POSITION_INT", lambda m: m.relative_alt > -100, timeout=30)


def test_a_mission_of_three_depths_runs_in_auto_and_survives_a_restart(fleet_running, tmp_path):
    path = tmp_path / "vehicle.params"
    depths = [3.0, 6.0, 4.0]
    with fleet_running("--params-file", str(path)) as sitl, Gcs(sitl) as gcs:
        gcs.upload_mission(waypoints(depths, hold_s=1.0))
    with fleet_running("--params-file", str(path)) as sitl, Gcs(sitl) as gcs:
        assert gcs.mission_count() == len(depths) + 1
        gcs.stream(M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 20)
        gcs.patient()
        gcs.arm()
        ack = gcs.command(M.MAV_CMD_MISSION_START)
        assert ack.result == M.MAV_RESULT_ACCEPTED
        gcs.wait("HEARTBEAT", lambda m: m.custom_mode == AUTO)
        reached, depth = [], 0.0
        deadline = time.monotonic() + 30
        while len(reached) < len(depths) and time.monotonic() < deadline:
            m = gcs.wait(["MISSION_ITEM_REACHED", "GLOBAL_POSITION_INT"])
            if m.get_type() == "GLOBAL_POSITION_INT":
                depth = -m.relative_alt / 1000.0
            elif m.seq not in [s for s, _ in reached]:
                reached.append((m.seq, depth))
        assert [s for s, _ in reached] == [1, 2, 3]
        for (_, at), want in zip(reached, depths):
            assert abs(at - want) < 0.15


def test_a_speedup_it_cannot_hold_is_reported(fleet_running):
    with fleet_running("--set", "sitl.report_interval_s=0.5", speedup=1e6) as sitl, Gcs(sitl) as gcs:
        gcs.wait("STATUSTEXT", lambda m: m.text.startswith("SITL slow:") and "of 1e+06x" in m.text, timeout=10)
    assert any("SITL slow:" in line for line in sitl.output)


def read_tlog_frames(path):
    """Every (timestamp, message) of a tlog, checking that the frames tile the file exactly."""
    data = path.read_bytes()
    parser = M.MAVLink(None)
    out, i = [], 0
    while i < len(data):
        stamp = int.from_bytes(data[i:i + 8], "big")
        magic, length = data[i + 8], data[i + 9]
        size = (10 + length + 2 + (13 if data[i + 10] & 1 else 0)) if magic == 0xFD else 6 + length + 2
        msg = parser.decode(bytearray(data[i + 8:i + 8 + size]))
        out.append((stamp, msg))
        i += 8 + size
    assert i == len(data)
    return out


def test_sigterm_stops_cleanly_with_a_complete_tlog(running, tmp_path):
    path = tmp_path / "run.tlog"
    with running(tlog=path) as sitl:
        with Gcs(sitl) as gcs:
            gcs.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
            gcs.collect(0.3)
        sitl._proc.send_signal(signal.SIGTERM)
        assert sitl._proc.wait(timeout=30) == 0
    frames = read_tlog_frames(path)
    assert {1, 255} <= {msg.get_srcSystem() for _, msg in frames}
    assert any(msg.get_type() == "COMMAND_ACK" for _, msg in frames)
    log = mavutil.mavlink_connection(str(path))
    assert sum(1 for _ in iter(lambda: log.recv_msg(), None)) == len(frames)


def test_duration_runs_that_many_simulated_seconds_and_exits_0(uvsitl):
    out = uvsitl("run", "--mavlink-listen", "udp:127.0.0.1:0", "--mavlink-out", "none", "--no-zenoh", "--speedup",
                 "max", "--duration", "5", timeout_s=60)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert len(lines) == 1 and lines[0].startswith("uvsitl ready:")
    assert "stopped at t=5.000 s" in out.stderr


def test_a_bad_value_of_ardusubs_depth_controller_is_refused_in_one_line_with_exit_2(uvsitl):
    out = uvsitl("run", "--mavlink-listen", "udp:127.0.0.1:0", "--mavlink-out", "none", "--no-zenoh", "--duration",
                 "1", "--set", "controller.kind=ardusub", "--set", "psc.posz_p=-1", timeout_s=60)
    assert out.returncode == 2 and out.stdout == "" and out.stderr.splitlines()[-1] == (  # after a first compile's
        "uvsitl: error: --set psc.posz_p: 'psc.posz_p' must be in [0, 100000] (PSC_POSZ_P), got -1.0")  # note, if any
    assert "Traceback" not in out.stderr


def run_with_summary(uvsitl, tmp_path, speedup: str, station: socket.socket) -> tuple[dict, str]:
    path = tmp_path / "summary.json"
    out = uvsitl("run", "--mavlink-listen", "udp:127.0.0.1:0", "--mavlink-out",
                 f"udp:127.0.0.1:{station.getsockname()[1]}", "--no-zenoh", "--speedup", speedup, "--duration", "2",
                 "--summary-json", path, timeout_s=60)
    assert out.returncode == 0, out.stderr
    return json.loads(path.read_text()), out.stderr


def test_summary_json_has_the_summary_lines_figures_and_every_ticks_lateness(uvsitl, tmp_path):
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as station:
        station.bind(("127.0.0.1", 0))
        paced, paced_err = run_with_summary(uvsitl, tmp_path, "20", station)
        flat_out, _ = run_with_summary(uvsitl, tmp_path, "max", station)
    assert paced["exit_code"] == 0 and paced["simulated_s"] == 2.0 and paced["speedup"] == 20.0
    late, frames = paced["lateness"], paced["frames"]
    assert late["ticks"] == 2 * 400 + 1 == sum(n for _, n in late["histogram"])  # ticks at 0, 2.5 ms, ..., 2 s
    ranked = np.cumsum([n for _, n in late["histogram"]])
    p50_bin = late["histogram"][int(np.searchsorted(ranked, late["ticks"] / 2))][0]
    assert late["p50_ms"] == pytest.approx(min(p50_bin + late["bin_ms"], late["max_ms"]))
    assert late["histogram"][-1][0] <= late["max_ms"]
    assert (f"p99 {late['p99_ms']:.3f} ms, max {late['max_ms']:.3f} ms; deadline misses "
            f"{late['deadline_misses']} of {late['ticks']}") in paced_err
    assert frames["sent"] > 0 and f"sent {frames['sent']} in {frames['datagrams_sent']} datagrams" in paced_err
    assert flat_out["lateness"] is None and flat_out["speedup"] is None and flat_out["simulated_s"] == 2.0


def test_at_speedup_max_a_reply_never_overtakes_the_telemetry_before_it(fleet_running):
    """A TIMESYNC reply carries the simulated time it was handled at: nothing stamped earlier may follow it.
    The station only stores datagrams and decodes them afterwards, so it keeps up with the flood even on a
    loaded machine (a decoding station falls behind and loses datagrams, which says nothing of order)."""
    with fleet_running("--speedup", "max", "--set", "failsafe.gcs_enable=0") as sitl:
        host, _, port = sitl.ready["mavlink"].partition(":")[2].rpartition(":")
        vehicle, packer = (host, int(port)), M.MAVLink(None, srcSystem=255, srcComponent=190)
        station = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        station.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
        station.bind(("127.0.0.1", 0))
        station.settimeout(0.01)
        reader, stamps_ms, replies, request = M.MAVLink(None), [], 0, 0
        deadline = time.monotonic() + 60.0
        with station:
            while replies < 20 and time.monotonic() < deadline:
                datagrams = []
                for _ in range(20):  # a request every 50 ms (wall), the datagrams decoded after the round
                    request += 1
                    station.sendto(M.MAVLink_timesync_message(0, request).pack(packer), vehicle)
                    until = time.monotonic() + 0.05
                    while time.monotonic() < until:
                        try:
                            datagrams.append(station.recv(65535))
                        except TimeoutError:
                            pass
                for m in (m for d in datagrams for m in reader.parse_buffer(d) or []):
                    if m.get_type() in ("ATTITUDE", "SYSTEM_TIME", "GLOBAL_POSITION_INT"):
                        stamps_ms.append(m.time_boot_ms)
                    elif m.get_type() == "TIMESYNC" and m.tc1 != 0:
                        stamps_ms.append(m.tc1 // 1_000_000)
                        replies += 1
    assert replies >= 20 and len(stamps_ms) > 100
    assert stamps_ms == sorted(stamps_ms)  # what is lost while a round is decoded leaves the rest in order


def test_at_speedup_max_every_streamed_frame_arrives_including_the_last_before_exit(uvsitl):
    station = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    station.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
    station.bind(("127.0.0.1", 0))
    station.settimeout(5.0)
    seconds = 20
    out = uvsitl("run", "--mavlink-listen", "udp:127.0.0.1:0", "--mavlink-out",
                 f"udp:127.0.0.1:{station.getsockname()[1]}", "--no-zenoh", "--speedup", "max", "--duration", seconds,
                 timeout_s=60)
    assert out.returncode == 0, out.stderr
    reader, times_ms = M.MAVLink(None), []
    station.settimeout(0.5)
    try:
        while True:
            times_ms += [m.time_boot_ms for m in reader.parse_buffer(station.recv(65535)) or []
                         if m.get_type() == "SYSTEM_TIME"]
    except TimeoutError:
        pass
    station.close()
    assert times_ms == sorted(times_ms)
    hz = load_config()["streams"]["extra3"]  # SR0_EXTRA3: SYSTEM_TIME's group, in simulated time from t = 0
    assert len(times_ms) == round(hz * seconds) + 1  # none lost
    assert times_ms[-1] == seconds * 1000  # the frames queued by the last tick were sent before the exit


@pytest.mark.parametrize("args, says", [
    (["--speedup", "-3"], "--speedup"),
    (["--speedup", "fast"], "--speedup"),
    (["--mavlink-listen", "tcp:127.0.0.1:1"], "udp:HOST:PORT"),
    (["--mavlink-out", "udp:127.0.0.1:99999"], "udp:HOST:PORT"),
    (["--mavlink-out", "none", "--mavlink-out", "udp:127.0.0.1:5"], "none"),
    (["--sysid", "300"], "--sysid"),
    (["--instance", "-1"], "--instance"),
    (["--instance", "7000"], "--instance"),
    (["--duration", "nan"], "--duration"),
    (["--tlog", "/nonexistent/dir/x.tlog"], "tlog"),
    (["--params-file", "/nonexistent/dir/p.json"], "params"),
    (["--params-file", "/tmp"], "is a directory"),
    (["--summary-json", "/nonexistent/dir/s.json"], "--summary-json /nonexistent/dir/s.json: directory"),
    (["--set", "sitl.physics_hz=0"], "sitl.physics_hz"),
])
def test_bad_options_are_one_line_and_exit_2(args, says, capsys):
    base = ["--mavlink-listen", "udp:127.0.0.1:0", "--no-zenoh"]
    if "--mavlink-out" not in args:
        base += ["--mavlink-out", "none"]
    assert main(["run", *base, *args]) == 2
    out = capsys.readouterr()
    lines = out.err.strip().splitlines()
    assert len(lines) == 1 and says in lines[0], out.err
    assert "uvsitl ready:" not in out.out


def test_a_taken_port_is_exit_2(sitl, capsys):
    assert main(["run", "--mavlink-listen", sitl.ready["mavlink"], "--mavlink-out", "none", "--no-zenoh"]) == 2
    assert "cannot listen" in capsys.readouterr().err
