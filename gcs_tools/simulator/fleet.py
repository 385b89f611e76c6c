"""A running `uvsitl fleet` (many vehicles in one process) and the vehicles taken from it, one per test.

FleetProcess starts the fleet, waits for its "uvsitl fleet ready:" line and keeps its vehicles' ready lines; with
control, it adds vehicles on request (`add RUN_OPTIONS` on the fleet's stdin, docs/sitl.md) and hands each back as
a FleetVehicle: what SitlProcess is to its own `uvsitl run`, without a process of its own (its ready line, its log
lines, its figures after stop()). The pytest plugin's shared fleet and `uvsitl fleet --processes K` drive it.
"""

from __future__ import annotations

import os
import queue
import re
import shlex
import subprocess
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Sequence
from pathlib import Path

from gcs_tools.simulator.launcher import (COMPILED_PREFIX, COMPILING_PREFIX, FIRST_COMPILE_TIMEOUT_S, READY_PREFIX,
                                          Lifeline, SitlStartError, SummaryFile, mavlink_client_url,
                                          parse_ready_line, run_options, stop_child)

FLEET_READY_PREFIX = "uvsitl fleet ready:"
ADDED = re.compile(r"uvsitl fleet added vehicle (\d+): (uvsitl ready: .*)")
STOPPED = re.compile(r"uvsitl fleet stopped vehicle (\d+): code=(-?\d+)")
EXITED = re.compile(r"uvsitl fleet exited vehicle (\d+): code=(-?\d+)")
ERROR_PREFIX = "uvsitl fleet error: "
VEHICLE_LOG = re.compile(r"uvsitl: vehicle (\d+): (.*)")  # a log line the fleet wrote while flying vehicle K
SUMMARY_PREFIX = "uvsitl: INFO: stopped at t="  # a vehicle's summary line, written before its stop's reply
STOP_TIMEOUT_S = 30.0        # wall s a vehicle's stop may take: its files flushed on a busy machine
SUMMARY_WAIT_S = 5.0         # wall s the summary line may come after the reply (stderr and stdout read apart)


class FleetError(SitlStartError):
    """The fleet refused a command, did not answer it, or is gone."""


class FleetVehicle:
    """One vehicle of a FleetProcess: its ready line's endpoints (ready, mavlink_url), its log lines (output, as
    `uvsitl run` would have written them), its --summary-json document (figures, after stop()); a context manager
    that always stops it."""

    def __init__(self, fleet: FleetProcess, key: int, ready_line: str, summary: SummaryFile, speedup: float) -> None:
        self.fleet, self.key, self.speedup = fleet, key, speedup
        self.ready_line = ready_line
        self.ready = parse_ready_line(ready_line)
        self.output: deque[str] = deque(maxlen=200)
        self.figures: dict | None = None
        self.exit_code: int | None = None
        self._summary: SummaryFile | None = summary
        self._exited = threading.Event()
        self._summarised = threading.Event()  # its summary line is in output

    @property
    def mavlink_url(self) -> str:
        """Where a ground station connects (pymavlink URL), from the ready line."""
        return mavlink_client_url(self.ready["mavlink"])

    @property
    def pid(self) -> int | None:
        """The process that flies it: the fleet's."""
        return self.fleet.pid

    @property
    def running(self) -> bool:
        """Flying: not stopped, not ended by itself, and its fleet still running."""
        return not self._exited.is_set() and self.fleet.running

    def wait(self, timeout_s: float | None = None) -> int | None:
        """Wait until the vehicle ends by itself (a `--duration` run), its log lines read to its summary; its
        exit code, None if still flying after timeout_s (wall s)."""
        if not self._exited.wait(timeout_s):
            return None
        self._read_to_summary()
        return self.exit_code

    def stop(self, timeout_s: float = STOP_TIMEOUT_S) -> int | None:
        """Stop the vehicle (state saved, tlog flushed, its summary written) and read its figures; its exit code
        (None when the fleet is gone before saying)."""
        if not self._exited.is_set() and self.fleet.running:
            reply = self.fleet.command(f"stop {self.key}", timeout_s)
            stopped = STOPPED.fullmatch(reply)
            if stopped is None:
                raise FleetError(f"the fleet did not stop vehicle {self.key}: {reply}")
            self.ended(int(stopped.group(2)))
        if self._exited.is_set():
            self._read_to_summary()
        if self._summary is not None:
            self.figures = self._summary.collect(read=self._exited.is_set())
            self._summary = None
        return self.exit_code

    def ended(self, code: int) -> None:
        """The fleet says the vehicle stopped or ended, with exit code."""
        self.exit_code = code
        self._exited.set()

    def logged(self, text: str) -> None:
        """One of its log lines, read from the fleet's stderr."""
        self.output.append(text)
        if text.startswith(SUMMARY_PREFIX):
            self._summarised.set()

    def _read_to_summary(self) -> None:
        """Wait (SUMMARY_WAIT_S at most) for its summary line: the fleet writes it to stderr before its reply on
        stdout, but the two are read by threads of their own, so the reply can be read first."""
        self._summarised.wait(SUMMARY_WAIT_S if self.fleet.running else 0.0)

    def __enter__(self) -> FleetVehicle:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


class FleetProcess:
    """A running `uvsitl fleet` child process (args: its options; control: with --control, vehicles added on
    request); a context manager that always stops it, in order (SIGINT, SIGTERM, SIGKILL).

    ready holds the ready line's fields of every vehicle it flew from the start, by system id (ready_lines the
    lines); output the last lines of its stderr that belong to no vehicle handed out (echo_stderr: every line
    is also written to our stderr, as it comes). on_compile hears each first-run compile line; on_exit(key, code)
    of each vehicle that ends by itself (from a reader thread)."""

    def __init__(self, args: Sequence[str] = (), control: bool = False, ready_timeout_s: float = 60.0,
                 on_compile: Callable[[str], None] | None = None,
                 on_exit: Callable[[int, int], None] | None = None, echo_stderr: bool = False) -> None:
        self.argv = [sys.executable, "-m", "uvsitl.cli", "fleet", *args, *(["--control"] if control else [])]
        self.control = control
        self.ready_timeout_s = ready_timeout_s
        self.on_compile, self.on_exit, self.echo_stderr = on_compile, on_exit, echo_stderr
        self.ready: dict[int, dict[str, str]] = {}
        self.ready_lines: list[str] = []
        self.output: deque[str] = deque(maxlen=200)
        self._vehicles: dict[int, FleetVehicle] = {}
        self._early: dict[int, list[str]] = {}  # log lines of a vehicle not handed out yet (stderr is another pipe)
        self._output_lock = threading.Lock()
        self._proc: subprocess.Popen | None = None
        self._started = threading.Event()      # the fleet's ready line came
        self._gone = threading.Event()         # its stdout closed: it exited
        self._replies: queue.Queue[str | None] = queue.Queue()
        self._command_lock = threading.Lock()
        self._compile_seen_s = -float("inf")  # when a first-run compile line last came (monotonic s)
        self._readers: list[threading.Thread] = []
        self._lifeline = Lifeline()  # the pipe the fleet stops at the end of, whether or not it has control

    @property
    def pid(self) -> int | None:
        return self._proc.pid if self._proc else None

    @property
    def running(self) -> bool:
        return self._proc is not None and self._proc.poll() is None

    @property
    def returncode(self) -> int | None:
        return self._proc.poll() if self._proc else None

    def start(self) -> FleetProcess:
        """Spawn the fleet and block until its ready line (SitlStartError on exit or timeout); once only."""
        if self._proc is not None:
            return self
        with self._lifeline.handed() as (watch_env, watched):
            self._proc = subprocess.Popen(self.argv, stdin=subprocess.PIPE if self.control else subprocess.DEVNULL,
                                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                          env=dict(os.environ, PYTHONUNBUFFERED="1", **watch_env),
                                          start_new_session=True, pass_fds=watched)
        self._readers = [threading.Thread(target=self._read_stdout, name="uvsitl-fleet-stdout", daemon=True),
                         threading.Thread(target=self._read_stderr, name="uvsitl-fleet-stderr", daemon=True)]
        for reader in self._readers:
            reader.start()
        try:
            if not self._wait(self._started, self.ready_timeout_s):
                raise SitlStartError(self._failure("printed no fleet ready line within "
                                                   f"{self.ready_timeout_s:g} s"))
        except BaseException:
            self.stop()
            raise
        return self

    def add(self, args: Sequence[str] = (), speedup: float = 10.0, tlog: str | Path | None = None,
            ready_timeout_s: float = 30.0, port: int = 0, zenoh: bool = False) -> FleetVehicle:
        """A fresh vehicle, as `uvsitl run` with these options flies it (gcs_tools.simulator.launcher.run_options:
        loopback port, no stream target, no Zenoh unless zenoh); FleetError if the fleet refuses it."""
        summary = SummaryFile(run_options(port, speedup, args, tlog, zenoh))
        try:
            reply = self.command("add " + shlex.join(summary.argv), ready_timeout_s)  # split as a shell would
            added = ADDED.fullmatch(reply)
            if added is None:
                raise FleetError(f"the fleet did not add the vehicle: {reply.removeprefix(ERROR_PREFIX)}")
        except BaseException:
            summary.collect(read=False)
            raise
        vehicle = FleetVehicle(self, int(added.group(1)), added.group(2), summary, speedup)
        with self._output_lock:
            for text in self._early.pop(vehicle.key, ()):
                vehicle.logged(text)
            self._vehicles[vehicle.key] = vehicle
        return vehicle

    def command(self, line: str, timeout_s: float) -> str:
        """Send one control line and return the fleet's answer (FleetError when it says nothing within timeout_s,
        longer while it compiles on a first run, or exits)."""
        if not self.control or not self.running:
            raise FleetError(self._failure("takes no commands (not started with control, or exited)"))
        with self._command_lock:
            assert self._proc is not None and self._proc.stdin is not None
            sent_s = time.monotonic()
            try:
                self._proc.stdin.write(line + "\n")
                self._proc.stdin.flush()
            except (BrokenPipeError, ValueError):
                raise FleetError(self._failure("is gone")) from None
            while True:
                wait_s = sent_s + timeout_s - time.monotonic()
                if self._compile_seen_s >= sent_s:
                    wait_s = max(wait_s, self._compile_seen_s + FIRST_COMPILE_TIMEOUT_S - time.monotonic())
                try:
                    reply = self._replies.get(timeout=max(0.0, min(wait_s, 1.0)))
                except queue.Empty:
                    if wait_s <= 0:
                        raise FleetError(self._failure(f"did not answer {line.split()[0]!r} within "
                                                       f"{timeout_s:g} s")) from None
                    continue
                if reply is None:
                    raise FleetError(self._failure(f"exited before answering {line.split()[0]!r}"))
                return reply

    def exits(self) -> dict[int, int]:
        """The exit codes of the added vehicles that have ended, by key."""
        return {key: v.exit_code for key, v in self._vehicles.items() if v.exit_code is not None}

    def stop(self, timeout_s: float = 10.0) -> int | None:
        """Stop the fleet (SIGINT: every vehicle saved and closed; then harder); its exit code."""
        if self._proc is None:
            return None
        if self._proc.stdin is not None:
            try:
                self._proc.stdin.close()
            except OSError:
                pass
        code = stop_child(self._proc, timeout_s)
        self._lifeline.close()
        for reader in self._readers:
            reader.join(timeout=2.0)
        for stream in (self._proc.stdout, self._proc.stderr):
            if stream is not None and not any(r.is_alive() for r in self._readers):
                stream.close()
        return code

    def _wait(self, event: threading.Event, timeout_s: float) -> bool:
        """Wait for event up to timeout_s, or FIRST_COMPILE_TIMEOUT_S from a first-run compile line; False when
        the fleet exited or time ran out first."""
        began_s = time.monotonic()
        while not event.is_set():
            if self._gone.is_set():
                return False
            limit = began_s + timeout_s
            if self._compile_seen_s >= began_s:
                limit = max(limit, self._compile_seen_s + FIRST_COMPILE_TIMEOUT_S)
            if time.monotonic() >= limit:
                return False
            event.wait(0.1)
        return True

    def _failure(self, what: str) -> str:
        code = self.returncode
        tail = " | ".join(list(self.output)[-5:])
        return (f"uvsitl fleet {what}" + (f" (exit code {code})" if code is not None else "")
                + (f": {tail}" if tail else ""))

    def _read_stdout(self) -> None:
        """The fleet's stdout: ready lines, the table, its ready line, the vehicles that ended, command answers."""
        assert self._proc is not None and self._proc.stdout is not None
        for raw in self._proc.stdout:
            line = raw.rstrip("\n")
            exited = EXITED.fullmatch(line)
            if exited is not None:
                key, code = int(exited.group(1)), int(exited.group(2))
                vehicle = self._vehicles.get(key)
                if vehicle is not None:
                    vehicle.ended(code)
                if self.on_exit is not None:
                    self.on_exit(key, code)
            elif not self._started.is_set():
                if line.startswith(READY_PREFIX):
                    fields = parse_ready_line(line)
                    self.ready[int(fields["sysid"])] = fields
                    self.ready_lines.append(line)
                elif line.startswith(FLEET_READY_PREFIX):
                    self._started.set()
            elif line.startswith(("uvsitl fleet added ", "uvsitl fleet stopped ", ERROR_PREFIX)):
                self._replies.put(line)
        self._gone.set()
        self._replies.put(None)

    def _read_stderr(self) -> None:
        """The fleet's stderr: each vehicle's log lines to that vehicle's output, as `uvsitl run` writes them;
        the rest kept here; first-run compile lines noted (they lengthen the waits) and passed on."""
        assert self._proc is not None and self._proc.stderr is not None
        for raw in self._proc.stderr:
            line = raw.rstrip("\n")
            if self.echo_stderr:
                print(line, file=sys.stderr, flush=True)
            tagged = VEHICLE_LOG.fullmatch(line) if self.control else None
            if tagged is None:
                self.output.append(line)
            else:
                key, text = int(tagged.group(1)), "uvsitl: " + tagged.group(2)
                with self._output_lock:
                    vehicle = self._vehicles.get(key)
                    if vehicle is not None:
                        vehicle.logged(text)
                    else:
                        self._early.setdefault(key, []).append(text)
            if line.startswith((COMPILING_PREFIX, COMPILED_PREFIX)):
                self._compile_seen_s = time.monotonic()
                if self.on_compile is not None:
                    self.on_compile(line)

    def __enter__(self) -> FleetProcess:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()
