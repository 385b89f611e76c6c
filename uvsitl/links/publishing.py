"""What the telemetry planes (Zenoh, Foxglove) share: which samples go out at a rate of simulated time, and the
payloads as strict JSON."""

from __future__ import annotations

import json
import math
from typing import Any


class SimRate:
    """Decides which samples to publish so they come at rate_hz of simulated time, without drift."""

    def __init__(self, rate_hz: float):
        self.period_s = 1.0 / rate_hz
        self._next_slot = -math.inf

    def due(self, time_s: float) -> bool:
        """True at the first sample of each period; a clock that jumps back restarts the schedule."""
        slot = math.floor(time_s / self.period_s + 1e-9)
        if slot >= self._next_slot or slot < self._next_slot - 2:
            self._next_slot = slot + 1
            return True
        return False


def _jsonable(x: Any) -> Any:
    """x with numpy scalars and arrays as Python values, bytes as text and non-finite floats as null."""
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, (str, int, bool)) or x is None:
        return x
    return _json_default(x)


def _json_default(x: Any) -> Any:
    """json.dumps fallback for what it cannot encode: numpy values, bytes, anything else as text."""
    if isinstance(x, (bytes, bytearray)):
        return bytes(x).decode("utf-8", errors="replace").rstrip("\x00")
    if hasattr(x, "tolist"):
        return _jsonable(x.tolist())
    return str(x)


def to_json(obj: Any) -> bytes:
    """Strict JSON (no NaN: null) of obj, compact, UTF-8.

    Fast path for the flat dicts published at the telemetry rate: only their top-level floats are checked;
    a non-finite number deeper down (a plan's design quantities) takes the full walk.
    """
    flat = {k: None if v.__class__ is float and not math.isfinite(v) else v for k, v in obj.items()} \
        if isinstance(obj, dict) else obj
    try:
        text = json.dumps(flat, separators=(",", ":"), allow_nan=False, default=_json_default)
    except ValueError:
        text = json.dumps(_jsonable(obj), separators=(",", ":"), allow_nan=False)
    return text.encode()
