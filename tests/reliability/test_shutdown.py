"""Nothing lost: signals at any moment, a loop crash, bad params files and restarts, on the real process."""

import importlib
import json
import random
import shutil
import signal
import socket
import time

import pytest
from pymavlink import mavutil

from tests.support.ground_station import Gcs, SitlProcess, waypoints
from tests.support.ground_station import mavlink2 as M
from tests.support.reliability_rig import Flood, hostile_datagrams, udp_address
from uvsitl.cli import main
from uvsitl.sitl.crash_hook import ENV

pytestmark = pytest.mark.sitl  # the tests signal, crash and restart `uvsitl run` processes


def tlog_messages(path) -> list:
    """Every message pymavlink reads back from a tlog (mavutil, as MAVExplorer opens it)."""
    log = mavutil.mavlink_connection(str(path), dialect="ardupilotmega")
    return list(iter(log.recv_msg, None))


def tlog_is_complete(path) -> bool:
    """True when the tlog is whole frames only: 8-byte stamp + one MAVLink frame each, up to the last byte."""
    data, i, n = path.read_bytes(), 0, 0
    while i < len(data):
        magic, length = data[i + 8], data[i + 9]
        i += 8 + (10 + length + 2 + (13 if data[i + 10] & 1 else 0) if magic == 0xFD else 6 + length + 2)
        n += 1
    return i == len(data) and n == len(tlog_messages(path)) and n > 0


def stored_params(path) -> dict:
    return json.loads(path.read_text())["params"]


@pytest.mark.parametrize("first, second, gap_s", [
    (signal.SIGTERM, signal.SIGINT, 0.05),
    (signal.SIGINT, signal.SIGINT, 0.0),
    (signal.SIGTERM, signal.SIGTERM, 0.02),
    (signal.SIGINT, None, 0.0),
])
def test_signals_at_any_moment_exit_0_with_the_tlog_whole_and_params_saved(tmp_path, first, second, gap_s):
    tlog, params = tmp_path / "run.tlog", tmp_path / "vehicle.params"
    sitl = SitlProcess(args=["--params-file", str(params)], speedup=5, tlog=tlog).start()
    try:
        with Gcs(sitl) as gcs:
            assert gcs.set_param("SMC_LAMBDA", 2.5) == 2.5  # sent just before the signal: no save interval waited
        sitl._proc.send_signal(first)
        if second is not None:
            time.sleep(gap_s)
            sitl._proc.send_signal(second)
        assert sitl._proc.wait(timeout=10) == 0, list(sitl.output)[-5:]
    finally:
        sitl.stop()
    assert tlog_is_complete(tlog)
    assert any(m.get_type() == "PARAM_SET" for m in tlog_messages(tlog))
    assert stored_params(params)["SMC_LAMBDA"] == 2.5


def test_a_signal_in_the_middle_of_a_fuzzed_dive_leaves_a_whole_tlog(tmp_path):
    tlog = tmp_path / "run.tlog"
    sitl = SitlProcess(speedup=5, tlog=tlog).start()
    try:
        with Gcs(sitl) as gcs:
            gcs.dive(8.0, position_hz=50.0)
            flood = Flood(udp_address(sitl.ready["mavlink"]), hostile_datagrams(random.Random(3), 20_000), 8000)
            flood.start()
            gcs.wait("GLOBAL_POSITION_INT", lambda m: m.relative_alt < -1000, timeout=30)
            sitl._proc.send_signal(signal.SIGTERM)
            assert sitl._proc.wait(timeout=10) == 0, list(sitl.output)[-5:]
            flood.stop()
    finally:
        sitl.stop()
    assert tlog_is_complete(tlog)
    assert any(m.get_type() == "SET_POSITION_TARGET_GLOBAL_INT" for m in tlog_messages(tlog))


def test_a_crash_of_the_loop_is_logged_with_its_cause_and_exits_non_zero(tmp_path, monkeypatch):
    tlog, params = tmp_path / "run.tlog", tmp_path / "vehicle.params"
    monkeypatch.setenv(ENV, "3")
    sitl = SitlProcess(args=["--params-file", str(params)], speedup=5, tlog=tlog).start()
    try:
        with Gcs(sitl) as gcs:
            assert gcs.set_param("SMC_LAMBDA", 2.5) == 2.5
        code = sitl._proc.wait(timeout=20)
    finally:
        sitl.stop()
    out = "\n".join(sitl.output)
    assert code == 1, out
    assert "fixed-rate loop failed" in out and "InjectedCrash" in out and f"{ENV}=3" in out
    assert sitl.figures["exit_code"] == 1 and sitl.figures["simulated_s"] == pytest.approx(3.0, abs=0.01)
    assert tlog_is_complete(tlog)
    assert stored_params(params)["SMC_LAMBDA"] == 2.5


def test_a_summary_json_that_cannot_be_written_at_the_end_is_an_error_and_exit_1(tmp_path):
    folder = tmp_path / "gone"
    folder.mkdir()
    sitl = SitlProcess(args=["--summary-json", str(folder / "run.json")], speedup=5).start()
    shutil.rmtree(folder)
    assert sitl.stop() == 1
    assert any("--summary-json" in line and "not written" in line for line in sitl.output), list(sitl.output)
    assert sitl.figures is None


def test_an_old_summary_json_is_removed_at_start_so_it_cannot_pass_for_a_failed_run(tmp_path, capsys):
    old = tmp_path / "run.json"
    old.write_text('{"exit_code": 0}')
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as taken:
        taken.bind(("127.0.0.1", 0))
        assert main(["run", "--mavlink-listen", f"udp:127.0.0.1:{taken.getsockname()[1]}", "--mavlink-out", "none",
                     "--no-zenoh", "--summary-json", str(old)]) == 2
    assert "cannot listen" in capsys.readouterr().err
    assert not old.exists()


def test_a_foreign_params_file_is_kept_aside_and_defaults_used(running, tmp_path):
    path = tmp_path / "vehicle.params"
    foreign = json.dumps({"format": "uvsitl-params", "version": 99, "params": {"SMC_LAMBDA": 9.0}})
    path.write_text(foreign)
    with running("--params-file", str(path)) as sitl, Gcs(sitl) as gcs:
        assert gcs.read_param("SMC_LAMBDA") != 9.0
        assert gcs.set_param("SMC_LAMBDA", 1.0) == 1.0
        assert any("version 99" in line and "kept as vehicle.params.bad" in line for line in sitl.output)
    assert (tmp_path / "vehicle.params.bad").read_text() == foreign
    assert stored_params(path)["SMC_LAMBDA"] == 1.0


def param_table(gcs: Gcs) -> dict[str, float]:
    gcs.send(M.MAVLink_param_request_list_message(gcs.target, 1))
    first = gcs.wait("PARAM_VALUE")
    table = {first.param_id: first.param_value}
    while len(table) < first.param_count:
        m = gcs.wait("PARAM_VALUE")
        table[m.param_id] = m.param_value
    return table


def mission_items(gcs: Gcs) -> list[tuple]:
    gcs.send(M.MAVLink_mission_request_list_message(gcs.target, 1, 0))
    count = gcs.wait("MISSION_COUNT").count
    items = []
    for seq in range(count):
        gcs.send(M.MAVLink_mission_request_int_message(gcs.target, 1, seq, 0))
        m = gcs.wait("MISSION_ITEM_INT", lambda m, s=seq: m.seq == s)
        items.append((m.seq, m.frame, m.command, m.param1, m.x, m.y, m.z))
    gcs.send(M.MAVLink_mission_ack_message(gcs.target, 1, M.MAV_MISSION_ACCEPTED, 0))
    return items


def test_a_restart_with_the_same_params_file_and_instance_has_the_same_parameters_and_mission(running, tmp_path):
    path = tmp_path / "vehicle.params"
    args = ("--params-file", str(path), "--instance", "3")
    with running(*args) as sitl, Gcs(sitl) as gcs:
        assert gcs.target == 4
        gcs.set_param("SMC_LAMBDA", 3.5)
        gcs.set_param("FS_GCS_TIMEOUT", 42.0)
        gcs.upload_mission(waypoints([2.0, 7.5], hold_s=3.0))
        before = param_table(gcs), mission_items(gcs)
    with running(*args) as sitl, Gcs(sitl) as gcs:
        assert gcs.target == 4
        after = param_table(gcs), mission_items(gcs)
    assert after == before
    assert before[0]["SMC_LAMBDA"] == 3.5 and len(before[1]) == 3


def test_a_ctrl_c_while_the_subcommands_load_ends_quietly(monkeypatch, capsys):
    """Before the vehicle exists nothing can be lost: a Ctrl-C while the CLI imports its subcommands
    (~0.5 s, before `uvsitl run` has its handlers) is exit 130 without a traceback."""
    def interrupted(name):
        raise KeyboardInterrupt

    monkeypatch.setattr(importlib, "import_module", interrupted)
    assert main(["run"]) == 130
    assert "Traceback" not in capsys.readouterr().err


def test_a_sitl_process_starts_again_after_a_stop_or_an_exit_of_its_own(tmp_path):
    process = SitlProcess(args=["--duration", "1"], speedup=50)
    process.start()
    assert process._proc.wait(timeout=30) == 0  # --duration: it ended by itself
    first_dir = process._summary_path.parent
    process.start()  # collects the ended run (its temporary directory goes), then a fresh one
    assert process.ready and process.figures is None and not first_dir.exists()
    assert process._proc.wait(timeout=30) == 0
    assert process.stop() == 0 and process.figures["simulated_s"] == 1.0
    own = tmp_path / "own.json"
    process = SitlProcess(args=["--summary-json", str(own)], speedup=5)
    for _ in range(2):
        with process:
            pass
        assert process.figures == json.loads(own.read_text())  # the caller's file, not a temporary one
