"""A first run on a fresh machine compiles the numerical core for tens of seconds before the ready line: the
launcher (gcs_tools.simulator.launcher) waits that out once the child says so, and still gives up on a silent one.
A launcher gone without stopping its child leaves no vehicle flying."""

from __future__ import annotations

import io
import json
import os
import select
import signal
import sys
import time
from pathlib import Path

import pytest

from firmware_sim.jit import ANNOUNCE, COMPILED
from gcs_tools.simulator.launcher import (
    COMPILED_PREFIX,
    COMPILING_PREFIX,
    PARENT_FD_ENV,
    READY_PREFIX,
    SitlProcess,
    SitlStartError,
)
from uvsitl.cli.run import serve
from uvsitl.sitl import parent_watch

pytestmark = pytest.mark.sitl  # the launcher's tests start stand-in children

READY = f"{READY_PREFIX} sysid=1 mavlink=udp:127.0.0.1:1 out=none zenoh=off speedup=1"


def child(*lines_and_pauses: str | float) -> list[str]:
    """A stand-in child's argv: prints the lines and sleeps the pauses (s) in order, then idles until stopped."""
    steps = "".join(f"time.sleep({item})\n" if isinstance(item, float) else f"print({item!r}, flush=True)\n"
                    for item in lines_and_pauses)
    return [sys.executable, "-c", f"import time\n{steps}time.sleep(60)\n"]


def started(argv: list[str], ready_timeout_s: float, on_compile=None) -> SitlProcess:
    process = SitlProcess(ready_timeout_s=ready_timeout_s, on_compile=on_compile)
    process.argv = argv
    return process.start()


def test_the_launcher_knows_the_cores_announcements():
    assert ANNOUNCE.startswith(COMPILING_PREFIX)
    assert COMPILED.format(26.1).startswith(COMPILED_PREFIX)


def test_a_first_compile_longer_than_the_ready_timeout_is_waited_out_and_said():
    said: list[str] = []
    done = COMPILED.format(2.5)
    process = started(child("a warning", ANNOUNCE, 2.5, done, READY), ready_timeout_s=1.0, on_compile=said.append)
    try:
        assert process.ready_line == READY
        assert process.ready["mavlink"] == "udp:127.0.0.1:1"
        assert said == [ANNOUNCE, done]
    finally:
        process.stop()


def test_a_child_silent_past_the_ready_timeout_is_given_up_on_in_that_time():
    began_s = time.monotonic()
    with pytest.raises(SitlStartError, match="no ready line within 1 s"):
        started(child("a warning", 0.4, "another", 0.4, "a third", 30.0, READY), ready_timeout_s=1.0)
    # lines other than the announcement do not extend the wait: given up on long before the ready line would come
    assert time.monotonic() - began_s < 15.0


LAUNCHERS = {  # a launcher of each kind: it starts its child, prints the child's pid, and idles until killed
    "SitlProcess": """
import sys, time
from gcs_tools.simulator.launcher import SitlProcess
sitl = SitlProcess(["--summary-json", sys.argv[1] + "/vehicle-1.json"], speedup=1.0, tlog=sys.argv[1] + "/flight.tlog",
                   ready_timeout_s=60.0).start()
print(sitl.pid, flush=True)
time.sleep(120)
""",
    "FleetProcess": """
import sys, time
from gcs_tools.simulator.fleet import FleetProcess
fleet = FleetProcess(["--count", "1", "--speedup", "1", "--no-zenoh", "--summary-dir", sys.argv[1], "--tlog-dir",
                      sys.argv[1]]).start()
print(fleet.pid, flush=True)
time.sleep(120)
"""}


def test_the_launcher_and_its_child_name_the_same_pipe():
    assert PARENT_FD_ENV == parent_watch.PARENT_FD_ENV


@pytest.mark.parametrize("kind", sorted(LAUNCHERS))
def test_a_sitl_whose_launcher_was_killed_stops_by_itself_with_its_state_saved(tmp_path, spawn, kind):
    """A launcher SIGKILLed (a test runner killed without its clean-up) cannot stop its `uvsitl run` or `uvsitl
    fleet` (without a control channel), which flies in a session of its own; the pipe the launcher held ends
    with it, and the child stops as SIGTERM stops it: its summary says exit code 0, its tlog is on disk, and the
    process is gone."""
    summary = tmp_path / "vehicle-1.json"
    launcher = spawn([sys.executable, "-c", LAUNCHERS[kind], tmp_path])
    readable, _, _ = select.select([launcher.stdout], [], [], 90.0)
    line = launcher.stdout.readline() if readable else ""
    assert line.strip().isdigit(), (line, launcher.poll())
    sitl_pid = int(line)
    try:
        time.sleep(0.5)
        assert not summary.exists()  # flying
        launcher.kill()
        launcher.wait()
        deadline = time.monotonic() + 30.0
        while gone(sitl_pid) is False and time.monotonic() < deadline:
            time.sleep(0.05)
        assert gone(sitl_pid)
        assert json.loads(summary.read_text())["exit_code"] == 0
        assert [tlog.stat().st_size > 0 for tlog in tmp_path.glob("*.tlog")] == [True]
    finally:
        if not gone(sitl_pid):
            os.kill(sitl_pid, signal.SIGKILL)


def gone(pid: int) -> bool:
    """The process has exited (a zombie no one has reaped yet counts as exited)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()[0] == "Z"
    except OSError:
        return True


def test_a_parent_pipe_that_is_not_ones_launchers_is_said_and_ignored(monkeypatch, caplog):
    """A UVSITL_PARENT_FD that is not a pipe handed down by this process's parent (a variable another program
    set, a number past any descriptor) is logged and not watched, its descriptor left open; the variable is taken
    out, so no process started from this one reads it either."""
    read_end, write_end = os.pipe()
    try:
        for value in ("not a number", "99999999999999999999:1", f"0:{os.getppid()}", f"{read_end}:{os.getpid()}",
                      f"{write_end}:{os.getppid()}"):
            monkeypatch.setenv(PARENT_FD_ENV, value)
            caplog.clear()
            with caplog.at_level("WARNING", logger="uvsitl.sitl"):
                assert parent_watch.watch_parent() is None, value
            assert PARENT_FD_ENV not in os.environ
            assert "not a pipe from this process's launcher" in caplog.text
        os.fstat(read_end)  # still open
    finally:
        os.close(read_end)
        os.close(write_end)


def test_a_ready_line_nobody_reads_stops_the_run_at_once_which_still_finishes(monkeypatch):
    """A launcher gone while the vehicle was built leaves its stdout a broken pipe: the ready line cannot be
    printed, and the run is asked to stop before it starts, then run (its clean-up saves its state)."""

    class Broken(io.StringIO):
        def write(self, text: str) -> int:
            raise BrokenPipeError(32, "Broken pipe")

    class Server:
        stopped, ran = False, False

        def ready_line(self) -> str:
            return "uvsitl ready: test"

        def request_stop(self, *_: object) -> None:
            Server.stopped = True

        def run(self) -> int:
            Server.ran = Server.stopped  # asked to stop before it ran
            return 0

    monkeypatch.setattr(sys, "stdout", Broken())
    handlers = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        server, code = serve(Server)
    finally:  # serve() leaves both ignored, and the processes this one starts would inherit that
        for sig, handler in handlers.items():
            signal.signal(sig, handler)
    assert (code, Server.ran) == (0, True)
    assert sys.stdout.write("fine") == 4  # the rest of the process writes to nowhere
    sys.stdout.close()
