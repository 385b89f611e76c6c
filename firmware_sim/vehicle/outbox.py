"""What the vehicle has to say: messages queued for the links and structured events for the telemetry planes,
with refusals rate-limited so a flood of bad requests cannot drown the links.

The autopilot, its GCS handler and its modes all speak through one Outbox; the shell drains it after each tick
or message. Events carry the simulated time of the tick or message that caused them (now_s).
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

STATUSTEXT_LEN = 50
REFUSALS_SHOWN_PER_S = 5         # refusal texts per simulated second; the rest are counted, then summarised
SEVERITY = {name: getattr(mavlink2, "MAV_SEVERITY_" + name)
            for name in ("EMERGENCY", "ALERT", "CRITICAL", "ERROR", "WARNING", "NOTICE", "INFO", "DEBUG")}


class Outbox:
    """Messages for the links ((message, link) pairs, link None: every link) and events (dicts), in order."""

    def __init__(self) -> None:
        self.messages: list[tuple[object, int | None]] = []
        self.events: list[dict] = []
        self.now_s = 0.0                 # simulated time (s) of what is being handled
        self._refusal_second = -1        # the simulated second the refusal count is for
        self._refusals_this_second = 0

    def send(self, msg: object, link: int | None = None) -> None:
        """Queue a message for one link, or for every link (None)."""
        self.messages.append((msg, link))

    def announce(self, kind: str, text: str, severity: str = "INFO", **fields) -> None:
        """A STATUSTEXT to every link and the matching event."""
        raw = text.encode("ascii", "replace")[:STATUSTEXT_LEN]
        self.messages.append((mavlink2.MAVLink_statustext_message(SEVERITY[severity], raw), None))
        self.event(kind, raw.decode(), severity, **fields)

    def event(self, kind: str, text: str, severity: str = "INFO", **fields) -> None:
        """An event only (its STATUSTEXT, if any, is sent by whoever made it)."""
        self.events.append({"type": kind, "time_s": self.now_s, "text": text, "severity": severity, **fields})

    def refuse(self, text: str, severity: str = "WARNING", **fields) -> None:
        """Announce a refusal; past REFUSALS_SHOWN_PER_S in one simulated second they are only counted."""
        self.roll_second()
        self._refusals_this_second += 1
        if self._refusals_this_second <= REFUSALS_SHOWN_PER_S:
            self.announce("refusal", text, severity, **fields)

    def roll_second(self) -> None:
        """On a new simulated second, say how many refusals of the last one were not shown."""
        second = math.floor(self.now_s)
        if second == self._refusal_second:
            return
        hidden = self._refusals_this_second - REFUSALS_SHOWN_PER_S
        if hidden > 0:
            self.announce("refusal", f"{hidden} more requests refused in the last second", "WARNING", hidden=hidden)
        self._refusal_second, self._refusals_this_second = second, 0

    def next_summary_s(self) -> float:
        """When (s) roll_second will next have something to say: the next whole second while refusals went
        unshown this one, else never (math.inf)."""
        if self._refusals_this_second > REFUSALS_SHOWN_PER_S:
            return math.floor(self.now_s) + 1.0
        return math.inf

    def drain_messages(self) -> list[tuple[object, int | None]]:
        """The queued messages, emptying the queue."""
        out, self.messages = self.messages, []
        return out

    def drain_events(self) -> list[dict]:
        """The events since the last call, emptying the list."""
        out, self.events = self.events, []
        return out
