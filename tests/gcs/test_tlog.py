"""Reading tlogs written with pymavlink (the format MAVProxy and `uvsitl run --tlog` write), `uvgcs log`,
the CSV and the plot."""

from __future__ import annotations

import csv
import json
import struct

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from gcs_tools.logs.plots import plot_dive
from gcs_tools.logs.tlog_reader import TlogError, read_tlog

VEHICLE, GCS = 1, 255


def write_tlog(path, frames):
    """frames: (time_s, sysid, compid, message); each frame is a big-endian us timestamp + the MAVLink packet."""
    links = {}
    with open(path, "wb") as f:
        for t, sysid, compid, msg in frames:
            mav = links.setdefault((sysid, compid), mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=compid))
            f.write(struct.pack(">Q", int(t * 1e6)) + msg.pack(mav))


def synthetic_dive(goal_m=4.0, n=41):
    """A vehicle that dives linearly to goal_m in 4 s after a GCS DO_REPOSITION, then holds."""
    frames = [(0.0, GCS, 190, mavlink2.MAVLink_heartbeat_message(mavlink2.MAV_TYPE_GCS, mavlink2.MAV_AUTOPILOT_INVALID,
                                                                  0, 0, 4, 3))]
    for i in range(n):
        t = i * 0.1
        depth = min(goal_m, goal_m * t / 4.0)
        ms = int(t * 1000)
        armed = mavlink2.MAV_MODE_FLAG_SAFETY_ARMED if i >= 2 else 0
        frames += [
            (t, VEHICLE, 1, mavlink2.MAVLink_heartbeat_message(mavlink2.MAV_TYPE_SUBMARINE,
                                                               mavlink2.MAV_AUTOPILOT_ARDUPILOTMEGA, 81 | armed,
                                                               4 if i >= 3 else 19, 4, 3)),
            (t, VEHICLE, 1, mavlink2.MAVLink_global_position_int_message(ms, 0, 0, int(-depth * 1000),
                                                                         int(-depth * 1000), 0, 0, 100, 0)),
            (t, VEHICLE, 1, mavlink2.MAVLink_named_value_float_message(ms, b"THRUST_N", 20.0 - i * 0.5)),
            (t, VEHICLE, 1, mavlink2.MAVLink_named_value_float_message(ms, b"ENERGY_J", 10.0 * i)),
        ]
        if i == 3:
            frames.append((t, GCS, 190, mavlink2.MAVLink_command_int_message(
                VEHICLE, 1, mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mavlink2.MAV_CMD_DO_REPOSITION, 0, 0,
                -1, 0, 0, 0, 0, 0, -goal_m)))
            frames.append((t, VEHICLE, 1, mavlink2.MAVLink_statustext_message(mavlink2.MAV_SEVERITY_INFO,
                                                                              b"plan to 4 m")))
    return frames


@pytest.fixture
def dive_tlog(tmp_path):
    path = tmp_path / "dive.tlog"
    write_tlog(path, synthetic_dive())
    return path


def test_read_tlog_series_modes_and_texts(dive_tlog):
    log = read_tlog(dive_tlog)
    assert log.sysid == VEHICLE
    depth = log.series.values("depth_m")
    assert len(depth) == 41 and depth[0] == 0.0 and depth[-1] == pytest.approx(4.0)
    assert log.series.values("velocity_mps")[5] == pytest.approx(1.0)
    assert log.series.values("thrust_n")[0] == pytest.approx(20.0)
    assert list(log.series.values("goal_m")) == [4.0]          # the GCS's DO_REPOSITION, not the vehicle's
    assert [(m, a) for _, m, a in log.modes] == [("MANUAL", False), ("MANUAL", True), ("GUIDED", True)]
    assert [s.text for s in log.statustexts] == ["plan to 4 m"]
    assert log.counts["HEARTBEAT"] == 41                          # the GCS heartbeat is not the vehicle's


def test_not_a_tlog(tmp_path):
    junk = tmp_path / "junk.tlog"
    junk.write_bytes(b"\x00" * 64)
    with pytest.raises(TlogError, match="no vehicle HEARTBEAT"):
        read_tlog(junk)
    with pytest.raises(TlogError, match="no such tlog"):
        read_tlog(tmp_path / "missing.tlog")


def test_plot_writes_a_png(dive_tlog, tmp_path):
    out = plot_dive(read_tlog(dive_tlog).series, tmp_path / "sub" / "dive.png")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_uvgcs_log_summary_csv_and_plot(uvgcs, dive_tlog, tmp_path):
    csv_path, png = tmp_path / "dive.csv", tmp_path / "dive.png"
    proc = uvgcs("log", dive_tlog, "--csv", csv_path, "--plot", png)
    assert proc.returncode == 0, proc.stderr
    assert "vehicle sysid 1: " in proc.stdout
    assert "max 4.000 m" in proc.stdout
    assert "[INFO] plan to 4 m" in proc.stdout
    assert "goals    4 m" in proc.stdout
    with open(csv_path, newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 41
    assert float(rows[-1]["depth_m"]) == pytest.approx(4.0)
    assert float(rows[-1]["energy_j"]) == pytest.approx(400.0)
    assert png.stat().st_size > 0


def test_uvgcs_log_json(uvgcs, dive_tlog):
    proc = uvgcs("log", dive_tlog, "--json")
    assert proc.returncode == 0, proc.stderr
    info = json.loads(proc.stdout)
    assert info["energy_j"] == pytest.approx(400.0)
    last = info["modes"][-1]
    assert (last["mode"], last["armed"]) == ("GUIDED", True)
    assert last["time_s"] == pytest.approx(0.3, abs=0.1 + 1e-9)  # a HEARTBEAT takes the last vehicle time seen


def test_uvgcs_log_errors_are_one_line(uvgcs, tmp_path):
    proc = uvgcs("log", tmp_path / "none.tlog")
    assert proc.returncode == 2
    assert proc.stderr.strip() == f"uvgcs: error: {tmp_path / 'none.tlog'}: no such tlog file"
