"""`uvsitl fleet` of 3 real vehicles through its own Zenoh router on loopback: `uvgcs dive` over Zenoh flies
only the vehicle it names, MAVProxy flies another through `uvgcs bridge`, a vehicle that dies is reported."""

from __future__ import annotations

import math
import os
import signal
import socket
import subprocess
import sys

import pytest

from tests.support.child import Child
from tests.support.loopback import free_port
from tests.support.waiting import wait_until
from tests.support.zenoh_peers import free_endpoint, peer_session, query
from uvsitl.config import load_config

pytestmark = pytest.mark.sitl  # a `uvsitl fleet` and its vehicles, `uvgcs bridge`, MAVProxy

COUNT = 3
SPEEDUP = 4.0
START_TIMEOUT_S = 90.0       # three processes importing numba and pymavlink on a shared machine


def fields(line: str) -> dict[str, str]:
    return dict(item.partition("=")[::2] for item in line.split() if "=" in item)


def depth(session, sysid: int) -> float:
    """Vehicle sysid's depth from its uvsitl/<sysid>/state queryable (NaN if it does not answer)."""
    states = query(session, f"uvsitl/{sysid}/state", timeout=2.0)
    return states[0]["depth_m"] if states else float("nan")


@pytest.fixture(scope="module")
def fleet():
    router = free_endpoint()
    child = Child([sys.executable, "-m", "uvsitl.cli", "fleet", "--count", str(COUNT), "--speedup", f"{SPEEDUP:g}",
                   "--zenoh-listen", router, "--set", "failsafe.gcs_timeout=60"])
    try:
        child.wait_line(lambda s: s.startswith("uvsitl fleet ready:"), START_TIMEOUT_S)
        ready = {int(fields(s)["sysid"]): fields(s) for s in child.lines if s.startswith("uvsitl ready:")}
        yield child, router, ready
    finally:
        child.stop()


@pytest.fixture(scope="module")
def ground(fleet):
    with peer_session(connect=[fleet[1]], mode="client") as session:
        yield session


def test_the_fleet_prints_a_ready_line_each_and_zenoh_echo_lists_it(uvgcs, fleet):
    child, router, ready = fleet
    assert sorted(ready) == [1, 2, 3]
    assert all(r["zenoh_mavlink"] == f"zenoh:{router}?prefix=uvsitl/{n}" for n, r in ready.items())
    echo = uvgcs("zenoh-echo", "--connect", router, "--table", "--duration", "2", timeout_s=60)
    last_table = echo.stdout.split("vehicle ")[-1]
    alive = {line.split()[1]: line for line in last_table.splitlines() if line.startswith("* ")}
    assert set(alive) == {"uvsitl/1", "uvsitl/2", "uvsitl/3"}, echo.stdout
    assert all(f"?prefix={vehicle}" in row for vehicle, row in alive.items()), echo.stdout


def test_uvgcs_dive_over_zenoh_flies_vehicle_2_and_only_it(uvgcs, fleet, ground):
    _, _, ready = fleet
    dive = uvgcs("dive", "6", "--connect", ready[2]["zenoh_mavlink"], "--settle", "1", "--timeout", "60")
    assert dive.returncode == 0, dive.stderr[-500:]
    assert depth(ground, 2) == pytest.approx(6.0, abs=0.3)
    assert abs(depth(ground, 1)) < 0.05 and abs(depth(ground, 3)) < 0.05


def test_mavproxy_through_uvgcs_bridge_sets_guided_arms_and_dives_vehicle_3(fleet, ground, tmp_path):
    _, router, _ = fleet
    port = free_port(socket.SOCK_DGRAM)
    bridge = Child([sys.executable, "-m", "gcs_tools.cli", "bridge", "--zenoh", f"{router}?prefix=uvsitl/3",
                    "--udp", f"127.0.0.1:{port}"])
    mavproxy = None
    try:
        bridge.wait_line(lambda s: s.startswith("uvgcs bridge ready:"), 30)
        mavproxy = Child([sys.executable, "-m", "MAVProxy.mavproxy", f"--master=udpin:127.0.0.1:{port}",
                          f"--state-basedir={tmp_path}"], stdin=subprocess.PIPE,
                         env={**os.environ, "HOME": str(tmp_path)})  # no ~/.mavinit.scr of the user's
        mavproxy.wait_line(lambda s: "Detected vehicle 3:1" in s, 30)
        # ArduSub DENIES a reposition to lat/lon 0,0 (sanitize fills it in: "here"), as uvsitl now does: the goal
        # is the vehicle's own lat/lon (every fleet vehicle starts at position.home), 6 m below home (frame 3).
        lat, lon, *_ = load_config()["position"]["home"]
        for command, answer in (("mode GUIDED", "DO_SET_MODE: ACCEPTED"), ("arm throttle", "ARMED"),
                                (f"guided {lat!r} {lon!r} -6", "DO_REPOSITION: ACCEPTED")):
            mavproxy.proc.stdin.write(command + "\n")
            mavproxy.proc.stdin.flush()
            mavproxy.wait_line(lambda s, a=answer: a in s, 20)
        assert wait_until(lambda: depth(ground, 3) > 3.0, timeout_s=30)
        assert abs(depth(ground, 1)) < 0.05
    finally:
        if mavproxy is not None:
            mavproxy.stop(signal.SIGTERM, timeout_s=3)
        assert bridge.stop() == 0
    assert any("frames to UDP" in s for s in bridge.lines)


def test_a_vehicle_that_dies_is_reported_and_the_rest_fly_on_then_sigint_stops_all(fleet, ground):
    child, _, ready = fleet
    pids = [int(line.split()[1]) for line in child.lines if line[:1].isdigit()]
    assert len(pids) == COUNT
    os.kill(pids[0], signal.SIGKILL)
    child.wait_line(lambda s: "vehicle 1 exited with code -9" in s, 10)
    assert not math.isnan(depth(ground, 2))       # the others still answer
    assert child.stop(signal.SIGINT) == 1        # not every vehicle stopped cleanly: one was killed
    for pid in pids[1:]:
        assert wait_until(lambda p=pid: not os.path.exists(f"/proc/{p}") or _zombie(p), timeout_s=10)


def _zombie(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(")")[-1].split()[0] == "Z"
    except OSError:
        return True
