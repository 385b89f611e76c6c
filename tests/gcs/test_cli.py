"""`uvgcs` commands as a user runs them, against a real vehicle over loopback UDP (from the session's fleet, the
plugin's uvsitl_fleet; the demo starts its own `uvsitl run`)."""

from __future__ import annotations

import json
import os
import signal
import sys
import time
from collections.abc import Iterator

import pytest

from gcs_tools.cli import main
from gcs_tools.simulator.fleet import FleetProcess, FleetVehicle
from tests.support.paths import MISSIONS

PNG = b"\x89PNG\r\n\x1a\n"
# A 60 s GCS failsafe timeout: at speedup 20 the default 5 s is 0.25 s of wall time, which a busy host
# can stall a ground-station process for; the failsafe itself is tested in tests/sitl/test_vehicle.py.
PATIENT = ["--set", "failsafe.gcs_timeout=60"]
# The speedup of the vehicles that take a mission upload: its 8 s timeout between items (ArduPilot's) is 0.8 s of
# wall time at 10, and at 20 a busy host stalled the ground station past it ("Mission upload timeout").
MISSION_SPEEDUP = 10


@pytest.fixture(scope="module")
def sitl(uvsitl_fleet: FleetProcess) -> Iterator[FleetVehicle]:
    """The shared vehicle for the read-mostly commands of this module (each test leaves it disarmed or holding)."""
    with uvsitl_fleet.add(PATIENT, speedup=20) as process:
        yield process
    assert process.exit_code == 0, list(process.output)[-5:]


def test_dive_json_summary_and_plot(uvgcs, sitl, tmp_path):
    plot = tmp_path / "dive.png"
    proc = uvgcs("dive", 6, "--connect", sitl.mavlink_url, "--settle", 3, "--plot", plot, "--json")
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr
    result = json.loads(proc.stdout)
    assert result["reached"] and result["goal_m"] == 6.0
    assert result["error_m"] <= result["tolerance_m"]
    assert result["planned_s"] > 0 and result["travel_s"] > 0
    assert result["overshoot_m"] >= 0
    assert result["energy_j"] > 0
    assert plot.read_bytes()[:8] == PNG
    assert "step 1 6 m [" in proc.stderr          # the progress bar, kept off stdout with --json


def test_dive_text_summary(uvgcs, sitl):
    proc = uvgcs("dive", 2.5, "--connect", sitl.mavlink_url, "--settle", 1)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr
    out = proc.stdout
    assert "dive to 2.5 m: arrived" in out, out
    for label in ("planned arrival", "actual arrival", "overshoot", "settled error", "energy used"):
        assert label in out
    assert "step 1 2.5 m [" in out


def test_dive_refusal_is_one_line_with_the_vehicles_reason(uvgcs, sitl):
    proc = uvgcs("dive", 5000, "--connect", sitl.mavlink_url)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1
    assert lines[0].startswith("uvgcs: error: DO_REPOSITION refused: DENIED")
    assert "5000" in lines[0]                      # the STATUSTEXT the vehicle sent with the ack


def test_dive_timeout(uvgcs, uvsitl_fleet):
    """On a vehicle of its own: the dive it gives up on goes on to 15 m, which the module's shared vehicle must not
    be left flying."""
    with uvsitl_fleet.add() as sitl:
        proc = uvgcs("dive", 15, "--connect", sitl.mavlink_url, "--timeout", 0.3)
    assert proc.returncode == 2
    assert "timed out after 0.3 s waiting for arrival at 15 m" in proc.stderr


def test_no_vehicle(uvgcs):
    proc = uvgcs("dive", 5, "--connect", "udpout:127.0.0.1:9", "--wait", 1)
    assert proc.returncode == 2
    assert proc.stderr.strip() == ("uvgcs: error: timed out after 1 s waiting for a vehicle heartbeat"
                                   " on udpout:127.0.0.1:9")


@pytest.mark.parametrize("args", [("dive", "deep"), ("dive", "-3"), ("dive", "5", "--timeout", "0"),
                                  ("dive", "5", "--settle", "nan"), ("params", "set", "FS_GCS_ENABLE"),
                                  ("params", "get")])
def test_bad_arguments_are_one_line_and_touch_nothing(args, capsys):
    assert main([*args, "--connect", "udpout:127.0.0.1:9", "--wait", "1"]) == 2  # checked before connecting
    err = capsys.readouterr().err
    assert err.startswith("uvgcs: error: ") and len(err.strip().splitlines()) == 1


def test_params_list_get_set(uvgcs, sitl):
    listing = uvgcs("params", "list", "--connect", sitl.mavlink_url)
    assert listing.returncode == 0, listing.stderr
    names = dict(line.split() for line in listing.stdout.splitlines())
    assert {"FS_GCS_ENABLE", "FS_GCS_TIMEOUT", "SYSID_THISMAV"} <= set(names)
    got = uvgcs("params", "get", "fs_gcs_timeout", "--connect", sitl.mavlink_url)
    assert got.returncode == 0 and got.stdout.split() == ["FS_GCS_TIMEOUT", names["FS_GCS_TIMEOUT"]]
    new = "7" if names["FS_GCS_TIMEOUT"] != "7" else "6"
    changed = uvgcs("params", "set", "FS_GCS_TIMEOUT", new, "--connect", sitl.mavlink_url)
    assert changed.returncode == 0 and changed.stdout.split() == ["FS_GCS_TIMEOUT", new]
    refused = uvgcs("params", "set", "FS_GCS_ENABLE", 99, "--connect", sitl.mavlink_url)
    assert refused.returncode == 2
    assert f"FS_GCS_ENABLE = 99 refused, it stays {names['FS_GCS_ENABLE']}" in refused.stderr
    unknown = uvgcs("params", "get", "NO_SUCH_PARAM", "--connect", sitl.mavlink_url)
    assert unknown.returncode == 2 and "no parameter NO_SUCH_PARAM" in unknown.stderr


def test_monitor_once(uvgcs, sitl):
    proc = uvgcs("monitor", "--once", "--connect", sitl.mavlink_url)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr
    assert "vehicle  sysid 1  mode " in proc.stdout
    for label in ("depth ", "velocity", "thrust", "battery", "link     OK"):
        assert label in proc.stdout


@pytest.mark.parametrize("mode", ["auto", "guided"])
def test_mission_table_and_plot(uvgcs, mode, tmp_path, uvsitl_fleet):
    mission = tmp_path / "short.yaml"
    mission.write_text("- depth: 3\n  hold: 2\n- depth: 1.5\n  hold: 1\n  tolerance: 0.05\n- surface: true\n")
    plot = tmp_path / f"{mode}.png"
    with uvsitl_fleet.add(PATIENT, speedup=MISSION_SPEEDUP if mode == "auto" else 20) as sitl:
        proc = uvgcs("mission", mission, "--mode", mode, "--connect", sitl.mavlink_url, "--plot", plot)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr
    table = [line.split() for line in proc.stdout.splitlines() if line.strip()[:1].isdigit()]
    assert [row[:3] for row in table] == [["1", "3", "m"], ["2", "1.5", "m"], ["3", "surface", "yes"]]
    assert all("yes" in row for row in table)
    assert plot.read_bytes()[:8] == PNG


def test_mission_json_of_the_shipped_demo(uvgcs, uvsitl_fleet):
    with uvsitl_fleet.add(PATIENT, speedup=MISSION_SPEEDUP) as sitl:
        proc = uvgcs("mission", MISSIONS / "demo.yaml", "--connect", sitl.mavlink_url, "--json")
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr
    report = json.loads(proc.stdout)
    assert report["mode"] == "auto"
    assert [s["goal_m"] for s in report["steps"]] == [5.0, 12.0, 0.0]
    assert all(s["reached"] and s["planned_s"] is not None for s in report["steps"])


def test_a_refused_step_ends_the_mission_after_the_table_of_what_was_flown(uvgcs, sitl, tmp_path):
    mission = tmp_path / "too_deep.yaml"
    mission.write_text("- depth: 1\n- depth: 500\n- surface: true\n")
    plot = tmp_path / "partial.png"
    proc = uvgcs("mission", mission, "--mode", "guided", "--connect", sitl.mavlink_url, "--plot", plot)
    assert proc.returncode == 2
    assert proc.stderr.startswith("uvgcs: error: step 2: DO_REPOSITION refused: DENIED")
    table = [line.split() for line in proc.stdout.splitlines() if line.strip()[:1].isdigit()]
    assert [row[:4] for row in table] == [["1", "1", "m", "yes"]]
    assert plot.read_bytes()[:8] == PNG


def test_lost_link_mid_dive(spawn, uvsitl_fleet):
    with uvsitl_fleet.add(speedup=2) as sitl:
        dive = spawn([sys.executable, "-m", "gcs_tools.cli", "dive", "30", "--connect", sitl.mavlink_url])
        assert dive.stdout.readline().startswith("step 1 30 m [")   # diving
        sitl.stop()
        out, err = dive.communicate(timeout=30)
    assert dive.returncode == 2
    assert err.strip() == "uvgcs: error: link lost: nothing heard from the vehicle for 5 s"


def test_sitl_tlog_read_back_by_uvgcs_log(uvgcs, tmp_path, uvsitl_fleet):
    tlog, csv_path, plot = tmp_path / "run.tlog", tmp_path / "run.csv", tmp_path / "run.png"
    with uvsitl_fleet.add(PATIENT, speedup=20, tlog=tlog) as sitl:
        dive = uvgcs("dive", 4, "--connect", sitl.mavlink_url, "--settle", 1)
        assert dive.returncode == 0, dive.stderr
        time.sleep(0.2)
    proc = uvgcs("log", tlog, "--csv", csv_path, "--plot", plot, "--json")
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr
    info = json.loads(proc.stdout)
    assert info["sysid"] == 1
    assert info["goals_m"] == [4.0]                        # our DO_REPOSITION, logged by the SITL
    assert abs(info["max_depth_m"] - 4.0) < 0.2
    assert info["energy_j"] > 0
    assert any(m["mode"] == "GUIDED" and m["armed"] for m in info["modes"])
    assert any(s["text"].startswith("Plan 4.00 m") for s in info["statustexts"])
    assert info["csv_rows"] == info["depth_samples"] > 0
    assert csv_path.read_text().splitlines()[0] == "time_s,depth_m,velocity_mps,reference_m,goal_m,thrust_n,energy_j"
    assert plot.read_bytes()[:8] == PNG


def test_demo_ctrl_c_leaves_nothing_running(spawn, tmp_path):
    demo = spawn([sys.executable, "-m", "gcs_tools.simulator.demo", "--plot", str(tmp_path / "demo.png")])
    started = demo.stdout.readline()
    assert started.startswith("uvsitl run started (pid "), started
    sitl_pid = int(started.split("(pid ")[1].split(",")[0])
    assert demo.stdout.readline().startswith("step 1 5 m [")   # flying
    demo.send_signal(signal.SIGINT)
    _, err = demo.communicate(timeout=30)
    assert demo.returncode == 130
    assert "interrupted; SITL stopped" in err
    with pytest.raises(ProcessLookupError):
        os.kill(sitl_pid, 0)


def test_monitor_live_until_ctrl_c(spawn, sitl):
    monitor = spawn([sys.executable, "-m", "gcs_tools.cli", "monitor", "--interval", "0.2", "--connect",
                     sitl.mavlink_url])
    views = [monitor.stdout.readline() for _ in range(20)]
    monitor.send_signal(signal.SIGINT)
    out, err = monitor.communicate(timeout=30)
    assert monitor.returncode == 0, err
    assert sum(line.startswith("vehicle  sysid 1") for line in views) >= 2   # redrawn, not printed once
