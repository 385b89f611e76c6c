"""MAVLink commands over a Connection (COMMAND_LONG, COMMAND_INT): sent, resent when unanswered, and done at
an ACCEPTED COMMAND_ACK (IN_PROGRESS acks waited through), or CommandRefused with the vehicle's reason."""

from __future__ import annotations

from collections.abc import Callable, Sequence

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from gcs_tools.client.protocol.ardusub import enum_name
from gcs_tools.client.protocol.connection import Connection
from gcs_tools.client.protocol.errors import CommandRefused, VehicleTimeout


def _acknowledged(connection: Connection, send: Callable[[int], None], command: int, timeout_s: float,
                  retries: int) -> None:
    """send(attempt) until an ACCEPTED COMMAND_ACK of command, at most retries times."""
    name = enum_name("MAV_CMD", command, "MAV_CMD_")
    start = len(connection.statustexts)
    for attempt in range(retries):
        send(attempt)
        try:
            ack = connection.wait_for("COMMAND_ACK", timeout_s, lambda m: m.command == command,
                                      what=f"the COMMAND_ACK of {name}")
            while ack.result == mavlink2.MAV_RESULT_IN_PROGRESS:
                ack = connection.wait_for("COMMAND_ACK", timeout_s, lambda m: m.command == command,
                                          what=f"the COMMAND_ACK of {name}")
        except VehicleTimeout:
            if attempt + 1 < retries:
                continue
            raise
        if ack.result == mavlink2.MAV_RESULT_ACCEPTED:
            return
        result = enum_name("MAV_RESULT", ack.result, "MAV_RESULT_")
        raise CommandRefused(f"{name} refused", result, connection.reason_since(start))


def command_long(connection: Connection, command: int, *params: float, timeout_s: float = 3.0,
                 retries: int = 2) -> None:
    """Send a COMMAND_LONG (retried with rising confirmation) and wait for an ACCEPTED COMMAND_ACK."""
    p = [float(x) for x in params] + [0.0] * (7 - len(params))
    _acknowledged(connection, lambda confirmation: connection.send_to_vehicle("command_long_send", command,
                                                                             confirmation, *p),
                  command, timeout_s, retries)


def command_int(connection: Connection, command: int, frame: int, params: Sequence[float] = (), x: int = 0,
                y: int = 0, z: float = 0.0, timeout_s: float = 3.0, retries: int = 2) -> None:
    """Send a COMMAND_INT and wait for an ACCEPTED COMMAND_ACK."""
    p = [float(v) for v in params] + [0.0] * (4 - len(params))
    _acknowledged(connection, lambda _: connection.send_to_vehicle("command_int_send", frame, command, 0, 0, *p,
                                                                  x, y, z),
                  command, timeout_s, retries)
