"""A live terminal view of the vehicle: depth, reference, velocity, thrust, mode, battery, link, messages.

Redraws in place on a terminal (plain blocks otherwise) until Ctrl-C; --once prints one view and exits.
--foxglove also serves the vehicle's MAVLink as the Foxglove topics (docs/foxglove.md) meanwhile.
"""

from __future__ import annotations

import argparse
import sys
import time
from contextlib import ExitStack

from gcs_tools.cli.common import add_connection_arguments, connect, number
from gcs_tools.client.protocol.ardusub import depth_state, named_value_name
from gcs_tools.client.vehicle import Vehicle
from gcs_tools.logs.foxglove_mavlink import MavlinkTopics, forward
from gcs_tools.logs.foxglove_sinks import FoxgloveSinks
from gcs_tools.logs.foxglove_topics import parse_address

CLEAR = "\x1b[H\x1b[J"
# what --once waits for before printing (NAMED_VALUE_FLOAT thrust only up to 1 s more: ArduSub has none)
ONCE_NEEDS = ("HEARTBEAT", "GLOBAL_POSITION_INT", "SYS_STATUS")


def view(vehicle: Vehicle, named: dict[str, float], link_age_s: float) -> str:
    """The monitor text for the vehicle's latest telemetry."""
    t = vehicle.telemetry
    lines = [f"vehicle  sysid {vehicle.target_system}  mode {vehicle.mode}  "
             f"{'ARMED' if vehicle.armed else 'disarmed'}  t={vehicle.time_s or 0:.1f} s"]
    if "GLOBAL_POSITION_INT" in t:
        state = depth_state(t["GLOBAL_POSITION_INT"])
        lines.append(f"depth    {state.depth_m:8.3f} m    velocity {state.velocity_mps:+7.3f} m/s (down +)")
    if "POSITION_TARGET_GLOBAL_INT" in t:
        lines.append(f"reference{-t['POSITION_TARGET_GLOBAL_INT'].alt:8.3f} m")
    if "NAV_CONTROLLER_OUTPUT" in t:
        nav = t["NAV_CONTROLLER_OUTPUT"]
        lines.append(f"to goal  {nav.wp_dist:8d} m    tracking error {nav.alt_error:+.3f} m")
    if "THRUST_N" in named:
        lines.append(f"thrust   {named['THRUST_N']:+8.2f} N")
    if "SYS_STATUS" in t:
        sys_status = t["SYS_STATUS"]
        energy = vehicle.energy_consumed_j()
        lines.append(f"battery  {sys_status.voltage_battery / 1000:6.2f} V  {sys_status.battery_remaining:3d} %"
                     + (f"  used {energy:.0f} J" if energy is not None else ""))
    status = "OK" if link_age_s < vehicle.link_timeout_s else "LOST"
    lines.append(f"link     {status} (last message {link_age_s:.1f} s ago)")
    for text in vehicle.statustexts[-3:]:
        lines.append(f"message  [{text.severity_name}] {text.text}")
    return "\n".join(lines)


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_connection_arguments(p)
    p.add_argument("--once", action="store_true", help="print one view and exit")
    p.add_argument("--interval", default="0.5", metavar="S", help="seconds between redraws (default 0.5)")
    p.add_argument("--foxglove", metavar="[HOST:]PORT",
                   help="serve the vehicle to Foxglove too (WebSocket; host default 127.0.0.1, port 0: any free)")


def _foxglove_server(stack: ExitStack, address: tuple[str, int]):
    """Start the Foxglove server (closed with stack), say where on stderr; the listener that feeds it."""
    sinks = FoxgloveSinks(server=address, name="uvgcs")
    stack.callback(sinks.close)
    host = f"[{address[0]}]" if ":" in address[0] else address[0]
    print(f"uvgcs: Foxglove server on ws://{host}:{sinks.port}", file=sys.stderr, flush=True)
    builder = MavlinkTopics()

    def serve(msg) -> None:
        forward(sinks, builder.feed(msg), time.time_ns())

    return serve


def run(args: argparse.Namespace, config: None) -> int:
    interval = number(args.interval, "--interval", minimum=0.0, strict=True)
    tty = sys.stdout.isatty()
    named: dict[str, float] = {}
    last_rx = time.monotonic()

    def remember(msg) -> None:
        nonlocal last_rx
        last_rx = time.monotonic()
        if msg.get_type() == "NAMED_VALUE_FLOAT":
            named[named_value_name(msg)] = msg.value

    address = parse_address(args.foxglove) if args.foxglove is not None else None
    with ExitStack() as stack:
        serve = _foxglove_server(stack, address) if address is not None else None
        vehicle = stack.enter_context(connect(args))
        vehicle.listeners.append(remember)
        if serve is not None:
            vehicle.listeners.append(serve)
        if args.once:
            deadline = time.monotonic() + 10.0
            while not all(k in vehicle.telemetry for k in ONCE_NEEDS) and time.monotonic() < deadline:
                vehicle.poll(0.2)
            first_s = vehicle.time_s or 0.0  # then one second of vehicle time for the slower streams
            while "THRUST_N" not in named and (vehicle.time_s or 0.0) - first_s < 1.0 \
                    and time.monotonic() < deadline:
                vehicle.poll(0.2)
            print(view(vehicle, named, time.monotonic() - last_rx))
            return 0
        try:
            while True:
                next_draw = time.monotonic() + interval
                while time.monotonic() < next_draw:
                    vehicle.poll(next_draw - time.monotonic())
                text = view(vehicle, named, time.monotonic() - last_rx)
                print(CLEAR + text if tty else text + "\n", flush=True)
        except KeyboardInterrupt:
            return 0
