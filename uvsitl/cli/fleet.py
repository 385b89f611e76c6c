"""Run a fleet: N simulated vehicles (system ids 1..N) in one process, through one Zenoh router, each flown over Zenoh.

Every vehicle is what `uvsitl run` flies (its own autopilot, parameters file, UDP port on loopback, Zenoh prefix
uvsitl/<sysid> with MAVLink over Zenoh under it, signing, faults, tlog), all on one event loop that shares the
compiled core; --processes K spreads them over K processes. The fleet starts the router itself (a Zenoh session in
router mode on --zenoh-listen) unless --zenoh-connect names one already running (zenohd). It prints each vehicle's
ready line, then a table of them and "uvsitl fleet ready: ..."; a vehicle that fails is reported and the others fly
on; SIGINT or SIGTERM stop every vehicle cleanly (exit 0 when all stopped cleanly). With --control it also takes
commands on stdin, one a line: `add RUN_OPTIONS` (a new vehicle, as `uvsitl run RUN_OPTIONS` would fly it) and
`stop K` (docs/sitl.md, Many vehicles in one process).
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import queue
import signal
import sys
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import zenoh

from firmware_sim.errors import UvsitlError
from gcs_tools.errors import GcsError
from gcs_tools.client.zenoh_keys import parse_endpoint, zenoh_message
from gcs_tools.log_lines import StderrHandler
from gcs_tools.simulator.fleet import FleetProcess
from uvsitl.config import Config
from uvsitl.cli.run import parse_speedup
from uvsitl.fleet.table import table

DEFAULT_ROUTER = "tcp/127.0.0.1:7447"
MAVLINK_PREFIX = "uvsitl/{sysid}"
BUSY_WAIT = ("auto", "on", "off")
READY_TIMEOUT_S = 120.0          # a child fleet's start: numba loaded, then its vehicles built
WATCH_S = 0.5                    # how often the fleet looks for child processes that exited (wall s)
MAX_SYSID = 255


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--count", required=True, metavar="N",
                   help="number of vehicles, system ids 1..N (1-255; 0 with --control: added on request)")
    p.add_argument("--first-sysid", default="1", metavar="S",
                   help="system id of the first vehicle (default 1): fleets side by side on one router")
    p.add_argument("--processes", default="1", metavar="K",
                   help="spread the vehicles over K processes, one per core (default 1: all in this one)")
    p.add_argument("--speedup", default="1", metavar="S",
                   help="simulated seconds per wall second, or 'max' (default 1)")
    p.add_argument("--busy-wait", nargs="?", const="on", default="auto", choices=BUSY_WAIT,
                   help="spin through the gaps under 1 ms between looks instead of sleeping (a dense fleet's: on a "
                        "virtual machine an idle CPU may wake milliseconds late), which keeps a core a process busy "
                        "meanwhile; auto (the default): on while the fleet's processes are fewer than the CPUs")
    p.add_argument("--zenoh-listen", metavar="ENDPOINT",
                   help=f"where the fleet's own router listens (default {DEFAULT_ROUTER})")
    p.add_argument("--zenoh-connect", metavar="ENDPOINT",
                   help="use this running router (e.g. zenohd) instead of starting one")
    p.add_argument("--no-zenoh", action="store_true", help="no router and no Zenoh: the vehicles are on UDP only")
    p.add_argument("--duration", metavar="S", help="each vehicle stops after S simulated seconds")
    p.add_argument("--summary-dir", metavar="DIR",
                   help="at exit, each vehicle writes how its run went to DIR/vehicle-<sysid>.json "
                        "(uvsitl run --summary-json)")
    p.add_argument("--params-dir", metavar="DIR",
                   help="each vehicle keeps its parameters and mission in DIR/vehicle-<sysid>.params "
                        "(uvsitl run --params-file)")
    p.add_argument("--tlog-dir", metavar="DIR",
                   help="each vehicle writes every MAVLink frame to DIR/vehicle-<sysid>.tlog (uvsitl run --tlog)")
    p.add_argument("--mcap-dir", metavar="DIR",
                   help="each vehicle records its Foxglove view to DIR/vehicle-<sysid>.mcap (uvsitl run --mcap)")
    p.add_argument("--signing-key-file", metavar="FILE",
                   help="MAVLink 2 signing key of every vehicle (uvsitl run --signing-key-file)")
    p.add_argument("--control", action="store_true",
                   help="take commands on stdin (add RUN_OPTIONS, stop K); the fleet stops when stdin closes")


@dataclass(frozen=True)
class Plan:
    """What the command line asks of the fleet, checked: its vehicles' system ids, processes, router, and whether
    they busy-wait."""

    sysids: tuple[int, ...]
    processes: int
    router: str | None  # the Zenoh router's endpoint; None: no Zenoh
    busy_wait: bool     # each process spins through its short gaps between looks (uvsitl.fleet.host)


def config_options(args: argparse.Namespace) -> list[str]:
    """The fleet's --vehicle, --environment, --config and --set, for each vehicle (or each process of the fleet)."""
    extra = [option for kind in ("vehicle", "environment") if getattr(args, kind)
             for option in (f"--{kind}", getattr(args, kind))]
    extra += ["--config", args.config] if args.config else []
    for override in args.overrides:
        extra += ["--set", override]
    return extra


def vehicle_args(sysid: int, router: str | None, args: argparse.Namespace) -> list[str]:
    """The `uvsitl run` options of vehicle sysid: on a free loopback port with no stream target, a client of the
    router with MAVLink over Zenoh in its namespace (or no Zenoh), the fleet's configuration and files."""
    extra = config_options(args)
    for option, value in (("--duration", args.duration), ("--signing-key-file", args.signing_key_file)):
        if value is not None:
            extra += [option, value]
    for option, folder, suffix in (("--summary-json", args.summary_dir, "json"), ("--params-file", args.params_dir,
                                   "params"), ("--tlog", args.tlog_dir, "tlog"), ("--mcap", args.mcap_dir, "mcap")):
        if folder is not None:
            extra += [option, str(Path(folder, f"vehicle-{sysid}.{suffix}"))]
    zenoh_args = (["--no-zenoh"] if router is None else
                  ["--zenoh-mode", "client", "--zenoh-connect", router, "--zenoh-mavlink", "--zenoh-mavlink-prefix",
                   MAVLINK_PREFIX])
    return ["--instance", str(sysid - 1), "--sysid", str(sysid), "--mavlink-listen", "udp:127.0.0.1:0",
            "--mavlink-out", "none", "--speedup", args.speedup, *zenoh_args, *extra]


def open_router(endpoint: str) -> zenoh.Session:
    """A Zenoh session in router mode listening on endpoint (loopback by default, no multicast scouting)."""
    conf = zenoh.Config()
    conf.insert_json5("mode", json.dumps("router"))
    conf.insert_json5("listen/endpoints", json.dumps([endpoint]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    try:
        return zenoh.open(conf)
    except zenoh.ZError as exc:
        raise UvsitlError(f"--zenoh-listen {endpoint}: cannot start the router: {zenoh_message(exc)}") from None


def _whole(text: str, option: str, low: int, high: int) -> int:
    try:
        n = int(text)
    except ValueError:
        raise UvsitlError(f"{option} {text!r}: expected a whole number") from None
    if not low <= n <= high:
        raise UvsitlError(f"{option} {n}: must be in {low}..{high}")
    return n


def _router_endpoint(args: argparse.Namespace) -> str | None:
    if args.no_zenoh:
        if args.zenoh_listen or args.zenoh_connect:
            raise UvsitlError("--no-zenoh: the fleet has no router to listen on or connect to")
        return None
    if args.zenoh_listen and args.zenoh_connect:
        raise UvsitlError("--zenoh-listen starts the fleet's router, --zenoh-connect uses another: give one")
    endpoint = args.zenoh_connect or args.zenoh_listen or DEFAULT_ROUTER
    try:
        port = parse_endpoint(endpoint)[2]
    except GcsError as exc:
        raise UvsitlError(str(exc)) from None
    if port == 0:
        raise UvsitlError(f"{endpoint}: the vehicles must know the router's port; give one (not 0)")
    return endpoint


def plan_of(args: argparse.Namespace) -> Plan:
    """The fleet the options ask for (UvsitlError, one line, for a bad one)."""
    count = _whole(args.count, "--count", 0 if args.control else 1, MAX_SYSID)
    first = _whole(args.first_sysid, "--first-sysid", 1, MAX_SYSID)
    if first + count - 1 > MAX_SYSID:
        raise UvsitlError(f"--first-sysid {first} --count {count}: system ids end at {MAX_SYSID}")
    processes = _whole(args.processes, "--processes", 1, max(1, count))
    if args.control and processes > 1:
        raise UvsitlError("--control adds vehicles to this process: it takes --processes 1")
    parse_speedup(args.speedup)  # checked here; each vehicle is given the text
    for option, folder in (("--summary-dir", args.summary_dir), ("--params-dir", args.params_dir),
                           ("--tlog-dir", args.tlog_dir), ("--mcap-dir", args.mcap_dir)):
        if folder is not None and not Path(folder).is_dir():
            raise UvsitlError(f"{option} {folder}: not a directory")
    busy_wait = args.busy_wait == "on" or args.busy_wait == "auto" and processes < _usable_cpus()
    return Plan(tuple(range(first, first + count)), processes, _router_endpoint(args), busy_wait)


def _usable_cpus() -> int:
    """The CPUs this process may run on (its affinity where the system has one, else the machine's)."""
    affinity = getattr(os, "sched_getaffinity", None)
    return len(affinity(0)) if affinity is not None else os.cpu_count() or 1


def run(args: argparse.Namespace, config: Config) -> int:
    """Start the router and the vehicles, fly them until SIGINT or SIGTERM (or, with --control, stdin's end),
    stop them all."""
    fleet = plan_of(args)
    _configure_logging()
    router = open_router(fleet.router) if fleet.router is not None and not args.zenoh_connect else None
    try:
        if fleet.processes > 1:
            return _run_children(fleet, args)
        from uvsitl.fleet.process import Fleet

        return Fleet(fleet.router, router, args.control, fleet.busy_wait).run(
            [(sysid, vehicle_args(sysid, fleet.router, args)) for sysid in fleet.sysids])
    finally:
        if router is not None:
            router.close()


def _configure_logging() -> None:
    """uvsitl's log lines on stderr as `uvsitl: vehicle K: LEVEL: text` (the vehicle's key, when one is being
    flown; uvsitl.fleet.log_tag) or `uvsitl: LEVEL: text`."""
    from uvsitl.fleet.log_tag import VehicleTag

    handler = StderrHandler()
    handler.addFilter(VehicleTag())
    handler.setFormatter(logging.Formatter("uvsitl: %(vehicle_tag)s%(levelname)s: %(message)s"))
    root = logging.getLogger("uvsitl")
    root.addHandler(handler)
    root.setLevel(logging.INFO)


def _run_children(fleet: Plan, args: argparse.Namespace) -> int:
    """--processes K: K fleets of this command, each a client of the router with its share of the system ids,
    watched from here; their vehicles' lines and the table printed as one fleet's."""
    stop: list[int] = []
    previous = {sig: signal.signal(sig, lambda signum, frame: stop.append(signum))
                for sig in (signal.SIGINT, signal.SIGTERM)}
    exits: queue.Queue[tuple[int, int]] = queue.Queue()
    try:
        children = [FleetProcess(_child_args(share, fleet, args), ready_timeout_s=READY_TIMEOUT_S,
                                 on_exit=lambda key, code: exits.put((key, code)), echo_stderr=True)
                    for i, share in enumerate(_shares(fleet.sysids, fleet.processes))]
        with ThreadPoolExecutor(len(children)) as pool:
            started = list(pool.map(_start_child, children))
        flying = [child for child, ok in zip(children, started) if ok]
        rows = [(sysid, child.pid, ready) for child in flying for sysid, ready in child.ready.items()]
        for child in flying:
            for line in child.ready_lines:
                print(line, flush=True)
        if rows:
            print(table(rows), flush=True)
            print(f"uvsitl fleet ready: count={len(rows)} router={fleet.router or 'off'}", flush=True)
            _watch_children(flying, exits, stop)
        codes = [child.stop() for child in children if child.pid is not None]
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return 0 if len(rows) == len(fleet.sysids) and all(code == 0 for code in codes) else 1


def _shares(sysids: tuple[int, ...], processes: int) -> list[tuple[int, ...]]:
    """sysids in processes contiguous shares, as even as can be."""
    size, extra = divmod(len(sysids), processes)
    out, start = [], 0
    for i in range(processes):
        end = start + size + (1 if i < extra else 0)
        out.append(sysids[start:end])
        start = end
    return out


def _child_args(share: tuple[int, ...], fleet: Plan, args: argparse.Namespace) -> list[str]:
    """The `uvsitl fleet` options of one child: its share of the system ids, a client of the router, whether it
    busy-waits as the whole fleet's plan says (a child alone would count itself one process)."""
    extra = config_options(args)
    for option in ("duration", "summary_dir", "params_dir", "tlog_dir", "mcap_dir", "signing_key_file"):
        value = getattr(args, option)
        if value is not None:
            extra += ["--" + option.replace("_", "-"), value]
    return ["--count", str(len(share)), "--first-sysid", str(share[0]), "--speedup", args.speedup,
            "--busy-wait", "on" if fleet.busy_wait else "off",
            *(["--no-zenoh"] if fleet.router is None else ["--zenoh-connect", fleet.router]), *extra]


def _start_child(child: FleetProcess) -> bool:
    try:
        child.start()
    except GcsError as exc:
        print(f"uvsitl fleet: a process of the fleet did not start: {exc}", file=sys.stderr, flush=True)
        return False
    return True


def _watch_children(children: list[FleetProcess], exits: queue.Queue, stop: list[int]) -> None:
    """Until stop holds a signal (or every vehicle has exited): report each vehicle that exits, and each child
    process that does, with its vehicles."""
    alive = {sysid: child for child in children for sysid in child.ready}
    while alive and not stop:
        try:
            sysid, code = exits.get(timeout=WATCH_S)
        except queue.Empty:
            pass
        else:
            if alive.pop(sysid, None) is not None:
                print(f"uvsitl fleet: vehicle {sysid} exited with code {code}", file=sys.stderr, flush=True)
        for child in children:
            if not child.running:
                for sysid in [s for s, c in alive.items() if c is child]:
                    print(f"uvsitl fleet: vehicle {sysid} exited with code {child.returncode} (its process "
                          f"{child.pid} did)", file=sys.stderr, flush=True)
                    del alive[sysid]
        if not alive:
            print("uvsitl fleet: every vehicle has exited", file=sys.stderr, flush=True)
