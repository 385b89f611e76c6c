"""Be a real ArduPilot's physics: uvsitl's plant and water answer ArduSub SITL over ArduPilot's JSON interface.

Start it, then `ardusub --model JSON:127.0.0.1` (docs/ardupilot.md has the recipe and the parameters): each
servo packet from ArduPilot gets one JSON line back, the vertical T200s driven by its PWMs, in lockstep (the
firmware's --speedup sets the pace). The plant's truth goes out on Zenoh (<prefix>/truth) and, with --foxglove
or --mcap, on /vehicle/truth. Prints one "uvsitl ready: physics ..." line once served; SIGINT or SIGTERM stop
it cleanly (exit 0).
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

from firmware_sim.errors import UvsitlError
from gcs_tools.logs.foxglove_topics import AddressError, parse_address
from uvsitl.cli.run import (add_view_arguments, add_zenoh_arguments, configure_logging, foxglove_address, int_in,
                             serve, zenoh_factory)
from uvsitl.config import Config
from uvsitl.physics.ardupilot_json import FRAMES, frame_for

JSON_ADDRESS = "127.0.0.1:9002"  # where ArduPilot's JSON backend sends its servo packets by default
ZENOH_INSTANCE = 0               # the physics has no --instance: its Zenoh ports are the configured ones


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of `uvsitl physics` (values are checked in run(), so every mistake is one line)."""
    p.add_argument("--ardupilot-json", default=JSON_ADDRESS, metavar="[HOST:]PORT",
                   help="where ArduPilot sends its servo packets (its --sim-port-out; host default 127.0.0.1, "
                        f"port 0: any free port; default {JSON_ADDRESS})")
    p.add_argument("--frame", choices=tuple(FRAMES),
                   help="ArduSub's FRAME_CONFIG: vectored (2 vertical thrusters, SERVO5/6) or vectored_6dof "
                        "(4, SERVO5-8); default: the vehicle's energy.thrusters")
    p.add_argument("--sysid", default="1", metavar="N",
                   help="the autopilot's MAVLink system id (SYSID_THISMAV), for the Zenoh prefix (default 1)")
    add_view_arguments(p, "record /vehicle/truth to this MCAP file")
    add_zenoh_arguments(p)


def run(args: argparse.Namespace, config: Config) -> int:
    """Serve the plant, print the ready line, answer ArduPilot until stopped; 0 on a clean stop, 1 on a fault."""
    from uvsitl.physics.server import PhysicsOptions, PhysicsServer

    if args.zenoh_mavlink:
        raise UvsitlError("--zenoh-mavlink: `uvsitl physics` has no MAVLink (ArduPilot's own ports carry it)")
    try:
        address = parse_address(args.ardupilot_json, "--ardupilot-json")
    except AddressError as exc:
        raise UvsitlError(str(exc)) from None
    options = PhysicsOptions(address=address, frame=frame_for(args.frame, config["energy"]["thrusters"]),
                             sysid=int_in(args.sysid, "--sysid", 1, 255), foxglove=foxglove_address(args.foxglove),
                             mcap=Path(args.mcap) if args.mcap else None)
    configure_logging()
    server, code = serve(lambda: PhysicsServer(config, options, zenoh_factory(config, args, ZENOH_INSTANCE)))
    logging.getLogger("uvsitl.physics").info("%s", server.summary_line())
    return code

