"""Shared fixtures: the shipped configuration, a real `uvsitl run` a module's tests share, and the SITLs, commands
and child processes a test starts: fixtures rather than imports, so that a test that starts a process names one in
its signature and is marked `sitl` for it (pytest -m "not sitl" is then a unit run that starts none). Under CI
hypothesis draws the same examples every run (derandomize), so a CI result is reproducible with CI=true; elsewhere
it explores afresh each run."""

import functools
import os
import signal
import subprocess
from collections import Counter
from collections.abc import Callable, Iterator

import pytest
from hypothesis import settings

from gcs_tools.simulator.fleet import FleetProcess
from gcs_tools.simulator.launcher import SitlProcess
from tests.support import ground_station, processes, warm_cache
from uvsitl.config import Config, load_config

# A suite started in the background of a non-interactive shell (`cmd &` in a script, as some CI runners do) inherits
# SIGINT ignored, and so would each child it starts, which then never sees a Ctrl-C: the tests that press one on a
# child need the default a terminal gives (a signal with a handler is reset to the default in a child).
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

settings.register_profile("ci", derandomize=True)
if os.environ.get("CI"):
    settings.load_profile("ci")


@pytest.hookimpl(optionalhook=True)  # xdist's hook: a run without xdist (-p no:xdist) does not know it
def pytest_xdist_setupnodes(config: pytest.Config) -> None:
    """warm_cache.warm_if_empty before xdist's workers start (they inherit what it sets): `make test`'s runs."""
    warm_cache.warm_if_empty(config.get_terminal_writer().line)


def pytest_sessionfinish(session: pytest.Session) -> None:
    """warm_cache.forget, by the controller that warmed."""
    if not hasattr(session.config, "workerinput"):
        warm_cache.forget()


# the fixtures that start a process (the last five are gcs_tools' pytest plugin's; uvsitl_fleet is the session's
# fleet process, which fleet_running and the plugin's uvsitl_fleet_* take vehicles from)
PROCESS_FIXTURES = frozenset({"sitl", "running", "spawn", "python", "uvsitl", "uvgcs", "uvsitl_process",
                              "uvsitl_vehicle", "uvsitl_fleet", "uvsitl_fleet_sitl", "uvsitl_fleet_vehicle"})


@pytest.hookimpl(tryfirst=True)  # before -m deselects by marker
def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Mark `sitl` each test that uses one of PROCESS_FIXTURES, itself or through another fixture. A module that
    starts processes by other means (a rig's own SitlProcess, make, MAVSDK) marks itself with pytestmark.

    Then the modules marked `long` first, the rest by their count of tests (most first), each module's tests in
    their own order: xdist's workers take modules in this order (`make test` keeps it, --no-loadscope-reorder),
    so none ends the run alone with a long module of a few tests, which xdist's own order (by count) left last."""
    for item in items:
        if PROCESS_FIXTURES.intersection(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.sitl)
    module = {item: item.nodeid.split("::", 1)[0] for item in items}
    counts = Counter(module.values())
    long = {module[item] for item in items if item.get_closest_marker("long")}
    items.sort(key=lambda item: (module[item] not in long, -counts[module[item]]))


@pytest.fixture(scope="session")
def config() -> Config:
    return load_config()


@pytest.fixture(scope="module")
def sitl_process() -> SitlProcess:
    """The `uvsitl run` (not started) that `sitl` shares among a module's tests: the defaults; a module that wants
    other options overrides this fixture."""
    return SitlProcess()


@pytest.fixture(scope="module")
def sitl(sitl_process: SitlProcess) -> Iterator[SitlProcess]:
    """sitl_process, started once for the module's tests that name it, and stopped after the last of them with a
    clean exit (code 0) asserted."""
    sitl_process.start()
    yield sitl_process
    code = sitl_process.stop()
    assert code == 0, f"uvsitl run exited with code {code}: {list(sitl_process.output)[-5:]}"


@pytest.fixture(scope="session")
def running() -> Callable:
    """ground_station.running: a `uvsitl run` of the test's own for a with block, its clean exit asserted after."""
    return ground_station.running


@pytest.fixture(scope="session")
def fleet_running(uvsitl_fleet: FleetProcess) -> Callable:
    """ground_station.running with the vehicle taken from the session's fleet (the plugin's uvsitl_fleet): what a
    `uvsitl run` of the test's own flies, without a process start; for the tests not about the process (its
    signals, exit code, stdout, environment, first-run compile)."""
    return functools.partial(ground_station.running, fleet=uvsitl_fleet)


@pytest.fixture(scope="session")
def python() -> Callable:
    """processes.python: `python ARGS` in a fresh interpreter."""
    return processes.python


@pytest.fixture(scope="session")
def uvsitl() -> Callable:
    """processes.uvsitl: the `uvsitl` command as a user runs it."""
    return processes.uvsitl


@pytest.fixture(scope="session")
def uvgcs() -> Callable:
    """processes.uvgcs: the `uvgcs` command as a user runs it."""
    return processes.uvgcs


@pytest.fixture
def spawn() -> Iterator[Callable[..., subprocess.Popen]]:
    """Start a child process: subprocess.Popen(argv, **kwargs), stdout and stderr text pipes unless kwargs say
    otherwise; the test's children still running at its end are killed, the last started first."""
    children: list[subprocess.Popen] = []

    def start(argv: list, **kwargs) -> subprocess.Popen:
        children.append(subprocess.Popen(argv, **{"stdout": subprocess.PIPE, "stderr": subprocess.PIPE,
                                                  "text": True, **kwargs}))
        return children[-1]

    yield start
    for child in reversed(children):
        if child.poll() is None:
            child.kill()
        child.wait()
