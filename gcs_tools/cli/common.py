"""What every `uvgcs` subcommand shares: the connection options and one-line checks of numeric arguments."""

from __future__ import annotations

import argparse
import math

from gcs_tools.client.vehicle import DEFAULT_URL, Vehicle
from gcs_tools.errors import GcsError


def add_connection_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--connect", default=DEFAULT_URL, metavar="URL",
                   help=f"pymavlink URL of the vehicle (default {DEFAULT_URL}, where uvsitl run listens), or "
                        "zenoh:ENDPOINT[?prefix=P] for MAVLink over Zenoh (docs/zenoh.md)")
    p.add_argument("--wait", default="10", metavar="S", help="seconds to wait for the vehicle's heartbeat (default 10)")


def connect(args: argparse.Namespace) -> Vehicle:
    """A Vehicle on --connect, heartbeat seen within --wait seconds."""
    return Vehicle(args.connect, heartbeat_timeout_s=number(args.wait, "--wait", minimum=0.0, strict=True))


def number(text: str, name: str, minimum: float | None = None, strict: bool = False) -> float:
    """A finite float from a command-line argument, at least (or, strict, above) minimum; else GcsError."""
    try:
        value = float(text)
    except ValueError:
        raise GcsError(f"{name} {text!r}: expected a number") from None
    if not math.isfinite(value):
        raise GcsError(f"{name} {text!r}: must be finite")
    if minimum is not None and (value <= minimum if strict else value < minimum):
        raise GcsError(f"{name} {text!r}: must be {'>' if strict else '>='} {minimum:g}")
    return value
