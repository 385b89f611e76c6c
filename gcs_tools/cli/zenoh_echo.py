"""Print what uvsitl vehicles publish over Zenoh: one line a sample, or a live table of vehicles.

Vehicles are discovered from their liveliness tokens (a token at each vehicle's key prefix); their
comings and goings go to stderr in line mode, into the table with --table.
"""

from __future__ import annotations

import argparse
import json
import math
import queue
import sys
import time
from dataclasses import dataclass, field

import zenoh

from gcs_tools.client.zenoh_keys import ALL_VEHICLES, Keys, MavlinkKeys, check_endpoint, zenoh_message
from gcs_tools.errors import GcsError

DEFAULT_CONNECT = "tcp/127.0.0.1:7447"
TABLE_REFRESH_S = 0.5
MAVLINK_OUT = MavlinkKeys().json_out  # a vehicle's <namespace>/mavlink/out shows it takes MAVLink over Zenoh
TABLE_COLUMNS = (  # (header, telemetry field, format)
    ("time_s", "time_s", "{:.2f}"),
    ("depth_m", "depth_m", "{:.3f}"),
    ("vel_mps", "velocity_mps", "{:+.3f}"),
    ("z_d_m", "z_d_m", "{:.3f}"),
    ("thrust_n", "thrust_n", "{:+.1f}"),
    ("mode", "mode", "{}"),
    ("armed", "armed", "{}"),
    ("target_m", "target_depth_m", "{}"),
    ("energy_j", "energy_j", "{:.0f}"),
    ("batt_%", "battery_remaining_pct", "{:.0f}"),
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("keyexpr", nargs="?", default=ALL_VEHICLES,
                        help=f"key expression to subscribe to (default: {ALL_VEHICLES})")
    parser.add_argument("--connect", action="append", metavar="ENDPOINT",
                        help=f"zenoh endpoint to connect to (repeatable; default: {DEFAULT_CONNECT})")
    parser.add_argument("--listen", action="append", default=[], metavar="ENDPOINT",
                        help="zenoh endpoint to listen on (repeatable)")
    parser.add_argument("--vehicles", default=ALL_VEHICLES, metavar="KEYEXPR",
                        help=f"key expression of the vehicles' liveliness tokens (default: {ALL_VEHICLES})")
    parser.add_argument("--count", type=int, metavar="N", help="exit after N samples")
    parser.add_argument("--duration", type=float, metavar="S", help="exit after S seconds (wall clock)")
    parser.add_argument("--table", action="store_true", help="a live table of vehicles instead of one line a sample")


@dataclass
class VehicleTable:
    """What the table shows: the latest telemetry and event text per vehicle prefix, which are alive, and which
    speak MAVLink over Zenoh under their prefix (a `uvsitl fleet`'s vehicles)."""

    telemetry: dict[str, dict] = field(default_factory=dict)
    last_event: dict[str, str] = field(default_factory=dict)
    alive: set[str] = field(default_factory=set)
    mavlink: set[str] = field(default_factory=set)

    def add_sample(self, key: str, payload: str) -> None:
        if key.endswith("/" + MAVLINK_OUT):
            self.mavlink.add(key[:-len(MAVLINK_OUT) - 1])
            return
        prefix = key.rpartition("/")[0]
        keys = Keys(prefix)
        try:
            data = json.loads(payload)
        except ValueError:
            return
        if not isinstance(data, dict):
            return
        if key == keys.telemetry:
            self.telemetry[prefix] = data
        elif key in (keys.event, keys.plan):
            self.last_event[prefix] = data.get("text") or data.get("type", "")

    def render(self) -> str:
        """The table as text, one row per vehicle ever seen, alive ones marked with '*'."""
        headers = ["vehicle", *(h for h, _, _ in TABLE_COLUMNS), "zenoh_mavlink", "last event"]
        rows = [[("* " if p in self.alive else "  ") + p,
                 *(_cell(self.telemetry.get(p, {}).get(k), fmt) for _, k, fmt in TABLE_COLUMNS),
                 f"?prefix={p}" if p in self.mavlink else "-", self.last_event.get(p, "")]
                for p in sorted(self.alive | set(self.telemetry))]
        widths = [max(len(r[i]) for r in [headers, *rows]) for i in range(len(headers))]
        return "\n".join("  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in [headers, *rows])


def _cell(value: object, fmt: str) -> str:
    if value is None:
        return "-"
    try:
        return fmt.format(value)
    except (TypeError, ValueError):
        return str(value)


def _session_config(connect: list[str], listen: list[str]) -> zenoh.Config:
    conf = zenoh.Config()
    conf.insert_json5("mode", json.dumps("peer"))
    conf.insert_json5("connect/endpoints", json.dumps(connect))
    conf.insert_json5("listen/endpoints", json.dumps(listen))
    conf.insert_json5("scouting/multicast/enabled", json.dumps(False))
    return conf


def run(args: argparse.Namespace, config: None) -> int:
    """Subscribe and print until --count samples or --duration seconds (or Ctrl-C)."""
    if args.count is not None and args.count < 1:
        raise GcsError(f"--count {args.count}: must be at least 1")
    if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
        raise GcsError(f"--duration {args.duration}: must be a finite number of seconds > 0")
    connect = [check_endpoint(e) for e in (args.connect or [DEFAULT_CONNECT])]
    listen = [check_endpoint(e) for e in args.listen]
    for keyexpr in (args.keyexpr, args.vehicles):
        try:
            zenoh.KeyExpr(keyexpr)
        except zenoh.ZError as exc:
            raise GcsError(f"key expression {keyexpr!r}: {zenoh_message(exc)}") from None
    inbox: queue.Queue = queue.Queue()
    try:
        session = zenoh.open(_session_config(connect, listen))
    except zenoh.ZError as exc:
        raise GcsError(f"zenoh: cannot open a session ({zenoh_message(exc)})") from None
    with session:
        session.declare_subscriber(args.keyexpr, lambda s: inbox.put(("sample", s)))
        session.liveliness().declare_subscriber(args.vehicles, lambda s: inbox.put(("token", s)), history=True)
        return _echo(inbox, args)


def _echo(inbox: queue.Queue, args: argparse.Namespace) -> int:
    table = VehicleTable()
    received = 0
    start = time.monotonic()
    deadline = start + args.duration if args.duration is not None else float("inf")
    next_draw = start
    redraw = "\x1b[H\x1b[2J" if sys.stdout.isatty() else ""
    while (args.count is None or received < args.count) and time.monotonic() < deadline:
        try:
            what, sample = inbox.get(timeout=min(TABLE_REFRESH_S, max(0.0, deadline - time.monotonic())))
        except queue.Empty:
            what, sample = None, None
        if what == "token":
            key = str(sample.key_expr)
            if sample.kind == zenoh.SampleKind.PUT:
                table.alive.add(key)
            else:
                table.alive.discard(key)
            if not args.table:
                print(f"vehicle {'up' if sample.kind == zenoh.SampleKind.PUT else 'gone'}: {key}",
                      file=sys.stderr, flush=True)
        elif what == "sample":
            received += 1
            key, payload = str(sample.key_expr), sample.payload.to_bytes().decode("utf-8", errors="replace")
            table.add_sample(key, payload)
            if not args.table:
                print(f"{key} {payload}", flush=True)
        if args.table and time.monotonic() >= next_draw:
            print(redraw + table.render(), flush=True)
            next_draw = time.monotonic() + TABLE_REFRESH_S
    if args.table:
        print(redraw + table.render(), flush=True)
    if args.count is not None and received < args.count:
        print(f"uvgcs zenoh-echo: received {received} of {args.count} samples in {args.duration} s", file=sys.stderr)
        return 1
    return 0
