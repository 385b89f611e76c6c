"""The MAVLink parameter protocol over a Connection: read one by name, set one (checked against the echo),
list them all (PARAM_REQUEST_LIST, then by index whatever got lost)."""

from __future__ import annotations

import math
import time

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from gcs_tools.client.protocol.connection import Connection
from gcs_tools.client.protocol.errors import ParamError, VehicleTimeout


def get_param(connection: Connection, name: str, timeout_s: float = 1.0, retries: int = 2) -> float:
    """The value of one parameter (PARAM_REQUEST_READ by name); ParamError if the vehicle lacks it."""
    for attempt in range(retries):
        connection.send_to_vehicle("param_request_read_send", name.encode(), -1)
        try:
            return connection.wait_for("PARAM_VALUE", timeout_s, lambda m: m.param_id == name,
                                       what=f"parameter {name}").param_value
        except VehicleTimeout:
            if attempt + 1 == retries:
                raise ParamError(f"no parameter {name} on the vehicle (no PARAM_VALUE within "
                                 f"{timeout_s * retries:g} s)") from None
    raise AssertionError("unreachable")


def set_param(connection: Connection, name: str, value: float, timeout_s: float = 3.0) -> float:
    """Set a parameter (PARAM_SET) and return the value the vehicle echoes; ParamError if it kept another."""
    start = len(connection.statustexts)
    connection.send_to_vehicle("param_set_send", name.encode(), float(value), mavlink2.MAV_PARAM_TYPE_REAL32)
    try:
        echoed = connection.wait_for("PARAM_VALUE", timeout_s, lambda m: m.param_id == name,
                                     what=f"the PARAM_VALUE echo of {name}").param_value
    except VehicleTimeout:
        raise ParamError(f"no parameter {name} on the vehicle (no PARAM_VALUE echo)",
                         connection.reason_since(start, 0.0)) from None
    if not math.isclose(echoed, float(value), rel_tol=1e-6, abs_tol=1e-6):
        raise ParamError(f"{name} = {value:g} refused, it stays {echoed:g}", connection.reason_since(start))
    return echoed


def list_params(connection: Connection, timeout_s: float = 10.0) -> dict[str, float]:
    """Every parameter (PARAM_REQUEST_LIST, then PARAM_REQUEST_READ by index for any that got lost)."""
    connection.send_to_vehicle("param_request_list_send")
    values: dict[int, tuple[str, float]] = {}
    count = None
    deadline = time.monotonic() + timeout_s
    while count is None or len(values) < count:
        try:
            msg = connection.wait_for("PARAM_VALUE", min(1.0, max(deadline - time.monotonic(), 0.01)),
                                      what="the parameter list")
        except VehicleTimeout:
            if time.monotonic() >= deadline or count is None:
                raise VehicleTimeout(f"parameter list incomplete after {timeout_s:g} s: "
                                     f"{len(values)} of {count if count is not None else '?'}") from None
            for index in sorted(set(range(count)) - set(values)):
                connection.send_to_vehicle("param_request_read_send", b"", index)
            continue
        count = msg.param_count
        if 0 <= msg.param_index < count:
            values[msg.param_index] = (msg.param_id, msg.param_value)
    return dict(values[i] for i in sorted(values))
