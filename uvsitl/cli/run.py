"""Run the simulated vehicle: an ArduSub-compatible MAVLink vehicle over UDP (and Zenoh telemetry, Foxglove).

Listens on udp:127.0.0.1:14551 + 10*instance and answers every ground station that sends to it, and
streams to udp:127.0.0.1:14550 + 10*instance (QGroundControl and MAVProxy listen there). Prints one
"uvsitl ready: ..." line once it is served; SIGINT or SIGTERM stop it cleanly (exit 0).
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import os
import signal
import sys
from collections.abc import Callable
from contextlib import nullcontext
from pathlib import Path
from typing import TYPE_CHECKING, Protocol, TypeVar

from firmware_sim.errors import UvsitlError
from firmware_sim.jit import plain_python
from uvsitl.sitl import files
from uvsitl.links import signing
from gcs_tools.logs.foxglove_topics import AddressError, parse_address
from gcs_tools.log_lines import StderrHandler
from uvsitl.config import Config
from uvsitl.links.mavlink_udp import Address, parse_endpoint
from uvsitl.links.zenoh_settings import ZenohOverrides, resolve_settings
from uvsitl.sitl.options import SitlOptions
from uvsitl.sitl.parent_watch import watch_parent

if TYPE_CHECKING:
    from uvsitl.links.zenoh_telemetry import ZenohTelemetry

LISTEN_PORT = 14551
OUT_PORT = 14550
PORT_STEP = 10
MAX_INSTANCE = 5000


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of `uvsitl run` (values are checked in run(), so every mistake is one line)."""
    p.add_argument("--instance", default="0", metavar="I",
                   help="instance number: ports + 10*I, system id I+1 (default 0)")
    p.add_argument("--sysid", metavar="N", help="MAVLink system id 1-255 (default: instance + 1)")
    p.add_argument("--speedup", metavar="S", help="simulated seconds per wall second, or 'max' (default: sitl.speedup)")
    p.add_argument("--mavlink-listen", metavar="udp:HOST:PORT",
                   help="where ground stations send to (default udp:127.0.0.1:14551 + 10*I; port 0: any free port)")
    p.add_argument("--mavlink-out", action="append", metavar="udp:HOST:PORT",
                   help="stream target, repeatable, or 'none' (default udp:127.0.0.1:14550 + 10*I)")
    p.add_argument("--params-file", metavar="FILE", help="keep parameters and the mission here across restarts")
    p.add_argument("--tlog", metavar="FILE", help="write every MAVLink frame, both directions, to this .tlog")
    add_view_arguments(p, "record the Foxglove topics and every MAVLink frame to this MCAP file")
    p.add_argument("--home", metavar="LAT,LON,ALT,YAW",
                   help="where the vehicle starts, as ArduPilot's SITL takes it: degrees, degrees, the water "
                        "surface's altitude in m above mean sea level, heading in degrees (default position.home: "
                        "ArduPilot's ArduSub autotest home off Redondo Beach, CA; docs/sitl.md)")
    p.add_argument("--duration", metavar="S", help="stop after S simulated seconds (exit 0)")
    p.add_argument("--summary-json", metavar="FILE",
                   help="at exit, write how the run went as JSON: real-time factor, tick lateness with its "
                        "histogram, frames in and out (docs/sitl.md)")
    p.add_argument("--signing-key-file", metavar="FILE",
                   help="MAVLink 2 signing key: 32 raw bytes, 64 hex digits or a passphrase (MAVProxy's); "
                        "default $UVSITL_SIGNING_KEY, else unsigned (docs/security.md)")
    add_zenoh_arguments(p)


def add_view_arguments(p: argparse.ArgumentParser, mcap_help: str) -> None:
    """--foxglove and --mcap, the Foxglove view and its MCAP recording (`uvsitl run`, `uvsitl physics`)."""
    p.add_argument("--foxglove", metavar="[HOST:]PORT",
                   help="serve the dive to Foxglove (WebSocket; host default 127.0.0.1, port 0: any free port; "
                        "docs/foxglove.md)")
    p.add_argument("--mcap", metavar="FILE", help=mcap_help)


def add_zenoh_arguments(parser: argparse.ArgumentParser) -> None:
    """The Zenoh options of `uvsitl run`; unset ones fall back to the config's zenoh section."""
    g = parser.add_argument_group("zenoh")
    g.add_argument("--no-zenoh", action="store_true", help="do not start the Zenoh telemetry plane")
    g.add_argument("--zenoh-mode", choices=("peer", "client"), help="zenoh session mode (default: zenoh.mode)")
    g.add_argument("--zenoh-listen", action="append", metavar="ENDPOINT",
                   help="endpoint to listen on, taken as given (repeatable; default: zenoh.listen + 10*instance)")
    g.add_argument("--zenoh-connect", action="append", metavar="ENDPOINT",
                   help="router or peer endpoint to connect to (repeatable; default: zenoh.connect)")
    g.add_argument("--zenoh-prefix", metavar="KEYEXPR",
                   help="key prefix, {sysid} and {instance} filled in (default: zenoh.prefix)")
    g.add_argument("--zenoh-multicast", action=argparse.BooleanOptionalAction, default=None,
                   help="multicast scouting (default: zenoh.multicast)")
    g.add_argument("--zenoh-mavlink", action=argparse.BooleanOptionalAction, default=None,
                   help="MAVLink over Zenoh both ways, in BlueOS mavlink-server's layout (default: zenoh.mavlink)")
    g.add_argument("--zenoh-mavlink-prefix", metavar="KEYEXPR",
                   help="namespace of the MAVLink keys, {sysid} and {instance} filled in, e.g. uvsitl/{sysid} "
                        "for a fleet on one router (default: zenoh.mavlink_prefix, none)")


def zenoh_overrides(args: argparse.Namespace) -> ZenohOverrides:
    """What the --zenoh-* options ask of the session (uvsitl.links.zenoh_settings)."""
    return ZenohOverrides(mode=args.zenoh_mode, listen=tuple(args.zenoh_listen or ()),
                          connect=tuple(args.zenoh_connect or ()), prefix=args.zenoh_prefix,
                          multicast=args.zenoh_multicast, mavlink=args.zenoh_mavlink,
                          mavlink_prefix=args.zenoh_mavlink_prefix)


def int_in(text: str, name: str, low: int, high: int) -> int:
    """text as an integer in low..high, else a one-line UvsitlError naming the option."""
    try:
        value = int(text)
    except ValueError:
        raise UvsitlError(f"{name} {text!r}: expected an integer") from None
    if not low <= value <= high:
        raise UvsitlError(f"{name} {value}: must be in {low}..{high}")
    return value


def parse_speedup(text: str) -> float | None:
    """'max' -> None (as fast as possible), else a finite positive float."""
    if text.strip().lower() == "max":
        return None
    try:
        value = float(text)
    except ValueError:
        raise UvsitlError(f"--speedup {text!r}: expected a positive number or 'max'") from None
    if not (math.isfinite(value) and value > 0):
        raise UvsitlError(f"--speedup {text!r}: must be a finite number > 0, or 'max'")
    return value


def with_home(config: Config, text: str | None) -> Config:
    """config with --home LAT,LON,ALT,YAW as position.home (unchanged without --home)."""
    if text is None:
        return config
    parts = text.split(",")
    try:
        values = [float(part) for part in parts]
    except ValueError:
        values = []
    if len(values) != 4 or not all(math.isfinite(v) for v in values):
        raise UvsitlError(f"--home {text!r}: expected LAT,LON,ALT,YAW, four finite numbers (degrees, degrees, "
                          "metres, degrees)")
    return config.with_overrides([f"position.home=[{','.join(repr(v) for v in values)}]"], option=f"--home {text}")


def parse_duration(text: str | None) -> float | None:
    """Simulated seconds to run (None: until stopped)."""
    if text is None:
        return None
    try:
        value = float(text)
    except ValueError:
        raise UvsitlError(f"--duration {text!r}: expected seconds") from None
    if not (math.isfinite(value) and value >= 0):
        raise UvsitlError(f"--duration {text!r}: must be a finite number of seconds >= 0")
    return value


def _offset_port(port: int, instance: int) -> int:
    value = port + PORT_STEP * instance
    if value > 65535:
        raise UvsitlError(f"--instance {instance}: port {port} + {PORT_STEP}*{instance} is beyond 65535")
    return value


def resolve_endpoints(listen: str | None, outs: list[str] | None, instance: int) -> tuple[Address, tuple[Address, ...]]:
    """The listen address and the stream targets after defaults (instance offsets apply to defaults only)."""
    listen_addr = parse_endpoint(listen) if listen else ("127.0.0.1", _offset_port(LISTEN_PORT, instance))
    if not outs:
        return listen_addr, (("127.0.0.1", _offset_port(OUT_PORT, instance)),)
    if "none" in outs:
        if len(outs) > 1:
            raise UvsitlError("--mavlink-out none cannot be combined with other --mavlink-out targets")
        return listen_addr, ()
    return listen_addr, tuple(dict.fromkeys(parse_endpoint(o) for o in outs))


def configure_logging() -> None:
    """uvsitl's log lines on stderr as `uvsitl: LEVEL: text`, installed once per process."""
    root = logging.getLogger("uvsitl")
    if not any(isinstance(h, StderrHandler) for h in root.handlers):
        handler = StderrHandler()
        handler.setFormatter(logging.Formatter("uvsitl: %(levelname)s: %(message)s"))
        root.addHandler(handler)
        root.setLevel(logging.INFO)


def run(args: argparse.Namespace, config: Config) -> int:
    """Build the vehicle, print the ready line, run until stopped; 0 on a clean stop, 1 on a loop fault."""
    from uvsitl.sitl.summary import summary_line

    config, options, instance, key_warning = prepare(args, config)
    configure_logging()
    if key_warning:
        logging.getLogger("uvsitl.sitl").warning("%s", key_warning)
    with plain_python() if runs_plain(options.speedup, config) else nullcontext():
        code, figures = _fly(config, options, zenoh_factory(config, args, instance))
    logging.getLogger("uvsitl.sitl").info("%s", summary_line(figures))
    return write_summary(args.summary_json, figures, code)


def prepare(args: argparse.Namespace, config: Config) -> tuple[Config, SitlOptions, int, str | None]:
    """What the options ask of one vehicle, checked, with the files it writes made ready (prepare_outputs):
    its configuration (with its --home), SitlOptions, instance and the warning its signing key's source calls for
    (None: none)."""
    if args.no_zenoh and args.zenoh_mavlink:
        raise UvsitlError("--zenoh-mavlink needs the Zenoh session that --no-zenoh turns off")
    config = with_home(config, args.home)
    instance = int_in(args.instance, "--instance", 0, MAX_INSTANCE)
    options, key_warning = sitl_options(args, config, instance)
    prepare_outputs(options.params_file, args.summary_json)
    return config, options, instance, key_warning


def runs_plain(speedup: float | None, config: Config) -> bool:
    """Whether this run's kernels run as plain Python: paced at a speedup at most sitl.plain_python_max_speedup.

    There a tick's kernels cost ~0.1 ms more as Python (docs/sitl.md, Starting fast), less than loading
    numba and LLVM (~0.5 s of CPU and ~100 MB before the ready line); faster, or unpaced, they are compiled."""
    return speedup is not None and speedup <= config["sitl"]["plain_python_max_speedup"]


def sitl_options(args: argparse.Namespace, config: Config, instance: int) -> tuple[SitlOptions, str | None]:
    """What the options ask of vehicle instance, after defaults, and the warning the signing key's source calls
    for (None: none)."""
    sysid = int_in(args.sysid, "--sysid", 1, 255) if args.sysid is not None else min(instance + 1, 255)
    speedup = parse_speedup(args.speedup) if args.speedup is not None else config["sitl"]["speedup"]
    listen, outs = resolve_endpoints(args.mavlink_listen, args.mavlink_out, instance)
    key, key_warning = signing.load_key(args.signing_key_file)
    return SitlOptions(sysid=sysid, speedup=speedup, listen=listen, outs=outs,
                       params_file=Path(args.params_file) if args.params_file else None,
                       tlog=Path(args.tlog) if args.tlog else None, duration_s=parse_duration(args.duration),
                       signing_key=key, foxglove=foxglove_address(args.foxglove),
                       mcap=Path(args.mcap) if args.mcap else None), key_warning


def prepare_outputs(params_file: Path | None, summary_json: str | None) -> None:
    """Before anything starts: the files the run writes must be writable, and an earlier run's summary must not
    pass for this one's if it fails, so it is removed."""
    for option, path in (("--params-file", params_file), ("--summary-json", summary_json)):
        if path is not None:
            files.check_writable(path, option)
    if summary_json is not None:
        try:
            Path(summary_json).unlink(missing_ok=True)
        except OSError as exc:
            raise UvsitlError(f"--summary-json {summary_json}: cannot remove the old file ({exc.strerror})") from None


def _fly(config: Config, options: SitlOptions, zenoh: Callable[[int], ZenohTelemetry | None]) -> tuple[int, dict]:
    """The vehicle built, announced and run until stopped (serve); its exit code and figures."""
    from uvsitl.sitl.vehicle import Sitl

    sitl, code = serve(lambda: Sitl(config, options, zenoh))
    return code, sitl.figures()


class Served(Protocol):
    """What serve() runs: a vehicle (uvsitl.sitl.vehicle.Sitl) or a physics process (uvsitl.physics.server)."""

    def ready_line(self) -> str: ...

    def request_stop(self, *_: object) -> None: ...

    def run(self) -> int: ...


S = TypeVar("S", bound=Served)


def serve(build: Callable[[], S]) -> tuple[S, int]:
    """Build the server, print its ready line and run it until SIGINT or SIGTERM; (server, its exit code).

    A signal during the build (opening Zenoh may take seconds) stops the run as soon as it starts; one during
    the run asks it to stop (a second, during the flush, only repeats the request); afterwards they are ignored,
    even while the interpreter finalizes (it resets Python-level handlers to the default, fatal, action). Started
    by a launcher that hands it a pipe (uvsitl.sitl.parent_watch), the pipe's end is a SIGTERM; a ready line
    nobody reads any more (that launcher gone during the build) stops the run at once, its state saved."""
    early: list[int] = []
    previous = {sig: signal.signal(sig, lambda signum, frame: early.append(signum))
                for sig in (signal.SIGINT, signal.SIGTERM)}
    watch_parent()  # a launcher's child stops with it (its end SIGTERMs this process)
    try:
        server = build()
    except BaseException:
        _restore(previous)
        raise
    for sig in previous:
        signal.signal(sig, server.request_stop)
    if early:
        server.request_stop()
    try:
        print(server.ready_line(), flush=True)
    except BrokenPipeError:  # whoever reads our stdout is gone (a launcher killed while this one was built)
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - for the rest of the process
        server.request_stop()
    code = server.run()
    for sig in previous:
        signal.signal(sig, signal.SIG_IGN)
    return server, code


def write_summary(path: str | None, figures: dict, code: int) -> int:
    """--summary-json written (atomically) with the exit code; the code, or 1 when the file cannot be written."""
    if path is None:
        return code
    try:
        files.write_atomically(path, json.dumps({**figures, "exit_code": code}) + "\n")
    except OSError as exc:
        logging.getLogger("uvsitl.sitl").error("--summary-json %s: not written: %s", path, exc.strerror or exc)
        return 1
    return code


def foxglove_address(text: str | None) -> tuple[str, int] | None:
    """--foxglove [HOST:]PORT as (host, port), loopback when no host is given."""
    if text is None:
        return None
    try:
        return parse_address(text)
    except AddressError as exc:
        raise UvsitlError(str(exc)) from None


def _restore(handlers: dict) -> None:
    for sig, handler in handlers.items():
        signal.signal(sig, handler)


def zenoh_factory(config: Config, args: argparse.Namespace, instance: int) -> Callable[[int], ZenohTelemetry | None]:
    """What opens the Zenoh telemetry plane once the system id is known (it gives None with --no-zenoh); a bad
    setting is a ConfigError when it opens."""
    if args.no_zenoh:
        return lambda sysid: None
    from uvsitl.links.zenoh_telemetry import ZenohTelemetry  # zenoh loads only for a run that opens a session

    overrides = zenoh_overrides(args)
    return lambda sysid: ZenohTelemetry(resolve_settings(config, overrides, instance, sysid))
