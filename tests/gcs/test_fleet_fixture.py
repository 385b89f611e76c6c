"""The pytest plugin's shared fleet used as a user's project would: a fresh vehicle per test from one `uvsitl fleet`
of the session (uvsitl_fleet_sitl, uvsitl_fleet_vehicle), and that fleet's control channel."""

from __future__ import annotations

import subprocess
import sys

import pytest

from gcs_tools.simulator.fleet import FleetError, FleetProcess

pytestmark = pytest.mark.sitl  # the session's fleet, and fleets of its own

ORDER: list[int] = []  # the vehicles the two tests below were given, in order


@pytest.mark.parametrize("step", [1, 2])
def test_each_test_gets_a_fresh_vehicle_nothing_of_the_last_one(step, uvsitl_fleet_sitl, uvsitl_fleet_vehicle):
    ORDER.append(uvsitl_fleet_sitl.key)
    assert uvsitl_fleet_vehicle.get_param("SMC_LAMBDA") == 5.0  # the default, whatever the test before set
    uvsitl_fleet_vehicle.set_param("SMC_LAMBDA", 4.0 + step)
    assert uvsitl_fleet_vehicle.get_param("SMC_LAMBDA") == 4.0 + step
    assert len(ORDER) == step and len(set(ORDER)) == step
    assert uvsitl_fleet_sitl.pid == uvsitl_fleet_sitl.fleet.pid  # no process of its own


def test_my_dive_on_a_fleet_vehicle(uvsitl_fleet_vehicle):
    uvsitl_fleet_vehicle.arm()
    uvsitl_fleet_vehicle.set_mode("GUIDED")
    uvsitl_fleet_vehicle.goto_depth(3.0)
    state = uvsitl_fleet_vehicle.wait_arrival(3.0, timeout_s=60)
    assert abs(state.depth_m - 3.0) <= 0.1
    assert any(t.text.startswith("Plan 3.00 m") for t in uvsitl_fleet_vehicle.statustexts)


@pytest.mark.uvsitl("--sysid", "7", "--set", "failsafe.gcs_timeout=42", speedup=20)
def test_marker_options_reach_the_fleets_vehicle(uvsitl_fleet_sitl, uvsitl_fleet_vehicle):
    assert uvsitl_fleet_sitl.ready["sysid"] == "7" and uvsitl_fleet_sitl.ready["speedup"] == "20"
    assert uvsitl_fleet_vehicle.get_param("SYSID_THISMAV") == 7
    assert uvsitl_fleet_vehicle.get_param("FS_GCS_TIMEOUT") == 42


def test_a_vehicle_stopped_gives_its_figures_and_its_own_log_lines(uvsitl_fleet, tmp_path):
    params = tmp_path / "v.params"
    params.write_text("{ not json")
    with uvsitl_fleet.add(["--params-file", str(params)], speedup=20) as sitl:
        assert sitl.running
    assert sitl.exit_code == 0 and not sitl.running
    assert sitl.figures["exit_code"] == 0 and sitl.figures["simulated_s"] > 0
    assert any("kept as v.params.bad" in line for line in sitl.output)
    assert any(line.startswith("uvsitl: INFO: stopped at t=") for line in sitl.output)
    assert not any("kept as" in line for line in uvsitl_fleet.output)  # its lines are its own


def test_a_duration_vehicle_ends_by_itself_and_is_told_of(uvsitl_fleet):
    sitl = uvsitl_fleet.add(["--duration", "2"], speedup=50)
    assert sitl.wait(timeout_s=60) == 0
    assert sitl.stop() == 0 and sitl.figures["simulated_s"] == 2.0


@pytest.mark.parametrize("args, message", [(["--bogus"], "unrecognized arguments: --bogus"),
                                           (["--set", "sitl.nope=1"], "unknown key 'sitl.nope'"),
                                           (["--sysid", "300"], "--sysid 300: must be in 1..255")])
def test_a_vehicle_the_fleet_refuses_is_one_line_and_the_fleet_flies_on(uvsitl_fleet, args, message):
    with pytest.raises(FleetError, match=message):
        uvsitl_fleet.add(args)
    with uvsitl_fleet.add([], speedup=20) as sitl:
        assert sitl.ready["mavlink"].startswith("udp:127.0.0.1:")


def test_the_control_channel_answers_each_line_and_the_fleet_ends_with_its_stdin():
    fleet = subprocess.Popen([sys.executable, "-m", "uvsitl.cli", "fleet", "--count", "0", "--no-zenoh", "--control"],
                             stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        out, _ = fleet.communicate("stop 9\nhover\nadd --mavlink-listen udp:127.0.0.1:0 --no-zenoh --speedup 5\n"
                                   "stop 1\nstop 1\n", timeout=120)
    finally:
        if fleet.poll() is None:
            fleet.kill()
    lines = out.splitlines()
    assert lines[-6:-5][0].startswith("uvsitl fleet ready: count=0 router=off")
    answers = lines[-5:]
    assert answers[0] == "uvsitl fleet error: no vehicle 9"
    assert answers[1].startswith("uvsitl fleet error: unknown command 'hover'")
    assert answers[2].startswith("uvsitl fleet added vehicle 1: uvsitl ready: sysid=1 mavlink=udp:127.0.0.1:")
    assert answers[3:] == ["uvsitl fleet stopped vehicle 1: code=0"] * 2
    assert fleet.returncode == 0


def test_commands_to_a_fleet_without_control_are_refused():
    with FleetProcess(["--count", "1", "--no-zenoh"]) as fleet:
        assert sorted(fleet.ready) == [1]
        with pytest.raises(FleetError, match="takes no commands"):
            fleet.add([])
    assert fleet.returncode == 0
