"""Start a real `uvsitl run` on a free loopback port (it binds port 0), wait for its ready line, stop it.

Shared by the pytest fixtures and the demo so both drive the same process a user would start.
"""

from __future__ import annotations

import contextlib
import json
import os
import queue
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
import weakref
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

from gcs_tools.errors import GcsError

READY_PREFIX = "uvsitl ready:"
COMPILING_PREFIX = "compiling the numerical core"  # a first run's line before it compiles (docs/sitl.md)
COMPILED_PREFIX = "compiled the numerical core"  # ... and after, with the time it took
PARENT_FD_ENV = "UVSITL_PARENT_FD"  # "FD:PID": the pipe whose end stops a `uvsitl run` child (uvsitl.sitl.parent_watch)
FIRST_COMPILE_TIMEOUT_S = 600.0  # wall s the ready line may take once that line is out: tens of s on 2 cores


class SitlStartError(GcsError):
    """The SITL process exited or stayed silent before printing its ready line."""


def parse_ready_line(line: str) -> dict[str, str]:
    """The key=value endpoints of a "uvsitl ready: k=v k=v ..." line."""
    if not line.startswith(READY_PREFIX):
        raise ValueError(f"not a ready line: {line!r}")
    fields = (item.partition("=") for item in line[len(READY_PREFIX):].split())
    return {key: value for key, sep, value in fields if sep}


def mavlink_client_url(endpoint: str) -> str:
    """The pymavlink URL a ground station uses to reach a "udp:HOST:PORT" listen endpoint."""
    scheme, _, address = endpoint.partition(":")
    if scheme != "udp" or not address:
        raise ValueError(f"unsupported MAVLink endpoint {endpoint!r}")
    return f"udpout:{address}"


def run_options(port: int, speedup: float, args: Sequence[str] = (), tlog: str | Path | None = None,
                zenoh: bool = False) -> list[str]:
    """The options of a loopback-only `uvsitl run` on port: no stream target unless args name one (not 14550),
    faster than real time, and no Zenoh unless zenoh (then args say where it listens or connects); args last, so
    they win."""
    outs = [] if "--mavlink-out" in args else ["--mavlink-out", "none"]
    options = ["--mavlink-listen", f"udp:127.0.0.1:{port}", *outs, *([] if zenoh else ["--no-zenoh"]),
               "--speedup", f"{speedup:g}"]
    if tlog is not None:
        options += ["--tlog", str(tlog)]
    return options + list(args)


def sitl_command(port: int, speedup: float, args: Sequence[str] = (), tlog: str | Path | None = None,
                 zenoh: bool = False) -> list[str]:
    """The argv of that `uvsitl run` (run_options) in this interpreter."""
    return [sys.executable, "-m", "uvsitl.cli", "run", *run_options(port, speedup, args, tlog, zenoh)]


def summary_json_arg(argv: Sequence[str]) -> str | None:
    """The FILE of a `--summary-json FILE` (or `--summary-json=FILE`) among argv, if given."""
    for i, arg in enumerate(argv):
        if arg == "--summary-json" and i + 1 < len(argv):
            return argv[i + 1]
        if arg.startswith("--summary-json="):
            return arg.partition("=")[2]
    return None


class SummaryFile:
    """Where a run writes its --summary-json (docs/sitl.md): the file its options name, else a temporary one of
    ours, added to them (argv) and removed once read."""

    def __init__(self, options: Sequence[str]) -> None:
        own = summary_json_arg(options)
        self._dir: str | None = None  # the temporary directory of path, when it is ours
        if own is None:
            self._dir = tempfile.mkdtemp(prefix="uvsitl-summary-")
            self.path = Path(self._dir, "summary.json")
            self.argv = [*options, "--summary-json", str(self.path)]
        else:
            self.path, self.argv = Path(own), list(options)

    def collect(self, read: bool = True) -> dict | None:
        """The run's figures (None when not read, or when the run wrote none) and our temporary directory gone."""
        figures = None
        if read:
            try:
                figures = json.loads(self.path.read_text(encoding="utf-8"))
            except (OSError, ValueError):
                figures = None
        if self._dir is not None:
            shutil.rmtree(self._dir, ignore_errors=True)
            self._dir = None
        return figures


def stop_child(proc: subprocess.Popen, timeout_s: float = 5.0) -> int:
    """SIGINT (a uvsitl or ArduPilot process flushes its logs on it), then SIGTERM, then SIGKILL, each given
    timeout_s, until the child exits; its exit code."""
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
        if proc.poll() is not None:
            break
        proc.send_signal(sig)
        try:
            proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            continue
    return proc.wait()


class SitlProcess:
    """A running `uvsitl run` child process; a context manager that always stops it.

    ``args`` are extra `uvsitl run` options (e.g. ["--set", "vehicle.N=4"]); the output of the child is
    kept (last lines) for error messages. ``figures`` is None until stop(), then the run's --summary-json
    document (docs/sitl.md; a temporary file unless args name one; None if the child was killed before
    writing it). The child runs in its own session so a Ctrl-C in the terminal reaches only us, and we
    stop it in order (SIGINT, then SIGTERM, then SIGKILL); it watches a pipe of ours, so it stops by itself (as
    SIGTERM stops it) when this process is gone without stopping it. A stopped process can be started again.
    """

    def __init__(self, args: Sequence[str] = (), speedup: float = 10.0, tlog: str | Path | None = None,
                 ready_timeout_s: float = 30.0, port: int = 0, zenoh: bool = False,
                 on_compile: Callable[[str], None] | None = None):
        self.argv = sitl_command(port, speedup, args, tlog, zenoh)
        self.ready_timeout_s = ready_timeout_s
        self.on_compile = on_compile  # given each first-run compile line of the child: progress for a person waiting
        self.speedup = speedup
        self.ready: dict[str, str] = {}
        self.ready_line = ""  # the ready line as printed
        self.output: deque[str] = deque(maxlen=200)
        self.figures: dict | None = None
        self._summary: SummaryFile | None = None
        self._lines: queue.Queue[str | None] = queue.Queue()
        self._proc: subprocess.Popen | None = None
        self._reader: threading.Thread | None = None
        self._lifeline = Lifeline()  # the pipe the child stops at the end of

    @property
    def mavlink_url(self) -> str:
        """Where a ground station connects (pymavlink URL), from the ready line."""
        return mavlink_client_url(self.ready["mavlink"])

    @property
    def pid(self) -> int | None:
        return self._proc.pid if self._proc else None

    @property
    def running(self) -> bool:
        """Started and not exited yet."""
        return self._proc is not None and self._proc.poll() is None

    def wait(self, timeout_s: float | None = None) -> int | None:
        """Wait until the child exits by itself (a `--duration` run; timeout_s None: however long that takes);
        its exit code, None when not started or still running after timeout_s (s, wall)."""
        if self._proc is None:
            return None
        try:
            return self._proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            return None

    def start(self) -> "SitlProcess":
        """Spawn the process and block until its ready line (SitlStartError on exit or timeout).

        Starting one that is already running does nothing, so `with SitlProcess(...).start()` is safe; one
        that has exited is collected first (its figures), then started afresh.
        """
        if self._proc is not None:
            if self._proc.poll() is None:
                return self
            self.stop()
        self._lines, self.ready, self.figures = queue.Queue(), {}, None
        self.output.clear()
        self._summary = SummaryFile(self.argv)
        try:
            with self._lifeline.handed() as (watch_env, watched):
                self._proc = subprocess.Popen(self._summary.argv, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                              stderr=subprocess.STDOUT, text=True, start_new_session=True,
                                              env=dict(os.environ, PYTHONUNBUFFERED="1", **watch_env),
                                              pass_fds=watched)
        except BaseException:
            self._summary.collect(read=False)
            raise
        self._reader = threading.Thread(target=self._read_output, name="uvsitl-output", daemon=True)
        self._reader.start()
        try:
            self.ready_line = self._wait_ready()
            self.ready = parse_ready_line(self.ready_line)
        except BaseException:
            self.stop()
            raise
        return self

    def _read_output(self) -> None:
        assert self._proc is not None and self._proc.stdout is not None
        for raw in self._proc.stdout:
            line = raw.rstrip("\n")
            self.output.append(line)
            self._lines.put(line)
        self._lines.put(None)

    def _wait_ready(self) -> str:
        """The ready line, waited for ready_timeout_s (wall s), or FIRST_COMPILE_TIMEOUT_S from the line that says
        a first run is compiling the numerical core (a fresh machine's start, not a hang)."""
        wait_s, began_s = self.ready_timeout_s, time.monotonic()
        while True:
            try:
                line = self._lines.get(timeout=max(0.0, began_s + wait_s - time.monotonic()))
            except queue.Empty:
                raise SitlStartError(f"uvsitl run printed no ready line within {wait_s:g} s"
                                     f"{self._tail()}") from None
            if line is None:
                raise SitlStartError(f"uvsitl run exited with code {self._proc.wait()} before it was ready"
                                     f"{self._tail()}")
            if line.startswith(READY_PREFIX):
                return line
            if line.startswith(COMPILING_PREFIX):
                wait_s, began_s = max(self.ready_timeout_s, FIRST_COMPILE_TIMEOUT_S), time.monotonic()
            if self.on_compile is not None and line.startswith((COMPILING_PREFIX, COMPILED_PREFIX)):
                self.on_compile(line)

    def _tail(self) -> str:
        return (": " + " | ".join(list(self.output)[-5:])) if self.output else ""

    def stop(self, timeout_s: float = 5.0) -> int | None:
        """Stop the child (SIGINT so it flushes its tlog, then harder) and read its figures; its exit code."""
        proc = self._proc
        if proc is None:
            return None
        code = stop_child(proc, timeout_s)
        self._lifeline.close()
        if self._reader is not None:
            self._reader.join(timeout=2.0)
        if proc.stdout is not None and not (self._reader and self._reader.is_alive()):
            proc.stdout.close()
        if self._summary is not None:
            self.figures = self._summary.collect()
            self._summary = None
        return code

    def __enter__(self) -> "SitlProcess":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()


class Lifeline:
    """The pipe a launched `uvsitl` child stops at the end of (uvsitl.sitl.parent_watch): its write end held here
    until close() (once the child has exited) and in no process this one forks, so the pipe ends when this
    process is gone, however it ended, and no later than that."""

    def __init__(self) -> None:
        self._fd: int | None = None  # the write end

    @contextmanager
    def handed(self) -> Iterator[tuple[dict[str, str], tuple[int, ...]]]:
        """A new pipe (an earlier one closed) for the child spawned inside the block: the environment entry that
        names it and the descriptors to pass (Popen's pass_fds). The read end is closed here after the block;
        the write end too when the spawn fails."""
        self.close()
        read_end, self._fd = os.pipe()
        _lifelines.add(self)
        try:
            yield {PARENT_FD_ENV: f"{read_end}:{os.getpid()}"}, (read_end,)
        except BaseException:
            self.close()
            raise
        finally:
            os.close(read_end)

    def close(self) -> None:
        """The write end closed, if open: the child stops (if it still runs) as on SIGTERM."""
        fd, self._fd = self._fd, None
        if fd is not None:
            with contextlib.suppress(OSError):
                os.close(fd)


_lifelines: weakref.WeakSet[Lifeline] = weakref.WeakSet()  # every pipe handed out, for _drop_lifelines_in_child


def _drop_lifelines_in_child() -> None:
    """In a process forked from this one (multiprocessing's fork), every child's pipe closed: only the launcher
    holds a write end, so its children stop when it is gone, whatever it forked."""
    for lifeline in list(_lifelines):
        lifeline.close()


if hasattr(os, "register_at_fork"):  # POSIX
    os.register_at_fork(after_in_child=_drop_lifelines_in_child)
