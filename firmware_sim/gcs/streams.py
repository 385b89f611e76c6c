"""Telemetry stream scheduling in simulated time: ArduPilot's stream groups, SRn_ rates, per-message intervals.

Groups and their default rates follow ArduSub (GCS_MAVLink_Sub / GCS_Common stream tables; docs/sitl.md,
Looking like ArduSub). MAV_CMD_SET_MESSAGE_INTERVAL overrides one message; REQUEST_DATA_STREAM sets a whole group.
Deadlines are absolute (next += interval), so a stream keeps its rate at any autopilot tick rate.
One schedule serves every link (ArduPilot keeps one per channel): a rate one ground station sets,
all of them get.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from firmware_sim.gcs.stream_groups import GROUPS, ON_REQUEST


_NO_GROUP = "-"
HEARTBEAT_INTERVAL_S = 1.0


class StreamScheduler:
    """Which telemetry messages are due at a simulated time, per group rate or per-message interval."""

    def __init__(self, group_rates_hz: dict[str, float], now_s: float = 0.0) -> None:
        self._group_of: dict[int, str] = {m: g.param for g in GROUPS for m in g.messages}
        self._group_of[mavlink2.MAVLINK_MSG_ID_HEARTBEAT] = ""
        self._group_of.update(dict.fromkeys(ON_REQUEST, _NO_GROUP))
        self._group_hz = {g.param: 0.0 for g in GROUPS}
        self._group_hz[""] = 1.0 / HEARTBEAT_INTERVAL_S
        self._group_hz[_NO_GROUP] = 0.0
        self._override_s: dict[int, float] = {}
        self._interval: dict[int, float] = {}
        self._next: dict[int, float] = {}
        self.next_due_s = math.inf   # when (s) the next message falls due (math.inf: none streamed)
        for group, hz in group_rates_hz.items():
            self._group_hz[group] = hz
        for msg_id in self._group_of:
            self._reschedule(msg_id, now_s)

    def streamable(self, msg_id: int) -> bool:
        """True if the scheduler can send msg_id periodically."""
        return msg_id in self._group_of

    def interval_s(self, msg_id: int) -> float:
        """Current interval of msg_id (s); math.inf when off."""
        return self._interval.get(msg_id, math.inf)

    def set_group_rate(self, group: str, hz: float, now_s: float) -> None:
        """Set a group's rate (Hz, 0 off); messages with their own interval keep it."""
        self._group_hz[group] = hz
        for msg_id, g in self._group_of.items():
            if g == group:
                self._reschedule(msg_id, now_s)

    def set_message_interval(self, msg_id: int, interval_us: float, now_s: float) -> None:
        """MAV_CMD_SET_MESSAGE_INTERVAL: interval in us, -1 off, 0 back to the group's default."""
        if interval_us == 0:
            self._override_s.pop(msg_id, None)
        else:
            self._override_s[msg_id] = math.inf if interval_us < 0 else interval_us * 1e-6
        self._reschedule(msg_id, now_s)

    def _reschedule(self, msg_id: int, now_s: float) -> None:
        override = self._override_s.get(msg_id)
        if override is not None:
            interval = override
        else:
            hz = self._group_hz[self._group_of[msg_id]]
            interval = 1.0 / hz if hz > 0.0 else math.inf
        self._interval[msg_id] = interval
        if math.isinf(interval):
            self._next.pop(msg_id, None)
        else:
            self._next[msg_id] = now_s
        self.next_due_s = min(self._next.values(), default=math.inf)

    def due(self, now_s: float) -> list[int]:
        """Message ids due at now_s, advancing their deadlines (an empty list costs one comparison)."""
        if now_s < self.next_due_s:
            return []
        out = []
        nxt = self._next
        for msg_id, t in nxt.items():
            if now_s >= t:
                out.append(msg_id)
                step = self._interval[msg_id]
                t += step
                nxt[msg_id] = t if t > now_s else now_s + step
        self.next_due_s = min(nxt.values())
        return out

    def catch_up(self, until_s: float, tick_at: Callable[[float], float], through: bool) -> None:
        """The deadlines advanced as due() at every tick before until_s (s; through: and at until_s) would have
        advanced them, nothing built: a span of ticks flown without the streams (not streaming). tick_at(t) is
        the first tick at or after t (s), where due() would have found a deadline t. Each deadline is advanced on
        its own, which is the same (due() at a tick advances every deadline that tick is the first at or after),
        and the streams of one deadline and interval (a group's) together."""
        if until_s < self.next_due_s:
            return
        nxt, interval = self._next, self._interval
        advanced: dict[tuple[float, float], float] = {}
        for msg_id, t in nxt.items():
            if t > until_s:  # not passed: _advanced would leave it as it is
                continue
            key = (t, interval[msg_id])
            if key not in advanced:
                advanced[key] = _advanced(t, key[1], until_s, tick_at, through)
            nxt[msg_id] = advanced[key]
        self.next_due_s = min(nxt.values())


def _advanced(t: float, step: float, until_s: float, tick_at: Callable[[float], float], through: bool) -> float:
    """A deadline t (s) of interval step (s) as due() leaves it after the ticks before until_s (through: and at it)."""
    while t <= until_s:
        tick_s = tick_at(t)
        if tick_s == until_s and not through:
            break
        t += step
        if t <= tick_s:
            t = tick_s + step
    return t
