"""A terminal progress bar of depth toward a goal; plain milestone lines when stdout is not a terminal."""

from __future__ import annotations

import sys
import time
from typing import TextIO

from gcs_tools.client.protocol.ardusub import DepthState


def fraction(start_m: float, goal_m: float, depth_m: float) -> float:
    """How far depth_m is from start_m toward goal_m, clamped to [0, 1] (1 when there is nowhere to go)."""
    span = goal_m - start_m
    if span == 0:
        return 1.0
    return min(1.0, max(0.0, (depth_m - start_m) / span))


def render(label: str, start_m: float, goal_m: float, state: DepthState, width: int = 30) -> str:
    """One line: label, a bar, depth / goal, velocity and vehicle time."""
    filled = round(fraction(start_m, goal_m, state.depth_m) * width)
    bar = "#" * filled + "-" * (width - filled)
    return (f"{label} [{bar}] {state.depth_m:6.2f} / {goal_m:.2f} m  "
            f"{state.velocity_mps:+5.2f} m/s  t={state.time_s:7.2f} s")


class DepthProgress:
    """Callable progress reporter for Vehicle.wait_arrival: redraws one line on a TTY (at most every
    min_interval_s of wall time), else prints a line at each tenth of the way; close() ends the line."""

    def __init__(self, label: str, start_m: float, goal_m: float, stream: TextIO | None = None,
                 min_interval_s: float = 0.1, tty: bool | None = None):
        self.label, self.start_m, self.goal_m = label, start_m, goal_m
        self.stream = stream if stream is not None else sys.stdout
        self.tty = self.stream.isatty() if tty is None else tty
        self.min_interval_s = min_interval_s
        self._last_draw = -float("inf")
        self._decile = -1
        self._last: DepthState | None = None

    def __call__(self, state: DepthState) -> None:
        self._last = state
        if self.tty:
            now = time.monotonic()
            if now - self._last_draw >= self.min_interval_s:
                self._last_draw = now
                self.stream.write("\r" + render(self.label, self.start_m, self.goal_m, state))
                self.stream.flush()
            return
        decile = int(fraction(self.start_m, self.goal_m, state.depth_m) * 10)
        if decile > self._decile:
            self._decile = decile
            print(render(self.label, self.start_m, self.goal_m, state), file=self.stream, flush=True)

    def close(self) -> None:
        """Draw the final state (ending the line on a TTY)."""
        if self._last is None:
            return
        line = render(self.label, self.start_m, self.goal_m, self._last)
        if self.tty:
            self.stream.write("\r" + line + "\n")
            self.stream.flush()
        elif self._decile < 10:
            print(line, file=self.stream, flush=True)
