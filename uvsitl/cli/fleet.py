"""Run a fleet: N simulated vehicles (system ids 1..N) through one Zenoh router, each flown over Zenoh.

Each vehicle is its own `uvsitl run` process (a Zenoh client of the router, MAVLink over Zenoh under
uvsitl/<sysid>, UDP on a free loopback port). The fleet starts the router itself (a Zenoh session in router
mode on --zenoh-listen) unless --zenoh-connect names one already running (zenohd). It prints each
vehicle's ready line, then a table of them and "uvsitl fleet ready: ..."; a vehicle that exits is reported
and the others fly on; SIGINT or SIGTERM stop every vehicle cleanly (exit 0 when all stopped cleanly).
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import zenoh

from firmware_sim.errors import UvsitlError
from gcs_tools.errors import GcsError
from gcs_tools.simulator.launcher import SitlProcess
from gcs_tools.client.zenoh_keys import parse_endpoint, zenoh_message
from uvsitl.config import Config
from uvsitl.cli.run import parse_speedup

DEFAULT_ROUTER = "tcp/127.0.0.1:7447"
MAVLINK_PREFIX = "uvsitl/{sysid}"
WATCH_S = 0.5                    # how often the fleet looks for vehicles that exited (wall s)
READY_TIMEOUT_S = 60.0           # a vehicle's start may wait for a CPU shared by the whole fleet


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--count", required=True, metavar="N", help="number of vehicles, system ids 1..N (1-255)")
    p.add_argument("--speedup", default="1", metavar="S",
                   help="simulated seconds per wall second, or 'max' (default 1)")
    p.add_argument("--zenoh-listen", metavar="ENDPOINT",
                   help=f"where the fleet's own router listens (default {DEFAULT_ROUTER})")
    p.add_argument("--zenoh-connect", metavar="ENDPOINT",
                   help="use this running router (e.g. zenohd) instead of starting one")
    p.add_argument("--duration", metavar="S", help="each vehicle stops after S simulated seconds")
    p.add_argument("--summary-dir", metavar="DIR",
                   help="at exit, each vehicle writes how its run went to DIR/vehicle-<sysid>.json "
                        "(uvsitl run --summary-json)")


def vehicle_args(sysid: int, router: str, args: argparse.Namespace) -> list[str]:
    """The `uvsitl run` options of vehicle sysid: a client of the router, MAVLink over Zenoh in its namespace,
    the fleet's configuration."""
    extra = [option for kind in ("vehicle", "environment") if getattr(args, kind)
             for option in (f"--{kind}", getattr(args, kind))]
    extra += ["--config", args.config] if args.config else []
    for override in args.overrides:
        extra += ["--set", override]
    if args.duration is not None:
        extra += ["--duration", args.duration]
    if args.summary_dir is not None:
        extra += ["--summary-json", str(Path(args.summary_dir, f"vehicle-{sysid}.json"))]
    return ["--instance", str(sysid - 1), "--sysid", str(sysid), "--zenoh-mode", "client", "--zenoh-connect", router,
            "--zenoh-mavlink", "--zenoh-mavlink-prefix", MAVLINK_PREFIX, *extra]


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


def table(vehicles: dict[int, SitlProcess]) -> str:
    """One row per vehicle: system id, process id, UDP endpoint and uvgcs --connect URL over Zenoh."""
    rows = [("sysid", "pid", "mavlink", "zenoh_mavlink")] + [
        (str(sysid), str(p.pid), p.ready.get("mavlink", "-"), p.ready.get("zenoh_mavlink", "-"))
        for sysid, p in sorted(vehicles.items())]
    widths = [max(len(r[i]) for r in rows) for i in range(4)]
    return "\n".join("  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows)


def _count(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise UvsitlError(f"--count {text!r}: expected a whole number") from None
    if not 1 <= n <= 255:
        raise UvsitlError(f"--count {n}: must be in 1..255 (one system id each)")
    return n


def _router_endpoint(args: argparse.Namespace) -> str:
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


def run(args: argparse.Namespace, config: Config) -> int:
    """Start the router and the vehicles, watch them until SIGINT or SIGTERM, stop them all."""
    count = _count(args.count)
    parse_speedup(args.speedup)  # checked here; each vehicle is given the text (the last --speedup counts)
    if args.summary_dir is not None and not Path(args.summary_dir).is_dir():
        raise UvsitlError(f"--summary-dir {args.summary_dir}: not a directory")
    router_endpoint = _router_endpoint(args)
    stop: list[int] = []  # a flag a signal handler can set without taking a lock
    previous = {sig: signal.signal(sig, lambda signum, frame: stop.append(signum))
                for sig in (signal.SIGINT, signal.SIGTERM)}
    router = open_router(router_endpoint) if not args.zenoh_connect else None
    vehicles = {sysid: SitlProcess([*vehicle_args(sysid, router_endpoint, args), "--speedup", args.speedup],
                                   ready_timeout_s=READY_TIMEOUT_S, zenoh=True,
                                   on_compile=_say_compiling if sysid == 1 else None)  # once for the fleet
                for sysid in range(1, count + 1)}
    try:
        flying = _start(vehicles)
        if flying:
            print(table(flying), flush=True)
            print(f"uvsitl fleet ready: count={len(flying)} router={router_endpoint}", flush=True)
            _watch(flying, stop)
        codes = _stop_all(flying)
    finally:
        if router is not None:
            router.close()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return 0 if flying and len(flying) == count and all(code == 0 for code in codes) else 1


def _say_compiling(line: str) -> None:
    """A first run's compile line of vehicle 1 (the others compile the same kernels alongside), on stderr."""
    print(f"uvsitl fleet: {line}", file=sys.stderr, flush=True)


def _start(vehicles: dict[int, SitlProcess]) -> dict[int, SitlProcess]:
    """Start every vehicle side by side, printing each ready line; those that fail are reported and left out."""
    lock = threading.Lock()

    def start(sysid: int) -> bool:
        try:
            vehicles[sysid].start()
        except GcsError as exc:
            print(f"uvsitl fleet: vehicle {sysid} did not start: {exc}", file=sys.stderr, flush=True)
            return False
        with lock:
            print(vehicles[sysid].ready_line, flush=True)
        return True

    with ThreadPoolExecutor(min(len(vehicles), 16)) as pool:
        started = list(pool.map(start, vehicles))
    return {sysid: proc for (sysid, proc), ok in zip(vehicles.items(), started) if ok}


def _watch(flying: dict[int, SitlProcess], stop: list[int]) -> None:
    """Until stop holds a signal (or every vehicle has exited): report each vehicle that exits, with the end
    of its output."""
    alive = dict(flying)
    while alive and not stop:
        time.sleep(WATCH_S)
        for sysid, proc in list(alive.items()):
            if not proc.running:
                code = proc.stop()
                tail = " | ".join(list(proc.output)[-3:])
                print(f"uvsitl fleet: vehicle {sysid} exited with code {code}: {tail}", file=sys.stderr, flush=True)
                del alive[sysid]
        if not alive:
            print("uvsitl fleet: every vehicle has exited", file=sys.stderr, flush=True)


def _stop_all(flying: dict[int, SitlProcess]) -> list[int | None]:
    """Stop every vehicle side by side (SIGINT, then harder); their exit codes."""
    if not flying:
        return []
    with ThreadPoolExecutor(min(len(flying), 16)) as pool:
        return list(pool.map(lambda p: p.stop(), flying.values()))
