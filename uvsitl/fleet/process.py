"""The vehicles of one fleet process: each built from `uvsitl run` options as that command builds it, all flown on
one host (uvsitl.fleet.host), their Zenoh planes on sessions shared where their settings allow
(uvsitl.links.zenoh_sessions); with a control channel (stdin), vehicles added and stopped on request.

The control channel takes one command a line and answers each with one line on stdout, in order:

    add RUN_OPTIONS   ->  uvsitl fleet added vehicle K: uvsitl ready: sysid=... (the vehicle's ready line)
    stop K            ->  uvsitl fleet stopped vehicle K: code=C     (saved, closed, its summary written)
    (a mistake)       ->  uvsitl fleet error: ONE LINE

A vehicle's summary line (`stopped at t=...`, as `uvsitl run` logs at its end) is on stderr before the reply to
its stop, or the notice of its end below.

RUN_OPTIONS are `uvsitl run`'s, split as a shell would; the vehicle is configured from them alone (--vehicle,
--environment, --config and --set included), as `uvsitl run RUN_OPTIONS` would be. A vehicle that ends by itself
(--duration, a fault) is told of, unasked, as `uvsitl fleet exited vehicle K: code=C`. The end of stdin stops the
fleet: a fleet whose controller is gone does not linger.
"""

from __future__ import annotations

import argparse
import logging
import os
import shlex
import signal
import sys
from collections.abc import Callable
from dataclasses import dataclass

import zenoh

from firmware_sim.errors import UvsitlError
from gcs_tools.simulator.launcher import parse_ready_line
from uvsitl.config import Config
from uvsitl.fleet.host import Host
from uvsitl.fleet.log_tag import VEHICLE
from uvsitl.fleet.table import table
from uvsitl.fleet.wake_slice import request as request_short_slice
from uvsitl.links.zenoh_sessions import SessionPool
from uvsitl.links.zenoh_settings import resolve_settings
from uvsitl.links.zenoh_telemetry import ZenohTelemetry
from uvsitl.sitl.parent_watch import watch_parent
from uvsitl.sitl.summary import summary_line
from uvsitl.sitl.vehicle import Sitl

log = logging.getLogger("uvsitl.sitl")

ADDED = "uvsitl fleet added vehicle {key}: {ready}"
STOPPED = "uvsitl fleet stopped vehicle {key}: code={code}"
EXITED = "uvsitl fleet exited vehicle {key}: code={code}"
ERROR = "uvsitl fleet error: {text}"
COMMANDS = "add RUN_OPTIONS, stop K"


class OptionsError(UvsitlError):
    """RUN_OPTIONS that `uvsitl run` would refuse."""


class _RunParser(argparse.ArgumentParser):
    """`uvsitl run`'s options, a mistake raised as OptionsError (one line) instead of printed and exited on."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise OptionsError(message)


def run_parser() -> argparse.ArgumentParser:
    """The parser of `uvsitl run`'s options (the configuration's and the run's own)."""
    from uvsitl.cli import add_config_arguments
    from uvsitl.cli.run import add_arguments

    parser = _RunParser(prog="uvsitl run", allow_abbrev=False, add_help=False)
    add_config_arguments(parser)
    add_arguments(parser)
    return parser


@dataclass
class _Member:
    sitl: Sitl
    summary_json: str | None


class Fleet:
    """The vehicles of this process. router: the endpoint vehicles connect to as clients (None: no Zenoh);
    router_session: that router, when this process runs it (its vehicles then declare on it directly); busy_wait:
    the host spins through the short gaps between its looks (uvsitl.fleet.host)."""

    def __init__(self, router: str | None, router_session: zenoh.Session | None, control: bool,
                 busy_wait: bool = False) -> None:
        self.router, self.router_session, self.control = router, router_session, control
        self.host = Host(self._exited, busy_wait=busy_wait)
        self.pool = SessionPool()
        self._parser = run_parser()
        self._members: dict[int, _Member] = {}
        self._ended: dict[int, int] = {}  # key -> exit code, of the vehicles that ended or were stopped
        self._next_key = 1
        self._pending = b""  # a control line read in part

    def run(self, start: list[tuple[int, list[str]]]) -> int:
        """Build and fly the vehicles start names (key, RUN_OPTIONS), each ready line printed, then the table
        and the fleet's ready line; until SIGINT or SIGTERM (with a control channel: or stdin's end; without:
        or every vehicle's end). Exit code 0 when every vehicle started and stopped cleanly."""
        host = self.host
        previous = {sig: signal.signal(sig, host.request_stop) for sig in (signal.SIGINT, signal.SIGTERM)}
        previous_wakeup = signal.set_wakeup_fd(host.wake_fd(), warn_on_full_buffer=False)
        watch_parent()  # a launcher's fleet stops with it (its end SIGTERMs this process)
        try:
            rows = []
            for key, argv in start:
                if host.stop_requested:
                    break
                try:
                    sitl = self.add(key, argv)
                except (UvsitlError, OSError) as exc:
                    print(f"uvsitl fleet: vehicle {key} did not start: {exc}", file=sys.stderr, flush=True)
                    continue
                print(sitl.ready_line(), flush=True)
                rows.append((sitl.sysid, os.getpid(), parse_ready_line(sitl.ready_line())))
            if rows or self.control:
                print(table(rows), flush=True)
                print(f"uvsitl fleet ready: count={len(rows)} router={self.router or 'off'}", flush=True)
                if self.control:
                    host.watch(sys.stdin, self._on_control)
                if len(host) or self.control:
                    request_short_slice()  # the loop thread's alone: it wakes at its deadlines (uvsitl.fleet.wake_slice)
                    host.run()
        finally:
            for key, code in host.close().items():
                self._finish(key, code)
            self.pool.close()
            signal.set_wakeup_fd(previous_wakeup)
            for sig, handler in previous.items():
                signal.signal(sig, handler)
        started = len(rows) == len(start)
        return 0 if started and all(code == 0 for code in self._ended.values()) else 1

    def add(self, key: int, argv: list[str]) -> Sitl:
        """Build vehicle key from RUN_OPTIONS argv, as `uvsitl run` would, and fly it (UvsitlError, OSError if it
        cannot be built). Its kernels compiled whatever its speedup: unlike a paced `uvsitl run` the fleet never
        enters firmware_sim.jit.plain_python, where a hundred vehicles' spans would take about twice the CPU."""
        from uvsitl.cli import configure
        from uvsitl.cli.run import prepare

        args = self._parser.parse_args(argv)
        token = VEHICLE.set(key)
        try:
            config = configure(args)
            config, options, instance, key_warning = prepare(args, config)
            if key_warning:
                log.warning("%s", key_warning)
            sitl = Sitl(config, options, self._zenoh(config, args, instance), hosted=True)
        finally:
            VEHICLE.reset(token)
        self.host.add(key, sitl)
        self._members[key] = _Member(sitl, args.summary_json)
        self._next_key = max(self._next_key, key + 1)
        return sitl

    def _zenoh(self, config: Config, args: argparse.Namespace, instance: int) -> Callable[[int], ZenohTelemetry | None]:
        """What opens a vehicle's Zenoh plane (uvsitl.cli.run.zenoh_factory's, on the pool's sessions; the
        router's own session for its clients)."""
        from uvsitl.cli.run import zenoh_overrides

        if args.no_zenoh:
            return lambda sysid: None
        overrides = zenoh_overrides(args)

        def open_plane(sysid: int) -> ZenohTelemetry:
            settings = resolve_settings(config, overrides, instance, sysid)
            if self.router_session is not None and settings.mode == "client" and settings.connect == (self.router,):
                self.pool.adopt(settings, self.router_session)
            return self.pool.telemetry(settings)

        return open_plane

    def stop(self, key: int) -> int:
        """Stop vehicle key (state saved, files closed, its summary written); its exit code."""
        return self._finish(key, self.host.remove(key))

    def _exited(self, key: int, sitl: Sitl, code: int) -> None:
        """The host's report of a vehicle that ended by itself."""
        code = self._finish(key, code)
        print(f"uvsitl fleet: vehicle {key} exited with code {code}", file=sys.stderr, flush=True)
        print(EXITED.format(key=key, code=code), flush=True)
        if not self.control and not len(self.host):
            print("uvsitl fleet: every vehicle has exited", file=sys.stderr, flush=True)
            self.host.request_stop()

    def _finish(self, key: int, code: int) -> int:
        """A vehicle that stopped: its summary line logged and --summary-json written; its exit code (1 when the
        summary cannot be written)."""
        from uvsitl.cli.run import write_summary

        member = self._members.pop(key)
        token = VEHICLE.set(key)
        try:
            figures = member.sitl.figures()
            log.info("%s", summary_line(figures))
            code = write_summary(member.summary_json, figures, code)
        finally:
            VEHICLE.reset(token)
        self._ended[key] = code
        return code

    def _on_control(self) -> None:
        """Read what stdin has; answer each whole line; at its end, stop the fleet."""
        data = os.read(sys.stdin.fileno(), 65536)
        if not data:
            self.host.unwatch(sys.stdin)
            self.host.request_stop()
            return
        *lines, self._pending = (self._pending + data).split(b"\n")
        for line in lines:
            print(self.command(line.decode(errors="replace").strip()), flush=True)

    def command(self, line: str) -> str:
        """The reply to one control line (module docstring)."""
        try:
            words = shlex.split(line)
        except ValueError as exc:
            return ERROR.format(text=f"cannot split {line!r}: {exc}")
        if not words:
            return ERROR.format(text=f"an empty line; commands: {COMMANDS}")
        verb, rest = words[0], words[1:]
        try:
            if verb == "add":
                key = self._next_key
                sitl = self.add(key, rest)
                return ADDED.format(key=key, ready=sitl.ready_line())
            if verb == "stop" and len(rest) == 1 and rest[0].isdigit():
                key = int(rest[0])
                if key in self.host:
                    return STOPPED.format(key=key, code=self.stop(key))
                if key in self._ended:
                    return STOPPED.format(key=key, code=self._ended[key])
                return ERROR.format(text=f"no vehicle {key}")
        except (UvsitlError, OSError) as exc:
            return ERROR.format(text=str(exc))
        return ERROR.format(text=f"unknown command {line!r}; commands: {COMMANDS}")
