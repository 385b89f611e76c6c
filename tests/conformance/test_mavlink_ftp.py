"""MAVLink FTP against a real `uvsitl run` over loopback UDP: pymavlink's FTP client, then MAVProxy itself."""

from __future__ import annotations

import os
import signal
import sys

import pytest
from pymavlink.mavftp import MAVFTP, FtpError

from firmware_sim.vehicle.params import ParamTable, param_specs
from tests.support.child import Child
from tests.support.ground_station import Gcs, SitlProcess

MAVPROXY_TIMEOUT_S = 25.0


@pytest.fixture(scope="module")
def sitl_process() -> SitlProcess:
    """The shared `sitl`, in real time."""
    return SitlProcess(speedup=1)


def parm_file(path) -> dict[str, float]:
    """NAME,VALUE lines (the Mission Planner format MAVFTP.cmd_getparams writes)."""
    return {name: float(value) for name, value in (line.split(",") for line in path.read_text().splitlines())}


def test_pymavlink_fetches_param_pck_with_defaults(sitl, config, tmp_path):
    table = ParamTable(param_specs(config.firmware(1)))
    with Gcs(sitl) as gcs:
        assert gcs.set_param("SMC_LAMBDA", 1.25) == 1.25
        ftp = MAVFTP(gcs.conn, gcs.target, 1)
        values, defaults = tmp_path / "values.parm", tmp_path / "defaults.parm"
        assert ftp.cmd_getparams([str(values), str(defaults)]).error_code == FtpError.Success
        assert ftp.process_ftp_reply("GetParams", timeout=10).error_code == FtpError.Success
        got, got_defaults = parm_file(values), parm_file(defaults)
        assert set(got) == set(table.names) == set(got_defaults)
        assert got["SMC_LAMBDA"] == 1.25 and got_defaults["SMC_LAMBDA"] == pytest.approx(table.values["SMC_LAMBDA"])
        assert got["SYSID_THISMAV"] == 1 and got["THR_DZ"] == table.values["THR_DZ"]
        assert gcs.set_param("SMC_LAMBDA", table.values["SMC_LAMBDA"]) == pytest.approx(table.values["SMC_LAMBDA"])


def test_pymavlink_lists_and_reads_sys_and_is_refused_writes(sitl, tmp_path):
    with Gcs(sitl) as gcs:
        ftp = MAVFTP(gcs.conn, gcs.target, 1)
        ftp.ftp_settings.idle_detection_time = 1.5        # replies that end with silence: wait 1.5 s, not 3.7
        listed = ftp.cmd_list(["@SYS"])
        assert listed.error_code == FtpError.Success
        assert [e.name for e in listed.directory_listing] == ["tasks.txt"]
        tasks = tmp_path / "tasks.txt"
        assert ftp.cmd_get(["@SYS/tasks.txt", str(tasks)]).error_code == FtpError.Success
        assert ftp.process_ftp_reply("OpenFileRO", timeout=5).error_code == FtpError.Success
        assert "stream GLOBAL_POSITION_INT" in tasks.read_text()
        assert ftp.cmd_get(["@SYS/threads.txt", str(tmp_path / "t")]).error_code == FtpError.Success
        assert ftp.process_ftp_reply("OpenFileRO", timeout=5).error_code == FtpError.FileNotFound
        assert ftp.cmd_rm(["@PARAM/param.pck"]).error_code == FtpError.FailErrno


def test_mavproxy_gets_the_parameters_by_ftp_without_a_timeout_or_a_fence_message(running, config, tmp_path):
    count = len(ParamTable(param_specs(config.firmware(1))))
    with running(speedup=1) as sitl:
        port = sitl.ready["mavlink"].rpartition(":")[2]
        env = {**os.environ, "HOME": str(tmp_path)}          # no ~/.mavinit.scr of the user's
        mavproxy = Child([sys.executable, "-u", "-m", "MAVProxy.mavproxy", f"--master=udpout:127.0.0.1:{port}",
                          "--non-interactive", f"--state-basedir={tmp_path}"], env=env)
        try:
            got = mavproxy.wait_line(lambda s: "parameters (ftp)" in s, MAVPROXY_TIMEOUT_S)
        finally:
            mavproxy.stop(signal.SIGTERM, timeout_s=10)
        seen = mavproxy.lines[:mavproxy.lines.index(got) + 1]  # what it said up to the parameters
    assert f"Received {count} parameters (ftp)" in seen, seen
    assert not any("FTP: request timed out" in s for s in seen), seen
    assert not any("bad frames" in s for s in seen), seen
    assert not any("fence" in s.lower() for s in seen), seen                 # the GEOFENCE health bit is set
    assert not any("Arming checks disabled" in s for s in seen), seen        # ARMING_CHECK is there, 1
    assert sitl.figures["frames"]["bad_dropped"] == 0, sitl.figures["frames"]
