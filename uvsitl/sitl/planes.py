"""The telemetry planes the loop feeds (Zenoh, Foxglove): every event as it happens, the autopilot's snapshot at
each plane's own rate of simulated time."""

from __future__ import annotations

from math import inf
from typing import Protocol

from firmware_sim.vehicle.scheduler import due_after_s
from uvsitl.world.timeline import US_PER_S, first_tick, tick_time_us


class Plane(Protocol):
    """What the loop hands a telemetry plane (uvsitl.links.zenoh_telemetry, uvsitl.links.foxglove_publisher)."""

    def publish_events(self, events: list[dict]) -> None: ...

    def publish_telemetry(self, snapshot: dict) -> None: ...

    def set_params(self, params: dict[str, float]) -> None: ...


class Snapshots(Protocol):
    """The autopilot as the planes read it."""

    def snapshot(self) -> dict: ...


class TelemetryPlanes:
    """planes: (plane, period s of simulated time) pairs fed by a loop ticking at tick_hz (Hz); a snapshot is taken
    only when one is due, once for all."""

    def __init__(self, planes: tuple[tuple[Plane, float], ...], autopilot: Snapshots, tick_hz: int) -> None:
        self._planes = planes
        self._autopilot = autopilot
        self._tick_hz = tick_hz
        self._next_s = [0.0] * len(planes)  # when each plane's next snapshot is due (s)
        self.span_until_s = self._span_until_s()

    def __len__(self) -> int:
        return len(self._planes)

    def publish(self, now_s: float, events: list[dict]) -> None:
        """Hand each plane the events of the tick at now_s (s) and, when due, the autopilot's snapshot."""
        snapshot, next_s = None, self._next_s
        for i, (plane, period_s) in enumerate(self._planes):
            if events:
                plane.publish_events(events)
            if now_s >= next_s[i]:
                snapshot = snapshot or self._autopilot.snapshot()
                plane.publish_telemetry(snapshot)
                next_s[i] = due_after_s(now_s, period_s)  # the next multiple: 0.65 s is 13 x 0.05 s
        if snapshot is not None:
            self.span_until_s = self._span_until_s()

    def next_due_s(self) -> float:
        """When the first plane wants its next snapshot (s; inf with no plane)."""
        return min(self._next_s, default=inf)

    def _span_until_s(self) -> float:
        """The time (s) of the tick after the one at which the next snapshot is due (inf with no plane): a compiled
        span may fly through the due tick (its end publishing as a tick's does) and stops before this one."""
        due_s = self.next_due_s()
        return inf if due_s == inf else tick_time_us(first_tick(due_s, self._tick_hz) + 1, self._tick_hz) / US_PER_S

    def set_params(self, params: dict[str, float]) -> None:
        """Give every plane the parameter table as it is now."""
        for plane, _ in self._planes:
            plane.set_params(params)
