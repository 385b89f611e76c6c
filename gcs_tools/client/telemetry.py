"""Depth-axis time series gathered from MAVLink messages, live or from a tlog (vehicle time, SI units).

Channels: depth_m and velocity_mps (GLOBAL_POSITION_INT, positive down), reference_m (the planner's
current reference, POSITION_TARGET_GLOBAL_INT alt = -depth), goal_m (depth goals a ground station sent),
thrust_n and energy_j (NAMED_VALUE_FLOAT where the vehicle sends them, else BATTERY_STATUS for energy).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gcs_tools.client.protocol.ardusub import depth_goal, depth_state, energy_consumed_j, home_alt_m, named_value_name

CHANNELS = ("depth_m", "velocity_mps", "reference_m", "goal_m", "thrust_n", "energy_j")
# NAMED_VALUE_FLOAT name (at most 10 characters) -> channel
NAMED_FLOATS: dict[str, str] = {"THRUST_N": "thrust_n", "ENERGY_J": "energy_j"}


@dataclass
class TelemetrySeries:
    """Samples per channel as (vehicle time s, value) lists; feed() it every message from the vehicle."""

    samples: dict[str, tuple[list[float], list[float]]] = field(
        default_factory=lambda: {name: ([], []) for name in CHANNELS})
    time_s: float | None = None
    home_alt_m: float = 0.0     # home's altitude above mean sea level (m), from GLOBAL_POSITION_INT: absolute goals
    _named_energy: bool = False

    def add(self, channel: str, time_s: float, value: float) -> None:
        times, values = self.samples[channel]
        times.append(time_s)
        values.append(value)

    def times(self, channel: str) -> np.ndarray:
        return np.asarray(self.samples[channel][0], dtype=float)

    def values(self, channel: str) -> np.ndarray:
        return np.asarray(self.samples[channel][1], dtype=float)

    def feed(self, msg) -> None:
        """Take what the depth axis needs from one vehicle message."""
        boot_ms = getattr(msg, "time_boot_ms", None)
        if boot_ms is not None:
            self.time_s = boot_ms / 1000.0
        if self.time_s is None:
            return
        kind = msg.get_type()
        if kind == "GLOBAL_POSITION_INT":
            state = depth_state(msg)
            self.home_alt_m = home_alt_m(msg)
            self.add("depth_m", self.time_s, state.depth_m)
            self.add("velocity_mps", self.time_s, state.velocity_mps)
        elif kind == "POSITION_TARGET_GLOBAL_INT":
            self.add("reference_m", self.time_s, -msg.alt)
        elif kind == "NAMED_VALUE_FLOAT" and named_value_name(msg) in NAMED_FLOATS:
            channel = NAMED_FLOATS[named_value_name(msg)]
            self._named_energy |= channel == "energy_j"
            self.add(channel, self.time_s, msg.value)
        elif kind == "BATTERY_STATUS" and not self._named_energy and (energy := energy_consumed_j(msg)) is not None:
            self.add("energy_j", self.time_s, energy)

    def feed_goal(self, msg) -> None:
        """Take a depth goal from a message a ground station sent (DO_REPOSITION, SET_POSITION_TARGET_GLOBAL_INT)."""
        goal_m = depth_goal(msg, self.home_alt_m)
        if self.time_s is not None and goal_m is not None:
            self.add("goal_m", self.time_s, goal_m)

    def value_at(self, channel: str, time_s: float) -> float | None:
        """The last sample of channel at or before time_s (None if there is none yet)."""
        value = float(held(self, channel, np.array([time_s]))[0])
        return None if math.isnan(value) else value

    def window(self, channel: str, start_s: float, end_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Times and values of channel with start_s <= t <= end_s."""
        t, v = self.times(channel), self.values(channel)
        keep = (t >= start_s) & (t <= end_s)
        return t[keep], v[keep]


def held(series: TelemetrySeries, channel: str, times: np.ndarray) -> np.ndarray:
    """Channel sampled at times, each value held until the next sample (NaN before the first)."""
    t, v = series.times(channel), series.values(channel)
    if len(v) == 0:
        return np.full(len(times), math.nan)
    index = np.searchsorted(t, times, side="right") - 1
    return np.where(index >= 0, v[np.clip(index, 0, None)], math.nan)


def aligned_rows(series: TelemetrySeries) -> Iterable[dict[str, float]]:
    """One row per depth sample with every other channel held at its last value (NaN before its first)."""
    times = series.times("depth_m")
    columns = {channel: held(series, channel, times) for channel in CHANNELS}
    for i, t in enumerate(times):
        yield {"time_s": float(t), **{channel: float(columns[channel][i]) for channel in CHANNELS}}


def write_csv(series: TelemetrySeries, path: str | Path) -> int:
    """Write aligned_rows to a CSV file; returns the number of rows."""
    count = 0
    with open(path, "w", newline="", encoding="utf-8") as f:
        writer = csv.DictWriter(f, fieldnames=["time_s", *CHANNELS])
        writer.writeheader()
        for row in aligned_rows(series):
            writer.writerow(row)
            count += 1
    return count
