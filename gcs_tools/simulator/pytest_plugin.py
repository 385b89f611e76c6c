"""pytest plugin (entry point `uvsitl`): fixtures that fly your tests against a real `uvsitl run`.

    def test_dive(uvsitl_vehicle):
        uvsitl_vehicle.arm()
        uvsitl_vehicle.set_mode("GUIDED")
        uvsitl_vehicle.goto_depth(5.0)
        assert abs(uvsitl_vehicle.wait_arrival(5.0, timeout_s=60).depth_m - 5.0) <= 0.1

uvsitl_process starts a `uvsitl run` for the test (uvsitl_vehicle is a ground station on it). uvsitl_fleet_sitl
takes a fresh vehicle instead from one `uvsitl fleet` the whole session shares (uvsitl_fleet), the same vehicle
without a process of its own to start (~1 s each); uvsitl_fleet_vehicle is a ground station on it. A new vehicle
per test: nothing one test does reaches the next. Use the process for what only a process has: its signals, exit
code and output, its environment variables.

Options, by marker or by indirect parametrization with the same keywords:
    @pytest.mark.uvsitl("--set", "vehicle.N=4", speedup=20, tlog="dive.tlog")
    @pytest.mark.parametrize("uvsitl_process", [{"speedup": 5}], indirect=True)
Positional marker arguments are extra `uvsitl run` options; the defaults are
--mavlink-out none --no-zenoh --speedup 10 on a free loopback port. The simulator runs as a child process
the fixtures start, so loading the plugin (pytest does in every project of this environment) loads none of it.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import TYPE_CHECKING, Any

import pytest

from gcs_tools.simulator.fleet import FleetProcess, FleetVehicle
from gcs_tools.simulator.launcher import SitlProcess

if TYPE_CHECKING:
    from gcs_tools.client.vehicle import Vehicle

_OPTION_KEYS = ("args", "speedup", "tlog", "ready_timeout_s")
# `uvsitl fleet` options of the session's fleet: vehicles on request, and its loop asleep between looks, as it
# shares the CPUs with the tests (a dense fleet would spin a core through its gaps: docs/sitl.md)
SHARED_FLEET_ARGS = ("--count", "0", "--no-zenoh", "--busy-wait", "off")


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line(
        "markers", "uvsitl(*run_args, speedup=10, tlog=None, ready_timeout_s=30): options of the `uvsitl run` "
                   "started by the uvsitl_process and uvsitl_vehicle fixtures, and of the vehicle uvsitl_fleet_sitl "
                   "and uvsitl_fleet_vehicle take from the session's fleet")


def sitl_options(request: pytest.FixtureRequest) -> dict[str, Any]:
    """SitlProcess keywords from the test's uvsitl marker and the fixture's parameter (the parameter wins)."""
    options: dict[str, Any] = {}
    marker = request.node.get_closest_marker("uvsitl")
    if marker is not None:
        options.update(marker.kwargs)
        if marker.args:
            options["args"] = [str(a) for a in marker.args] + list(options.get("args", []))
    param = getattr(request, "param", None)
    if param is not None:
        if not isinstance(param, dict):
            raise pytest.UsageError(f"{request.fixturename} parameter must be a dict of {', '.join(_OPTION_KEYS)}")
        options.update(param)
    unknown = sorted(set(options) - set(_OPTION_KEYS))
    if unknown:
        raise pytest.UsageError(f"unknown uvsitl option(s) {', '.join(unknown)}; known: {', '.join(_OPTION_KEYS)}")
    return options


@pytest.fixture
def uvsitl_process(request: pytest.FixtureRequest) -> Iterator[SitlProcess]:
    """A real `uvsitl run` on a free loopback port, ready (its ready line seen); stopped afterwards."""
    with SitlProcess(**sitl_options(request)) as process:
        yield process


@pytest.fixture
def uvsitl_vehicle(uvsitl_process: SitlProcess) -> Iterator["Vehicle"]:
    """A Vehicle connected to uvsitl_process (heartbeat seen, GCS heartbeats running); closed afterwards."""
    from gcs_tools.client.vehicle import Vehicle

    with Vehicle(uvsitl_process.mavlink_url) as vehicle:
        yield vehicle


@pytest.fixture(scope="session")
def uvsitl_fleet() -> Iterator[FleetProcess]:
    """One `uvsitl fleet` with a control channel for the whole test session, started at its first use: add(...)
    (keywords as SitlProcess's) gives a fresh vehicle of it, a context manager that stops it."""
    with FleetProcess(SHARED_FLEET_ARGS, control=True) as fleet:
        yield fleet


@pytest.fixture
def uvsitl_fleet_sitl(request: pytest.FixtureRequest, uvsitl_fleet: FleetProcess) -> Iterator[FleetVehicle]:
    """A fresh vehicle of the session's fleet with the test's uvsitl options (ready, its ready line seen);
    stopped afterwards."""
    with uvsitl_fleet.add(**sitl_options(request)) as vehicle:
        yield vehicle


@pytest.fixture
def uvsitl_fleet_vehicle(uvsitl_fleet_sitl: FleetVehicle) -> Iterator["Vehicle"]:
    """A Vehicle connected to uvsitl_fleet_sitl (heartbeat seen, GCS heartbeats running); closed afterwards."""
    from gcs_tools.client.vehicle import Vehicle

    with Vehicle(uvsitl_fleet_sitl.mavlink_url) as vehicle:
        yield vehicle
