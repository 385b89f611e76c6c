"""MAVSDK (the native `mavsdk` package) against a real `uvsitl run` over loopback UDP: it connects, reads
telemetry and parameters, arms, flies goto_location to a depth once GUIDED is set, disarms, and nothing it
asks is refused, by the vehicle (its refusal counter) or in MAVSDK's own log. The README's script runs as
pasted. MAVSDK is the ground station here, listening where the SITL streams (`--mavlink-out`), as
QGroundControl does."""

from __future__ import annotations

import json
import math
import re
import socket
import threading
from collections.abc import Iterator
from contextlib import contextmanager

from mavsdk import ComponentType, Configuration, LogLevel, Mavsdk, log_subscribe, log_unsubscribe
from mavsdk.plugins.action import Action, ActionError
from mavsdk.plugins.mavlink_direct import MavlinkDirect
from mavsdk.plugins.mavlink_direct.mavlink_direct import MavlinkMessage
from mavsdk.plugins.mission import Mission, MissionItem, MissionPlan
from mavsdk.plugins.param import Param
from mavsdk.plugins.telemetry import FlightMode, Telemetry
import pytest
from pymavlink import mavutil

from tests.support.ground_station import SitlProcess
from tests.support.loopback import free_port
from tests.support.paths import ROOT
from tests.support.waiting import wait_until

pytestmark = pytest.mark.sitl  # every test starts a `uvsitl run` MAVSDK listens to

README = ROOT / "README.md"
SPEEDUP = 5.0
DEPTH_M = 3.0
# STATUSTEXTs MAVSDK relays into its log as "MAVLink: <severity>: <text>"; these severities are problems
BAD_SEVERITIES = ("emergency", "alert", "critical", "error", "warning")


@contextmanager
def streaming_to(port: int, speedup: float) -> Iterator[SitlProcess]:
    """A `uvsitl run` on a free listen port that streams to 127.0.0.1:port; a clean exit asserted."""
    sitl = SitlProcess(args=[], speedup=speedup)
    sitl.argv[sitl.argv.index("none")] = f"udp:127.0.0.1:{port}"
    with sitl:
        yield sitl
    assert sitl.figures is not None, list(sitl.output)[-5:]


def set_guided(listen_url: str) -> None:
    """GUIDED by DO_SET_MODE from pymavlink, as the README does (MAVSDK cannot name ArduSub's modes)."""
    link = mavutil.mavlink_connection(listen_url)
    try:
        link.mav.command_long_send(1, 1, mavutil.mavlink.MAV_CMD_DO_SET_MODE, 0,
                                   mavutil.mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4, 0, 0, 0, 0, 0)
        ack = link.recv_match(type="COMMAND_ACK", blocking=True, timeout=5)
        assert ack is not None and ack.result == mavutil.mavlink.MAV_RESULT_ACCEPTED, ack
    finally:
        link.close()


def problems(log: list[tuple[LogLevel, str]]) -> list[str]:
    """MAVSDK's warnings and errors, and the vehicle's warning-or-worse STATUSTEXTs it relayed."""
    relayed = re.compile(rf"MAVLink: ({'|'.join(BAD_SEVERITIES)}):")
    return [f"{level.name} {text}" for level, text in log if level >= LogLevel.WARN or relayed.match(text)]


class MavsdkLog:
    """Every line MAVSDK logs (in this process), kept instead of printed."""

    def __init__(self) -> None:
        self.lines: list[tuple[LogLevel, str]] = []
        self._lock = threading.Lock()

    def _record(self, level: LogLevel, text: str, file: str | None, line: int) -> bool:
        with self._lock:
            self.lines.append((level, text))
        return True

    def __enter__(self) -> MavsdkLog:
        log_subscribe(self._record)
        return self

    def __exit__(self, *exc) -> None:
        log_unsubscribe()

    def snapshot(self) -> list[tuple[LogLevel, str]]:
        with self._lock:
            return list(self.lines)


def test_mavsdk_connects_reads_sets_flies_a_depth_and_nothing_is_refused():
    port = free_port(socket.SOCK_DGRAM)  # MAVSDK must be told a port to listen on
    with MavsdkLog() as log, streaming_to(port, SPEEDUP) as sitl, \
            Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION)) as mavsdk:
        assert mavsdk.add_any_connection(f"udpin://127.0.0.1:{port}").name == "SUCCESS"
        sub = mavsdk.first_autopilot(10.0)
        assert sub is not None and sub.is_connected()
        telemetry, action, param = Telemetry(sub), Action(sub), Param(sub)
        wait_until(lambda: (h := telemetry.health()).is_armable and h.is_home_position_ok and h.is_local_position_ok,
                   10.0, "armable, home and local position")
        battery = wait_until(lambda: (b := telemetry.battery()).voltage_v > 0 and b, 10.0, "battery")
        assert 0 < battery.remaining_percent <= 100
        assert abs(telemetry.position().relative_altitude_m) < 0.05          # at the surface

        assert param.get_param_float("SMC_LAMBDA") > 0
        param.set_param_float("SMC_LAMBDA", 1.5)
        assert param.get_param_float("SMC_LAMBDA") == 1.5
        assert param.get_param_int("FS_GCS_ENABLE") == 2

        set_guided(sitl.mavlink_url)
        wait_until(lambda: telemetry.flight_mode() == FlightMode.OFFBOARD, 10.0, "GUIDED seen as OFFBOARD")
        action.arm()
        wait_until(telemetry.armed, 10.0, "armed")
        here = telemetry.position()
        action.goto_location(here.latitude_deg, here.longitude_deg, -DEPTH_M, math.nan)
        wait_until(lambda: abs(telemetry.position().relative_altitude_m + DEPTH_M) < 0.05, 20.0,
                   f"at {DEPTH_M} m")
        action.disarm()
        wait_until(lambda: not telemetry.armed(), 10.0, "disarmed")
        assert problems(log.snapshot()) == []

        with pytest.raises(ActionError) as held:
            action.hold()
        assert held.value.result.name == "UNKNOWN"      # refused inside MAVSDK, before anything is sent
        assert any("Cannot translate flight mode" in text for _, text in log.snapshot())
    assert sitl.figures["frames"]["dropped_by_reason"] == {}, list(sitl.output)[-3:]


def mission_start(sub) -> None:
    """MAV_CMD_MISSION_START as a COMMAND_LONG through MAVSDK's MavlinkDirect: MAVSDK's own start_mission cannot
    (it knows no ArduSub mode: "Cannot translate flight mode to ArduPilot mode, for MAV_TYPE: 12", against the real
    ArduSub too)."""
    fields = {"target_system": 1, "target_component": 1, "command": mavutil.mavlink.MAV_CMD_MISSION_START,
              "confirmation": 0, **{f"param{n}": 0 for n in range(1, 8)}}
    MavlinkDirect(sub).send_message(MavlinkMessage(message_name="COMMAND_LONG", system_id=245, component_id=190,
                                                   target_system_id=1, target_component_id=1,
                                                   fields_json=json.dumps(fields)))


def test_mavsdks_mission_plugin_uploads_starts_and_completes_a_three_item_mission():
    """MAVSDK's Mission plugin uploads three waypoints where the vehicle is (in GLOBAL_RELATIVE_ALT_INT, frame 6, as
    it sends them to ArduPilot, the first standing for home, each hold a NAV_DELAY), the mission runs in AUTO, its
    progress reaches 3 of 3 and is_mission_finished holds, the vehicle at the last waypoint's depth; nothing is
    refused. (MAVSDK 4.1's download_mission refuses what ArduSub sends back, its seq 0 home in frame 0: "Waypoint
    frame 0 not supported"; uvsitl sends the same, tests/test_firmware_mission.py.)"""
    port = free_port(socket.SOCK_DGRAM)  # MAVSDK must be told a port to listen on
    with MavsdkLog() as log, streaming_to(port, SPEEDUP) as sitl, \
            Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION)) as mavsdk:
        assert mavsdk.add_any_connection(f"udpin://127.0.0.1:{port}").name == "SUCCESS"
        sub = mavsdk.first_autopilot(10.0)
        telemetry, action, mission = Telemetry(sub), Action(sub), Mission(sub)
        wait_until(lambda: (h := telemetry.health()).is_armable and h.is_home_position_ok, 10.0, "armable, home")
        here = telemetry.position()
        depths = (0.0, 2.0, 1.0)
        mission.upload_mission(MissionPlan([MissionItem(latitude_deg=here.latitude_deg,
                                                        longitude_deg=here.longitude_deg, relative_altitude_m=-depth,
                                                        is_fly_through=False, loiter_time_s=1.0)
                                            for depth in depths]))
        action.arm()
        wait_until(telemetry.armed, 10.0, "armed")
        mission_start(sub)
        wait_until(lambda: telemetry.flight_mode() == FlightMode.MISSION, 10.0, "AUTO seen as MISSION")
        wait_until(mission.is_mission_finished, 60.0, "the mission finished")
        progress = mission.mission_progress()
        assert (progress.current, progress.total) == (3, 3)
        assert abs(telemetry.position().relative_altitude_m + depths[-1]) < 0.05
        action.disarm()
        assert problems(log.snapshot()) == []
    assert sitl.figures["frames"]["dropped_by_reason"] == {}, list(sitl.output)[-3:]


def test_the_readme_mavsdk_script_dives_as_pasted(python, tmp_path):
    code = re.search(r"\*\*MAVSDK\*\*.*?```python\n(.*?)```", README.read_text(encoding="utf-8"), re.S).group(1)
    port = free_port(socket.SOCK_DGRAM)
    with streaming_to(port, SPEEDUP) as sitl:
        listen_port = sitl.ready["mavlink"].rsplit(":", 1)[1]
        script = tmp_path / "mavsdk_dive.py"
        script.write_text(code.replace("14550", str(port)).replace("14551", listen_port), encoding="utf-8")
        run = python(script, timeout_s=60)
    assert run.returncode == 0, run.stdout + run.stderr
    assert re.search(r"^at (1\.9[5-9]|2\.\d\d) m$", run.stdout, re.M), run.stdout
    assert sitl.figures["frames"]["dropped_by_reason"] == {}, list(sitl.output)[-3:]
