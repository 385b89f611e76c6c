"""Which vehicle a log line is about, in a process that flies many (a fleet's): the host sets VEHICLE while it
works on one, and VehicleTag puts "vehicle K: " in the lines logged meanwhile."""

from __future__ import annotations

import contextvars
import logging

VEHICLE: contextvars.ContextVar[int | None] = contextvars.ContextVar("uvsitl_vehicle", default=None)


class VehicleTag(logging.Filter):
    """Adds record.vehicle_tag: "vehicle K: " while the host works on vehicle K, else "" (other threads too)."""

    def filter(self, record: logging.LogRecord) -> bool:
        key = VEHICLE.get()
        record.vehicle_tag = "" if key is None else f"vehicle {key}: "
        return True
